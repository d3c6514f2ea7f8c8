"""SE(3) and SO(3) helpers for the pose tasks (pure functions on ``[w, x, y, z, px, py, pz]``).

Conventions are mink's (its ``SE3`` class; Solà et al., "A micro Lie theory"): a pose is
stored as ``wxyz_xyz`` (7,), tangent vectors are ``[linear (3); angular (3)]``, ``log`` is the
SE(3) logarithm and ``jlog(T)`` the inverse right Jacobian ``Jr^-1(log T)``, so that
``log(T exp(xi)) ~ log(T) + jlog(T) xi`` for a small body twist ``xi``.

mink's compiled helpers (``mink.lie._lie_ops_c``) are used when present, with mink's
pure-Python ``SE3`` as the fallback: the controller's pose errors and Jacobians are then the
very numbers mink computes (the mink-equivalence test relies on it).

Functions: ``pose_from_matrix(R, p)``, ``inverse_multiply(a, b) = a^-1 b``, ``log(T)`` (6,),
``jlog(T)`` (6, 6), ``adjoint(T)`` (6, 6), ``inverse(T)``, ``pose_vector(p, e)``.
"""

from __future__ import annotations

import numpy as np

try:  # compiled, ~0.5 us per call
    from mink.lie import _lie_ops_c as _native
except ImportError:  # pragma: no cover - depends on the mink build
    _native = None

from mink.lie import SE3, SO3


def _pose_from_matrix_py(rotation: np.ndarray, position: np.ndarray) -> np.ndarray:
    return SE3.from_rotation_and_translation(SO3.from_matrix(rotation), position).wxyz_xyz


def pose_from_matrix(rotation: np.ndarray, position: np.ndarray) -> np.ndarray:
    """``wxyz_xyz`` (7,) of a rotation (3, 3) (C order) and a position (3,) m."""
    if _native is not None:
        return _native.xmat_xpos_to_wxyz_xyz(rotation.reshape(9), position)
    return _pose_from_matrix_py(rotation, position)


def _inverse_multiply_py(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a^-1 b`` of two poses ``wxyz_xyz``."""
    return (SE3(wxyz_xyz=a).inverse() @ SE3(wxyz_xyz=b)).wxyz_xyz


def _log_py(pose: np.ndarray) -> np.ndarray:
    """SE(3) logarithm (6,) ``[linear; angular]`` of a pose ``wxyz_xyz``."""
    return SE3(wxyz_xyz=pose).log()


def _jlog_py(pose: np.ndarray) -> np.ndarray:
    """Inverse right Jacobian (6, 6) of the SE(3) logarithm at ``pose``."""
    return SE3(wxyz_xyz=pose).jlog()


def _adjoint_py(pose: np.ndarray) -> np.ndarray:
    """Adjoint (6, 6) of a pose, acting on ``[linear; angular]`` twists."""
    return SE3(wxyz_xyz=pose).adjoint()


def _inverse_py(pose: np.ndarray) -> np.ndarray:
    """Inverse pose ``wxyz_xyz``."""
    return SE3(wxyz_xyz=pose).inverse().wxyz_xyz


# Per-tick functions: the compiled ones themselves when available (no wrapper call).
inverse_multiply = _native.se3_inverse_multiply if _native is not None else _inverse_multiply_py
log = _native.se3_log if _native is not None else _log_py
jlog = _native.se3_jlog if _native is not None else _jlog_py
adjoint = _native.se3_adjoint if _native is not None else _adjoint_py
inverse = _native.se3_inverse if _native is not None else _inverse_py


def pose_vector(position: np.ndarray, quaternion: np.ndarray) -> np.ndarray:
    """``wxyz_xyz`` (7,) from a position (3,) and a unit quaternion ``[w, x, y, z]`` (4,)."""
    out = np.empty(7)
    out[:4] = quaternion
    out[4:] = position
    return out
