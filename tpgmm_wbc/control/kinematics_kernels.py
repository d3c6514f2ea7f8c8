"""Compiled (numba) gathers of the per-tick kinematics (:class:`tpgmm_wbc.control.ControlModel`).

Pinocchio orders its configuration, velocity and Jacobian columns its own way; the
controller's canonical coordinates are a permutation of them (eqs. 3.58-3.60; docs/method.md
§7). These kernels do the per-tick reorderings with one call each (``np.take`` with ``out=``
costs several microseconds a call), and turn a frame's homogeneous placement into the
``wxyz_xyz`` pose the SE(3) error uses. Copies and the quaternion only: no other arithmetic.
"""

from __future__ import annotations

from math import sqrt

import numpy as np

from ..compiled import kernel

__all__ = [
    "body_jacobian",
    "gather",
    "gather_columns",
    "place_frame",
    "place_frame_and_body_jacobian",
]


@kernel
def gather(source: np.ndarray, index: np.ndarray, out: np.ndarray) -> None:
    """``out[i] = source[index[i]]`` for 1-D arrays (``index`` int64, len(out))."""
    for i in range(index.shape[0]):
        out[i] = source[index[i]]


@kernel
def gather_columns(source: np.ndarray, index: np.ndarray, out: np.ndarray, offset: int) -> None:
    """``out[:, offset + i] = source[:, index[i]]`` (``source`` (m, n) in any layout, ``out`` (m, nv))."""
    m = source.shape[0]
    for i in range(index.shape[0]):
        col = index[i]
        for r in range(m):
            out[r, offset + i] = source[r, col]


@kernel
def place_frame(homogeneous: np.ndarray, pose: np.ndarray, rotation: np.ndarray, position: np.ndarray) -> None:
    """From a placement (4, 4) ``[[R, p], [0, 1]]``: ``pose`` ``wxyz_xyz`` (7,), ``rotation`` R
    (3, 3), ``position`` p (3,) m.

    The quaternion is Eigen's conversion of a rotation matrix (the one Pinocchio's
    ``SE3ToXYZQUAT`` uses: the trace branch, else the largest diagonal entry's).
    """
    for i in range(3):
        for j in range(3):
            rotation[i, j] = homogeneous[i, j]
        position[i] = homogeneous[i, 3]
        pose[4 + i] = homogeneous[i, 3]
    m = rotation
    t = m[0, 0] + m[1, 1] + m[2, 2]
    if t > 0.0:
        t = sqrt(t + 1.0)
        pose[0] = 0.5 * t
        t = 0.5 / t
        pose[1] = (m[2, 1] - m[1, 2]) * t
        pose[2] = (m[0, 2] - m[2, 0]) * t
        pose[3] = (m[1, 0] - m[0, 1]) * t
        return
    i = 0
    if m[1, 1] > m[0, 0]:
        i = 1
    if m[2, 2] > m[i, i]:
        i = 2
    j = (i + 1) % 3
    k = (j + 1) % 3
    t = sqrt(m[i, i] - m[j, j] - m[k, k] + 1.0)
    pose[1 + i] = 0.5 * t
    t = 0.5 / t
    pose[0] = (m[k, j] - m[j, k]) * t
    pose[1 + j] = (m[j, i] + m[i, j]) * t
    pose[1 + k] = (m[k, i] + m[i, k]) * t


@kernel
def body_jacobian(
    joint_jacobians: np.ndarray,
    rotation: np.ndarray,
    position: np.ndarray,
    pin_columns: np.ndarray,
    columns: np.ndarray,
    out: np.ndarray,
) -> None:
    """A frame's body Jacobian (6, nv) ``[linear; angular]`` from Pinocchio's joint Jacobians.

    ``joint_jacobians`` (6, pin_nv) is ``data.J`` after ``computeJointJacobians``: column j the
    world-frame twist ``[v; w]`` (at the world origin) of joint coordinate j. The frame at
    ``(R, p)`` (world) moves with ``[R^T (v - p x w); R^T w]`` (Pinocchio's ``actInv``, what
    ``getFrameJacobian(..., LOCAL)`` computes), for the Pinocchio columns ``pin_columns`` that
    support the frame, written into the canonical ``columns``. A canonical column ``-1``
    marks a floating base's linear columns (Pinocchio's base-frame velocity): the canonical
    world linear velocity moves the frame by ``R^T``, written once into ``out[:, :3]``.
    The other columns of ``out`` are left as they are (zero: they do not move the frame).
    """
    base = False
    for n in range(pin_columns.shape[0]):
        j, col = pin_columns[n], columns[n]
        if col < 0:
            base = True
            continue
        vx, vy, vz = joint_jacobians[0, j], joint_jacobians[1, j], joint_jacobians[2, j]
        wx, wy, wz = joint_jacobians[3, j], joint_jacobians[4, j], joint_jacobians[5, j]
        px, py, pz = position[0], position[1], position[2]
        # v - p x w
        lx = vx - (py * wz - pz * wy)
        ly = vy - (pz * wx - px * wz)
        lz = vz - (px * wy - py * wx)
        for i in range(3):
            out[i, col] = rotation[0, i] * lx + rotation[1, i] * ly + rotation[2, i] * lz
            out[3 + i, col] = rotation[0, i] * wx + rotation[1, i] * wy + rotation[2, i] * wz
    if base:
        for i in range(3):
            for k in range(3):
                out[i, k] = rotation[k, i]
                out[3 + i, k] = 0.0


@kernel
def place_frame_and_body_jacobian(
    homogeneous: np.ndarray,
    pose: np.ndarray,
    rotation: np.ndarray,
    position: np.ndarray,
    joint_jacobians: np.ndarray,
    pin_columns: np.ndarray,
    columns: np.ndarray,
    out: np.ndarray,
) -> None:
    """:func:`place_frame` then :func:`body_jacobian` (one call per frame and tick)."""
    place_frame(homogeneous, pose, rotation, position)
    body_jacobian(joint_jacobians, rotation, position, pin_columns, columns, out)
