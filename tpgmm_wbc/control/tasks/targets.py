"""Parsing of task targets given by users or learned models (positions, orientations, poses)."""

from __future__ import annotations

import numpy as np

from ...checks import as_array
from ...errors import ShapeError
from ...geometry import quaternion as quat
from ...geometry import se3 as lie


def as_orientation(value: object, name: str) -> np.ndarray:
    """A unit quaternion ``[w, x, y, z]`` (4,) from a quaternion (4,) or a rotation (3, 3).

    Raises:
        ShapeError, NonFiniteError, QuaternionError: malformed or not a rotation.
    """
    if type(value) is np.ndarray and value.shape == (4,):  # the per-tick case: check_unit checks it all
        return quat.check_unit(value, name)
    array = as_array(value, name)
    if array.shape == (4,):
        return quat.check_unit(array, name)
    if array.shape == (3, 3):
        return quat.from_matrix(array)
    raise ShapeError(name, "a unit quaternion [w, x, y, z] (4,) or a rotation matrix (3, 3)", f"shape {array.shape}")


def as_pose(position: object, orientation: object, name: str) -> np.ndarray:
    """``wxyz_xyz`` (7,) from a position (3,) m and an orientation (quaternion or matrix)."""
    p = as_array(position, f"{name}.position", (3,))
    return lie.pose_vector(p, as_orientation(orientation, f"{name}.orientation"))


def pose_rotation(pose: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of a ``wxyz_xyz`` pose."""
    return quat.to_matrix(pose[:4])


def block_rotation(rotation: np.ndarray) -> np.ndarray:
    """``blkdiag(R, R)`` (6, 6): rotates ``[linear; angular]`` twists."""
    out = np.zeros((6, 6))
    out[:3, :3] = rotation
    out[3:, 3:] = rotation
    return out
