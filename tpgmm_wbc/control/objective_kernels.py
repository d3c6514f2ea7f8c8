"""Compiled (numba) terms of the IK QP objective (eq. 3.61 weighted, §6.2.1; docs/method.md §7).

A task's term ``1/2 || J v - b ||^2_W`` adds ``J^T W J`` to the Hessian ``H`` and
``-J^T W b`` to ``c``; with the factor ``F`` (``F^T F = W``) and the weighted rows
``R = F J``, ``r = F b``, that is ``H += R^T R`` and ``c -= R^T r``. The reference path
(:class:`tpgmm_wbc.control.priorities.context.Objective` with ``fused=False``) stacks every
task's rows and forms ``R^T R`` in one BLAS product; these kernels add each built-in task's
term in place instead, in one call per task, with the same numbers up to the order of the
floating-point sums (tests/control/test_fused_objective.py compares both).

Shapes: ``nv`` velocity coordinates, ``H`` (nv, nv) and ``c`` (nv,) C-contiguous float64,
updated in place; every other array float64 of the documented shape.
"""

from __future__ import annotations

import numpy as np

from ..compiled import kernel
from ..geometry.se3_kernels import inverse_multiply_into, log_jlog_into
from .kinematics_kernels import place_frame_and_body_jacobian

__all__ = [
    "add_diagonal",
    "add_rows",
    "constant_rhs",
    "orientation_term",
    "placed_pose_term",
    "pose_term",
    "position_term",
    "start",
]


@kernel
def start(H: np.ndarray, constant_H: np.ndarray, c: np.ndarray, damping: float) -> None:
    """``H = constant_H + damping I`` (the cached ``sum J^T W J`` of the q-independent tasks
    and the damping lambda, added first rather than last: the same sum to rounding), ``c = 0``."""
    n = H.shape[0]
    for i in range(n):
        c[i] = 0.0
        for j in range(n):
            H[i, j] = constant_H[i, j]
        H[i, i] += damping


@kernel
def add_diagonal(H: np.ndarray, mu: float) -> None:
    """``H += mu I`` (the damping lambda and the tasks' LM terms)."""
    for i in range(H.shape[0]):
        H[i, i] += mu


@kernel
def add_rows(rows: np.ndarray, rhs: np.ndarray, H: np.ndarray, c: np.ndarray, columns: np.ndarray) -> None:
    """``H += R^T R`` and ``c -= R^T r`` for weighted rows ``R`` (m, nv), ``r`` (m,).

    Only the columns where ``R`` is not zero are visited (a hand's rows touch its chain's
    joints and the base): a product with an exact zero adds nothing. ``columns`` (nv,) int64
    is scratch. ``H`` stays exactly symmetric.
    """
    m, nv = rows.shape
    count = 0
    for j in range(nv):
        for i in range(m):
            if rows[i, j] != 0.0:
                columns[count] = j
                count += 1
                break
    for a in range(count):
        ja = columns[a]
        s = 0.0
        for i in range(m):
            s += rows[i, ja] * rhs[i]
        c[ja] -= s
        for b in range(a, count):
            jb = columns[b]
            s = 0.0
            for i in range(m):
                s += rows[i, ja] * rows[i, jb]
            H[ja, jb] += s
            if jb != ja:
                H[jb, ja] += s


