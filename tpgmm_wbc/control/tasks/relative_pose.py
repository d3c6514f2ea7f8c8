"""Relative pose task: the pose of one frame in another (bimanual coordination)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ...geometry import se3 as lie
from ..errors import TaskDefinitionError
from .pose_target import PoseTargetTask
from .targets import block_rotation, pose_rotation
from .task import require_target

if TYPE_CHECKING:
    from ..model import ControlModel


class RelativePoseTask(PoseTargetTask):
    """Drive the pose ``T_rb`` of frame ``b`` in frame ``r`` (the root) to a target ``T_rt``.

    Error ``e = log(T_rt^-1 T_rb)`` (6,) ``[m; rad]`` in the target's axes. Jacobian
    ``J = jlog(T_rt^-1 T_rb) (B_b^T J_w,b - Ad(T_br) B_r^T J_w,r)`` (mink's
    ``RelativeFrameTask``, same sign). Feed-forward: the desired velocity of ``b`` relative to
    ``r``, ``[d/dt p_rb (m/s); omega_rb (rad/s)]`` (6,) in the root's axes.
    E.g. ``RelativePoseTask("left_tool", "right_tool")`` holds the hands' relative pose
    (thesis ch. 4.3.2 couples the arms in the other hand's frame).

    Args:
        frame: the regulated frame b.
        root: the frame r the target is expressed in.
        weight_axes: ``"target"`` or ``"root"`` (W in the root's axes).
    """

    OTHER_AXES = "root"

    def __init__(
        self,
        frame: str,
        root: str,
        weight: object = 1.0,
        gain: float | None = None,
        lm_damping: float = 0.0,
        weight_axes: str = "target",
        name: str | None = None,
    ):
        if frame == root:
            raise TaskDefinitionError("root", f"a frame other than {frame!r}", repr(root))
        self.frame, self.root = frame, root
        self._handle = self._root_handle = -1
        super().__init__(weight_axes, weight, gain, lm_damping, name or f"relative:{frame}@{root}")

    def bind(self, model: ControlModel) -> None:
        super().bind(model)
        self._handle = model.frame(self.frame)
        self._root_handle = model.frame(self.root)

    def set_target_from_configuration(self, model: ControlModel) -> None:
        """Target = the current relative pose."""
        if self._handle < 0:
            self.bind(model)
        self.target = lie.inverse_multiply(model.frame_pose(self._root_handle), model.frame_pose(self._handle))
        self._weight_changed()

    def _evaluate(self, model: ControlModel) -> np.ndarray:
        require_target(self, self.target)
        pose_b = model.frame_pose(self._handle)
        pose_r = model.frame_pose(self._root_handle)
        relative = lie.inverse_multiply(pose_r, pose_b)  # T_rb
        error_pose = lie.inverse_multiply(self.target, relative)  # T_tb
        error, jlog = lie.log_jlog(error_pose)
        self.error[:] = error
        body_b = block_rotation(model.frame_rotation(self._handle).T)
        body_r = block_rotation(model.frame_rotation(self._root_handle).T)
        ad_br = lie.adjoint(lie.inverse(relative))
        self.jacobian[:] = jlog @ (
            body_b @ model.frame_jacobian(self._handle) - (ad_br @ body_r) @ model.frame_jacobian(self._root_handle)
        )
        # Relative twist in root axes -> body twist of b relative to r: blkdiag(R_rb^T).
        np.matmul(jlog, block_rotation(pose_rotation(relative).T), out=self._ff_map)
        return self._ff_map
