"""SE(3) and SO(3) helpers for the pose tasks (pure functions on ``[w, x, y, z, px, py, pz]``).

Conventions are mink's (its ``SE3`` class; Solà et al., "A micro Lie theory"): a pose is
stored as ``wxyz_xyz`` (7,), tangent vectors are ``[linear (3); angular (3)]``, ``log`` is the
SE(3) logarithm and ``jlog(T)`` the inverse right Jacobian ``Jr^-1(log T)``, so that
``log(T exp(xi)) ~ log(T) + jlog(T) xi`` for a small body twist ``xi``. The controller's pose
errors and Jacobians are therefore mink's (the mink-equivalence test compares them).

Computed with Pinocchio's public functions (``log6_quat``, ``Jlog6``, ``SE3``), which are
compiled: about 1-2.5 us per call against 10-100 us for mink's pure-Python ``SE3`` (see
``benchmarks/bench_se3.py``). One convention is mink's rather than Pinocchio's: ``jlog`` is
the identity for rotations with ``theta^2 < 1e-10`` (mink drops the translation coupling
there; the exact Jacobian differs by ``-rho^ / 2`` in the upper-right block).

Functions: ``pose_from_matrix(R, p)``, ``inverse_multiply(a, b) = a^-1 b``, ``log(T)`` (6,),
``jlog(T)`` (6, 6), ``adjoint(T)`` (6, 6), ``inverse(T)``, ``pose_vector(p, e)``. Inputs are
not validated (per-tick code): float arrays of the documented shapes, unit quaternions.
"""

from __future__ import annotations

from math import atan2, sqrt

import numpy as np
import pinocchio as pin

__all__ = ["adjoint", "inverse", "inverse_multiply", "jlog", "log", "pose_from_matrix", "pose_vector"]

# wxyz_xyz <-> Pinocchio's XYZQUAT [px, py, pz, x, y, z, w].
_TO_XYZQUAT = np.array([4, 5, 6, 1, 2, 3, 0])
_TO_WXYZ_XYZ = np.array([6, 3, 4, 5, 0, 1, 2])

# mink's threshold on theta^2 below which jlog is the identity.
_JLOG_IDENTITY_THETA_SQ = 1e-10


def _placement(pose: np.ndarray) -> pin.SE3:
    return pin.XYZQUATToSE3(pose[_TO_XYZQUAT])


def _pose(placement: pin.SE3) -> np.ndarray:
    return pin.SE3ToXYZQUAT(placement)[_TO_WXYZ_XYZ]


def pose_from_matrix(rotation: np.ndarray, position: np.ndarray) -> np.ndarray:
    """``wxyz_xyz`` (7,) of a rotation (3, 3) and a position (3,) m."""
    return _pose(pin.SE3(rotation, position))


def inverse_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a^-1 b`` (7,) of two poses ``wxyz_xyz``."""
    return _pose(_placement(a).actInv(_placement(b)))


def log(pose: np.ndarray) -> np.ndarray:
    """SE(3) logarithm (6,) ``[linear; angular]`` of a pose ``wxyz_xyz`` (the shortest rotation: sign-free)."""
    return pin.log6_quat(pose[_TO_XYZQUAT]).vector


def jlog(pose: np.ndarray) -> np.ndarray:
    """Inverse right Jacobian (6, 6) of the SE(3) logarithm at ``pose``; the identity below mink's threshold."""
    w, x, y, z = pose[:4].tolist()
    theta = 2.0 * atan2(sqrt(x * x + y * y + z * z), abs(w))
    if theta * theta < _JLOG_IDENTITY_THETA_SQ:
        return np.eye(6)
    return pin.Jlog6(_placement(pose))


def adjoint(pose: np.ndarray) -> np.ndarray:
    """Adjoint (6, 6) of a pose, acting on ``[linear; angular]`` twists: ``[[R, p^ R], [0, R]]``."""
    return _placement(pose).action


def inverse(pose: np.ndarray) -> np.ndarray:
    """Inverse pose ``wxyz_xyz``."""
    return _pose(_placement(pose).inverse())


def pose_vector(position: np.ndarray, quaternion: np.ndarray) -> np.ndarray:
    """``wxyz_xyz`` (7,) from a position (3,) and a unit quaternion ``[w, x, y, z]`` (4,)."""
    out = np.empty(7)
    out[:4] = quaternion
    out[4:] = position
    return out
