"""What the 6-D pose tasks share: a pose target and a weight given in chosen axes."""

from __future__ import annotations

import numpy as np

from ...checks import as_array
from ..errors import TaskDefinitionError
from .targets import as_pose, block_rotation, pose_rotation
from .task import Task


class PoseTargetTask(Task):
    """A task whose target is a pose ``wxyz_xyz`` (7,) and whose error is the SE(3) log in
    the target's axes (6,) ``[m; rad]``.

    The weight acts in the target's axes, or (``weight_axes == OTHER_AXES``, e.g. a
    covariance learned in world axes) in the axes the target is expressed in: the factor is
    then rotated by ``B_t = blkdiag(R_t, R_t)`` whenever the target changes
    (``e_other ~ B_t e``, so ``W_target = B_t^T W B_t`` and ``F_target = F B_t``).
    """

    #: The axes besides ``"target"`` a weight may be given in (set by each subclass).
    OTHER_AXES = "world"

    def __init__(self, weight_axes: str, weight: object, gain: float | None, lm_damping: float, name: str):
        allowed = ("target", self.OTHER_AXES)
        if weight_axes not in allowed:
            raise TaskDefinitionError("weight_axes", f"one of {', '.join(allowed)}", repr(weight_axes))
        self.weight_axes = weight_axes
        self.target: np.ndarray | None = None
        self._ff_map = np.zeros((6, 6))
        super().__init__(6, weight, gain, lm_damping, name)

    def set_target(self, position: object, orientation: object) -> None:
        """Target position (3,) m and orientation (unit quaternion wxyz or (3, 3))."""
        self.target = as_pose(position, orientation, f"{self.name}.target")
        self._weight_changed()

    def set_target_pose(self, pose: object) -> None:
        """Target as ``[w, x, y, z, px, py, pz]`` (7,) (mink's ``wxyz_xyz``)."""
        pose = as_array(pose, f"{self.name}.target", (7,))
        self.set_target(pose[4:], pose[:4])

    def set_gaussian(self, mean: object, covariance: object, scale: float = 1.0) -> None:
        """A learned pose Gaussian: ``mean = [p (3), e (4, wxyz)]`` -> target,
        ``W = scale * covariance^-1`` with ``covariance`` (6, 6) on ``[m; rad]`` in
        ``weight_axes`` (rotation part: the rotation vector's covariance, see
        :func:`tpgmm_wbc.geometry.quaternion.tangent_covariance`)."""
        mean = as_array(mean, f"{self.name}.mean", (7,))
        self.target = as_pose(mean[:3], mean[3:], f"{self.name}.mean")
        self.set_weight_from_covariance(covariance, scale)

    def _rows_factor(self) -> np.ndarray:
        if self.weight_axes == self.OTHER_AXES and self.target is not None:
            return self._factor @ block_rotation(pose_rotation(self.target))
        return self._factor
