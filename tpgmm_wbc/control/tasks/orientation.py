"""Orientation task: the orientation of one frame (3-D)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ...geometry import quaternion_kernels as qk
from ...geometry import se3 as lie
from ..errors import TaskDefinitionError
from ..objective_kernels import orientation_term
from .targets import as_orientation
from .task import Task, require_target

if TYPE_CHECKING:
    from ..model import ControlModel

_ZERO3 = np.zeros(3)

WEIGHT_AXES = ("target", "world")


class OrientationTask(Task):
    """Drive the orientation ``R_b`` of ``frame`` to a target ``R_t``.

    Error ``e = log(R_t^T R_b)`` (3,) rad, the rotation vector in the target's axes (the
    rotation rows of :class:`FramePoseTask`); Jacobian ``J = Jr^-1(e) R_b^T J_w,angular``;
    feed-forward: the desired world angular velocity ``omega`` (3,) rad/s.

    Args:
        weight_axes: ``"target"`` or ``"world"`` (W given in world axes).
    """

    def __init__(
        self,
        frame: str,
        weight: object = 1.0,
        gain: float | None = None,
        lm_damping: float = 0.0,
        weight_axes: str = "target",
        name: str | None = None,
    ):
        if weight_axes not in WEIGHT_AXES:
            raise TaskDefinitionError("weight_axes", f"one of {', '.join(WEIGHT_AXES)}", repr(weight_axes))
        self.frame = frame
        self.weight_axes = weight_axes
        self.target: np.ndarray | None = None  # wxyz_xyz with zero translation
        self._handle = -1
        self._frame_pose = np.zeros(7)
        self._ff_map = np.zeros((3, 3))
        super().__init__(3, weight, gain, lm_damping, name or f"orientation:{frame}")

    def bind(self, model: ControlModel) -> None:
        super().bind(model)
        self._handle = model.frame(self.frame)

    def set_target(self, orientation: object) -> None:
        """Target orientation: unit quaternion ``[w, x, y, z]`` or rotation matrix (3, 3)."""
        self.target = lie.pose_vector(np.zeros(3), as_orientation(orientation, f"{self.name}.target"))
        self._weight_changed()

    def set_target_from_configuration(self, model: ControlModel) -> None:
        if self._handle < 0:
            self.bind(model)
        self.target = lie.pose_vector(np.zeros(3), model.frame_pose(self._handle)[:4])
        self._weight_changed()

    def set_gaussian(self, mean: object, covariance: object, scale: float = 1.0) -> None:
        """Learned orientation: mean quaternion (4,), covariance (3, 3) rad^2 on the rotation
        vector in ``weight_axes`` (a skill's world-axes covariance enters through
        :func:`tpgmm_wbc.skills.apply`)."""
        self.set_target(mean)
        self.set_weight_from_covariance(covariance, scale)

    def _rows_factor(self) -> np.ndarray:
        if self.weight_axes == "world" and self.target is not None:
            # the target was checked by set_target (as_orientation)
            return self._factor @ qk.to_matrix(self.target[:4])
        return self._factor

    def _evaluate(self, model: ControlModel) -> np.ndarray:
        require_target(self, self.target)
        frame_pose = self._frame_pose
        frame_pose[:4] = model.frame_pose(self._handle)[:4]
        # SE(3) helpers with zero translations: the angular part is the SO(3) log / jlog.
        error, jlog = lie.log_jlog(lie.inverse_multiply(self.target, frame_pose))
        self.error[:] = error[3:]
        np.matmul(jlog[3:, 3:], model.frame_rotation(self._handle).T, out=self._ff_map)
        np.matmul(self._ff_map, model.frame_jacobian(self._handle)[3:], out=self.jacobian)
        return self._ff_map

    def add_term(
        self,
        model: ControlModel,
        dt: float,
        rows: np.ndarray,
        rhs: np.ndarray,
        H: np.ndarray,
        c: np.ndarray,
        columns: np.ndarray,
    ) -> float:
        # Fused path (objective_kernels.orientation_term): the numbers of weighted_rows (the
        # reference) up to the order of the sums.
        require_target(self, self.target)
        handle = self._handle
        frame_pose = self._frame_pose
        frame_pose[:4] = model.frame_pose(handle)[:4]
        feedforward = self._feedforward
        orientation_term(
            self.target,
            frame_pose,
            model.frame_rotation(handle),
            model.frame_jacobian(handle),
            self.effective_factor(),
            self.rate_gain(dt),
            _ZERO3 if feedforward is None else feedforward,
            feedforward is not None,
            self.error,
            rows,
            rhs,
            H,
            c,
            columns,
        )
        return self.lm_term(dt, rhs)