@kernel
def pose_term(
    target: np.ndarray,
    pose: np.ndarray,
    body_jacobian: np.ndarray,
    factor: np.ndarray,
    gain: float,
    feedforward: np.ndarray,
    rotation: np.ndarray,
    has_feedforward: bool,
    error: np.ndarray,
    rows: np.ndarray,
    rhs: np.ndarray,
    H: np.ndarray,
    c: np.ndarray,
    columns: np.ndarray,
) -> None:
    """A frame pose task's term (:class:`tpgmm_wbc.control.tasks.FramePoseTask`), added to H, c.

    Error ``e = log(T_t^-1 T_b)`` (6,) ``[m; rad]`` in the target's axes, rows
    ``R = F jlog(T_t^-1 T_b) J_body`` (6, nv), ``r = F b`` with ``b = M xi_ff - K e`` and
    ``M = jlog blkdiag(R_b^T, R_b^T)`` (the task's docstring), then :func:`add_rows`.

    Args:
        target, pose: ``T_t`` and ``T_b`` ``wxyz_xyz`` (7,), world.
        body_jacobian: ``J_body`` (6, nv), the frame's twist in its own axes.
        factor: ``F`` (6, 6); exactly the identity (weight 1) skips its products, as the
            reference path does.
        gain: ``-K`` (1/s, the sign included).
        feedforward: ``xi_ff`` (6,) world ``[p_dot; omega]``; ``rotation`` ``R_b`` (3, 3);
            both used only when ``has_feedforward``.
        error (6,), rows (6, nv), rhs (6,): outputs (the task's); columns (nv,) int64 scratch.
    """
    relative = np.empty(7)
    jlog = np.empty((6, 6))
    weighted_jlog = np.empty((6, 6))
    inverse_multiply_into(target, pose, relative)
    log_jlog_into(relative, error, jlog)
    nv = body_jacobian.shape[1]
    unit = True
    for i in range(6):
        for k in range(6):
            if factor[i, k] != (1.0 if i == k else 0.0):
                unit = False
    if unit:
        for i in range(6):
            for k in range(6):
                weighted_jlog[i, k] = jlog[i, k]
            rhs[i] = error[i] * gain
    else:
        for i in range(6):
            s = 0.0
            for k in range(6):
                t = 0.0
                for m in range(6):
                    t += factor[i, m] * jlog[m, k]
                weighted_jlog[i, k] = t
                s += factor[i, k] * error[k]
            rhs[i] = s * gain
    for i in range(6):
        for j in range(nv):
            rows[i, j] = 0.0
    for k in range(6):
        for j in range(nv):
            x = body_jacobian[k, j]
            if x != 0.0:
                for i in range(6):
                    rows[i, j] += weighted_jlog[i, k] * x
    if has_feedforward:
        # F jlog (B_b^T xi_ff): the world velocity in the frame's axes, then its error rate
        body = np.empty(6)
        for i in range(3):
            body[i] = (
                rotation[0, i] * feedforward[0] + rotation[1, i] * feedforward[1] + rotation[2, i] * feedforward[2]
            )
            body[3 + i] = (
                rotation[0, i] * feedforward[3] + rotation[1, i] * feedforward[4] + rotation[2, i] * feedforward[5]
            )
        for i in range(6):
            s = 0.0
            for k in range(6):
                s += weighted_jlog[i, k] * body[k]
            rhs[i] += s
    add_rows(rows, rhs, H, c, columns)


@kernel
def placed_pose_term(
    homogeneous: np.ndarray,
    pose: np.ndarray,
    rotation: np.ndarray,
    position: np.ndarray,
    joint_jacobians: np.ndarray,
    pin_columns: np.ndarray,
    columns_map: np.ndarray,
    body_jacobian: np.ndarray,
    target: np.ndarray,
    factor: np.ndarray,
    gain: float,
    feedforward: np.ndarray,
    has_feedforward: bool,
    error: np.ndarray,
    rows: np.ndarray,
    rhs: np.ndarray,
    H: np.ndarray,
    c: np.ndarray,
    columns: np.ndarray,
) -> None:
    """The frame's placement and body Jacobian
    (:func:`~tpgmm_wbc.control.kinematics_kernels.place_frame_and_body_jacobian`: the first
    eight arguments, outputs ``pose``, ``rotation``, ``position``, ``body_jacobian`` the
    model's), then :func:`pose_term` with ``R_b = rotation``: one call per pose task and tick."""
    place_frame_and_body_jacobian(
        homogeneous, pose, rotation, position, joint_jacobians, pin_columns, columns_map, body_jacobian
    )
    pose_term(
        target,
        pose,
        body_jacobian,
        factor,
        gain,
        feedforward,
        rotation,
        has_feedforward,
        error,
        rows,
        rhs,
        H,
        c,
        columns,
    )


@kernel
def constant_rhs(
    starts: bool,
    H: np.ndarray,
    constant_H: np.ndarray,
    damping: float,
    q: np.ndarray,
    q_index: np.ndarray,
    target: np.ndarray,
    gain: float,
    feedforward: np.ndarray,
    has_feedforward: bool,
    error: np.ndarray,
    b: np.ndarray,
    c_map: np.ndarray,
    c: np.ndarray,
) -> None:
    """A posture task's share of ``c``: ``c -= (J^T W) b`` with the cached ``J^T W`` (nv, k).

    ``e = q[q_index] - q_t`` (k,) rad, ``b = xi_ff - K e`` (``gain`` is ``-K``); its
    ``J^T W J`` does not depend on q and comes from the cache: with ``starts``, first
    :func:`start` (``H = constant_H + damping I``, ``c = 0``; else ``H``, ``constant_H``,
    ``damping`` are unused).
    """
    if starts:
        start(H, constant_H, c, damping)
    k = q_index.shape[0]
    for i in range(k):
        error[i] = q[q_index[i]] - target[i]
        b[i] = error[i] * gain
        if has_feedforward:
            b[i] += feedforward[i]
    nv = c_map.shape[0]
    for j in range(nv):
        s = 0.0
        for i in range(k):
            s += c_map[j, i] * b[i]
        c[j] -= s


