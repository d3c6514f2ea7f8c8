"""Jacobian-based task parameters (thesis ch. 5, Table 5.1; ``docs/method.md`` §5).

An Euler step of the inverse kinematics around the current configuration ``q`` is affine in
the task-space target, so each constraint becomes a frame ``(A, b)`` that maps a learned
Gaussian ``mu`` (a pose ``[x; e]`` (7,), or a configuration (n,)) to a proposed
configuration ``q_hat = A mu + b`` (n,); the product of the frames then happens in
configuration space. Everything is evaluated at the current state: ``J`` (6, n) the pose
Jacobian with world-aligned axes ``[linear; angular]``, ``x`` (3,) m and ``e`` (4,) the
current pose of the constrained point.

The orientation step is ``omega dt = c vec(e_hat * conj(e))``: ``c = 2`` is exact to first
order (the default); ``c = 1`` is the thesis's (5.5), which covers half the rotation per
step (``docs/method.md``, Deviations). Pseudo-inverses are damped and have an absolute
singular-value floor (:func:`damped_pinv`).

Pure functions of arrays; the shapes are checked.
"""

from __future__ import annotations

import numpy as np

from ..checks import as_array, check_positive
from ..errors import InputError
from ..geometry import quaternion as quat
from ..geometry import quaternion_kernels as qk

#: Damping ``lambda`` (same units as the singular values) of :func:`damped_pinv`.
DAMPING = 1e-6
#: Singular values below this are treated as zero (``J N`` is exactly zero for a point
#: rigidly attached to the primary one).
SINGULAR_FLOOR = 1e-9
#: The factor of the orientation step: exact (2) or the thesis's (5.5) (1).
EXACT, THESIS = 2.0, 1.0


def damped_pinv(J: object, damping: float = DAMPING, floor: float = SINGULAR_FLOOR) -> np.ndarray:
    """``J^+`` (n, m) of ``J`` (m, n): singular values ``s`` inverted as ``s / (s^2 + lambda^2)``,
    and those below ``floor`` dropped."""
    J = as_array(J, "J", (None, None))
    if damping < 0 or floor < 0:
        raise InputError("damping, floor", "non-negative numbers", f"{damping}, {floor}")
    u, s, vt = np.linalg.svd(J, full_matrices=False)
    inverse = np.where(s > floor, s / (s * s + damping * damping), 0.0)
    return (vt.T * inverse) @ u.T


def null_space(J: object, damping: float = DAMPING, floor: float = SINGULAR_FLOOR) -> np.ndarray:
    """``N = I - J^+ J`` (n, n)."""
    J = as_array(J, "J", (None, None))
    return np.eye(J.shape[1]) - damped_pinv(J, damping, floor) @ J


def orientation_map(e: object, c: float = EXACT) -> np.ndarray:
    """(3, 4) ``c star(H-(conj e))``: ``e_hat -> c vec(e_hat * conj(e))`` (5.6–5.9)."""
    return _orientation_map(quat.check_unit(e, "e"), check_positive(c, "c"))


def _orientation_map(e: np.ndarray, c: float) -> np.ndarray:
    return c * qk.hminus(qk.conj(e))[1:]


_WORLD = (np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))  # an absolute pose: the world as object


def _checked(J: object, x: object, e: object, q: object) -> tuple[np.ndarray, ...]:
    J = as_array(J, "J", (6, None))
    q = as_array(q, "q", (J.shape[1],))
    return J, as_array(x, "x", (3,)), quat.check_unit(e, "e"), q


def _object(object_position: object, object_orientation: object) -> tuple[np.ndarray, np.ndarray]:
    return (
        as_array(object_position, "object_position", (3,)),
        quat.check_unit(object_orientation, "object_orientation"),
    )


def joint_space(n: int) -> tuple[np.ndarray, np.ndarray]:
    """(5.13) configuration, fixed frame: ``A = I`` (n, n), ``b = 0``."""
    return np.eye(int(n)), np.zeros(int(n))


def absolute_pose(
    J: object, x: object, e: object, q: object, c: float = EXACT, damping: float = DAMPING
) -> tuple[np.ndarray, np.ndarray]:
    """(5.14) absolute pose: ``A = J^+ S`` (n, 7), ``b = q - J^+ [x; 0]`` (n,), with
    ``S = blkdiag(I_3, c star(H-(conj e)))``."""
    J, x, e, q = _checked(J, x, e, q)
    return stacked_frames(damped_pinv(J, damping), x[None], e[None], q, *_WORLD, check_positive(c, "c"))


def relative_pose(
    J: object,
    x: object,
    e: object,
    q: object,
    object_position: object,
    object_orientation: object,
    c: float = EXACT,
    damping: float = DAMPING,
) -> tuple[np.ndarray, np.ndarray]:
    """(5.15) pose relative to an object ``{x_O, e_O}`` (``mu`` in the object's frame):
    ``A = J^+ blkdiag(R_O, c star(H-(conj e)) H+(e_O))``, ``b = q + J^+ [x_O - x; 0]``."""
    J, x, e, q = _checked(J, x, e, q)
    x_o, e_o = _object(object_position, object_orientation)
    return stacked_frames(damped_pinv(J, damping), x[None], e[None], q, x_o, e_o, check_positive(c, "c"))