@kernel
def position_term(
    position: np.ndarray,
    target: np.ndarray,
    jacobian: np.ndarray,
    factor: np.ndarray,
    gain: float,
    feedforward: np.ndarray,
    has_feedforward: bool,
    error: np.ndarray,
    rows: np.ndarray,
    rhs: np.ndarray,
    H: np.ndarray,
    c: np.ndarray,
    columns: np.ndarray,
) -> None:
    """A position task's term (:class:`tpgmm_wbc.control.tasks.PositionTask`), added to H, c.

    Error ``e = p_b - p_t`` (3,) m, world axes; rows ``R = F J_lin`` (3, nv) with ``J_lin`` the
    linear rows of the world-aligned ``jacobian`` (6, nv); ``r = F b``, ``b = xi_ff - K e``
    (``gain`` is ``-K``; ``feedforward`` (3,) m/s used only when ``has_feedforward``); then
    :func:`add_rows`. ``factor`` ``F`` (3, 3); error (3,), rows (3, nv), rhs (3,) are outputs.
    """
    b = np.empty(3)
    for i in range(3):
        error[i] = position[i] - target[i]
        b[i] = error[i] * gain
        if has_feedforward:
            b[i] += feedforward[i]
    _three_rows(factor, jacobian, 0, factor, b, rows, rhs)
    add_rows(rows, rhs, H, c, columns)


@kernel
def orientation_term(
    target: np.ndarray,
    frame_pose: np.ndarray,
    rotation: np.ndarray,
    jacobian: np.ndarray,
    factor: np.ndarray,
    gain: float,
    feedforward: np.ndarray,
    has_feedforward: bool,
    error: np.ndarray,
    rows: np.ndarray,
    rhs: np.ndarray,
    H: np.ndarray,
    c: np.ndarray,
    columns: np.ndarray,
) -> None:
    """An orientation task's term (:class:`tpgmm_wbc.control.tasks.OrientationTask`), added to H, c.

    With ``T_t``, ``T_b`` the target and frame poses with zero translations (``target``,
    ``frame_pose`` ``wxyz_xyz`` (7,)): error ``e`` the angular part of ``log(T_t^-1 T_b)``
    (3,) rad, ``M = jlog_aa R_b^T`` (3, 3) (``rotation`` ``R_b``), Jacobian ``M J_ang`` with
    ``J_ang`` the angular rows of the world-aligned ``jacobian`` (6, nv), ``b = M omega_ff - K e``
    (``gain`` is ``-K``); rows ``F M J_ang``, ``r = F b``, then :func:`add_rows`.
    """
    relative = np.empty(7)
    error6 = np.empty(6)
    jlog = np.empty((6, 6))
    inverse_multiply_into(target, frame_pose, relative)
    log_jlog_into(relative, error6, jlog)
    ff_map = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            ff_map[i, j] = (
                jlog[3 + i, 3] * rotation[j, 0] + jlog[3 + i, 4] * rotation[j, 1] + jlog[3 + i, 5] * rotation[j, 2]
            )
    b = np.empty(3)
    for i in range(3):
        error[i] = error6[3 + i]
        b[i] = error[i] * gain
        if has_feedforward:
            b[i] += ff_map[i, 0] * feedforward[0] + ff_map[i, 1] * feedforward[1] + ff_map[i, 2] * feedforward[2]
    # F M (3, 3), then its product with the angular rows
    weighted = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            weighted[i, j] = factor[i, 0] * ff_map[0, j] + factor[i, 1] * ff_map[1, j] + factor[i, 2] * ff_map[2, j]
    _three_rows(weighted, jacobian, 3, factor, b, rows, rhs)
    add_rows(rows, rhs, H, c, columns)


@kernel
def _three_rows(
    row_map: np.ndarray,
    jacobian: np.ndarray,
    first: int,
    factor: np.ndarray,
    b: np.ndarray,
    rows: np.ndarray,
    rhs: np.ndarray,
) -> None:
    """``rows = row_map J[first:first + 3]`` (3, nv) and ``rhs = factor b`` (3,) of a 3-row
    task: ``row_map`` is ``F`` (a position) or ``F M`` (an orientation)."""
    nv = jacobian.shape[1]
    for i in range(3):
        for j in range(nv):
            rows[i, j] = (
                row_map[i, 0] * jacobian[first, j]
                + row_map[i, 1] * jacobian[first + 1, j]
                + row_map[i, 2] * jacobian[first + 2, j]
            )
        rhs[i] = factor[i, 0] * b[0] + factor[i, 1] * b[1] + factor[i, 2] * b[2]