def stacked_frames(
    P: np.ndarray,
    positions: np.ndarray,
    orientations: np.ndarray,
    q: np.ndarray,
    x_o: np.ndarray,
    e_o: np.ndarray,
    c: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Several points through one inverse, unchecked (per-tick use on checked arrays): (5.14)
    (the world as object, ``x_O = 0``, ``e_O = 1``) or (5.15) per point, with ``P`` (n, 6m)
    the inverse of their stacked Jacobian — the upper-body pseudo-inverse (5.21) when the
    points are both hands, whose columns share the waist joints. ``mu = [x_1; e_1; ...]``
    (7m,); ``A = P M`` (n, 7m), ``M = blkdiag_i(R_O, c star(H-(conj e_i)) H+(e_O))``,
    ``b = q + sum_i P_i [x_O - x_i; 0]``."""
    m = positions.shape[0]
    M = np.zeros((6 * m, 7 * m))
    rotation = qk.to_matrix(e_o)
    turn = qk.hplus(e_o)
    offsets = np.zeros(6 * m)
    for i in range(m):
        M[6 * i : 6 * i + 3, 7 * i : 7 * i + 3] = rotation
        M[6 * i + 3 : 6 * i + 6, 7 * i + 3 : 7 * i + 7] = _orientation_map(orientations[i], c) @ turn
        offsets[6 * i : 6 * i + 3] = x_o - positions[i]
    return P @ M, q + P @ offsets


def stacked_positions(
    P: np.ndarray, positions: np.ndarray, q: np.ndarray, x_o: np.ndarray, e_o: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Positions only of several points through one inverse ``P`` (n, 3m) (the position rows
    of (5.14)/(5.15), as (5.3)–(5.4)), unchecked: ``mu = [x_1; ...; x_m]`` in the object's
    frame, ``A = P blkdiag_i(R_O)``, ``b = q + P (x_O - x_i)``."""
    m = positions.shape[0]
    M = np.kron(np.eye(m), qk.to_matrix(e_o))
    return P @ M, q + P @ (x_o - positions).reshape(3 * m)


def secondary_inverse(
    J: object,
    J_secondary: object,
    form: str = "prioritised",
    damping: float = DAMPING,
    floor: float = SINGULAR_FLOOR,
) -> np.ndarray:
    """The inverse (n, k) of a secondary Jacobian ``J~`` (k, n) in the null space of the
    primary ``J`` (m, n): ``N J~^+`` (``form="thesis"``, (3.64)) or ``(J~ N)^+``
    (``"prioritised"``), for (5.17) and (5.18). ``floor``: singular values of the inverted
    matrix below it are dropped (an algorithmic singularity of the secondary task: a
    direction it can barely move in gets no step, rather than a huge one)."""
    J_secondary = as_array(J_secondary, "J_secondary", (None, None))
    N = null_space(as_array(J, "J", (None, J_secondary.shape[1])), damping)
    if form == "thesis":
        return N @ damped_pinv(J_secondary, damping, floor)
    if form == "prioritised":
        return damped_pinv(J_secondary @ N, damping, floor)
    raise InputError("form", "'thesis' or 'prioritised'", repr(form))


def null_space_joint(J: object, q: object, damping: float = DAMPING) -> tuple[np.ndarray, np.ndarray]:
    """(5.16) null space of ``J``, configuration target: ``A = N``, ``b = J^+ J q``."""
    J = as_array(J, "J", (None, None))
    q = as_array(q, "q", (J.shape[1],))
    pinv = damped_pinv(J, damping)
    return np.eye(J.shape[1]) - pinv @ J, pinv @ (J @ q)


def null_space_absolute_pose(
    J: object,
    J_secondary: object,
    x_secondary: object,
    e_secondary: object,
    q: object,
    form: str = "prioritised",
    c: float = EXACT,
    damping: float = DAMPING,
) -> tuple[np.ndarray, np.ndarray]:
    """(5.17) absolute pose of a secondary point ``J~`` in the null space of ``J``:
    ``A = P S~``, ``b = q - P [x~; 0]`` with ``P = N J~^+`` (``form="thesis"``) or
    ``(J~ N)^+`` (``"prioritised"``, which moves a reachable secondary point to its target
    to first order)."""
    J_secondary, x, e, q = _checked(J_secondary, x_secondary, e_secondary, q)
    P = secondary_inverse(J, J_secondary, form, damping)
    return stacked_frames(P, x[None], e[None], q, *_WORLD, check_positive(c, "c"))


def null_space_relative_pose(
    J: object,
    J_secondary: object,
    x_secondary: object,
    e_secondary: object,
    q: object,
    object_position: object,
    object_orientation: object,
    form: str = "prioritised",
    c: float = EXACT,
    damping: float = DAMPING,
) -> tuple[np.ndarray, np.ndarray]:
    """(5.18) pose of a secondary point relative to an object, in the null space of ``J``:
    ``A = P blkdiag(R_O, c star(H-(conj e~)) H+(e_O))``, ``b = q + P [x_O - x~; 0]``
    (``P`` as in :func:`null_space_absolute_pose`)."""
    J_secondary, x, e, q = _checked(J_secondary, x_secondary, e_secondary, q)
    P = secondary_inverse(J, J_secondary, form, damping)
    x_o, e_o = _object(object_position, object_orientation)
    return stacked_frames(P, x[None], e[None], q, x_o, e_o, check_positive(c, "c"))


def configuration_gaussian(A: object, b: object, mean: object, covariance: object) -> tuple[np.ndarray, np.ndarray]:
    """One frame's candidate in configuration space: ``q_hat = A mu + b`` (n,) and
    ``Sigma_q = A Sigma A^T`` (n, n), rank at most ``mu``'s dimension (a pose frame on a
    redundant robot leaves its null space free: a pseudo-inverse precision, §3)."""
    A = as_array(A, "A", (None, None))
    b = as_array(b, "b", (A.shape[0],))
    mean = as_array(mean, "mean", (A.shape[1],))
    covariance = as_array(covariance, "covariance", (A.shape[1], A.shape[1]))
    q_hat = A @ mean + b
    sigma = A @ covariance @ A.T
    return q_hat, 0.5 * (sigma + sigma.T)
