"""Frame pose task: position and orientation (6-D) of one frame in the world."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ...geometry import se3 as lie
from ..objective_kernels import placed_pose_term, pose_term
from .pose_target import PoseTargetTask
from .targets import block_rotation
from .task import require_target

if TYPE_CHECKING:
    from ..model import ControlModel

_EYE6 = np.eye(6)
_EYE3 = np.eye(3)
_ZERO6 = np.zeros(6)


class FramePoseTask(PoseTargetTask):
    """Drive frame ``b`` to a target pose ``T_t`` (6-D, mink's ``FrameTask`` up to sign).

    Error ``e = log(T_t^-1 T_b)`` (6,) ``[translation (m); rotation (rad)]``, the SE(3) log
    in the target's axes (zero at the target). Jacobian ``J = jlog(T_t^-1 T_b) B_b^T J_w``
    with ``J_w`` the world-aligned frame Jacobian and ``B_b = blkdiag(R_b, R_b)``.
    Feed-forward: the desired world-aligned frame velocity ``[p_dot (m/s); omega (rad/s)]``
    (6,), mapped by ``M = jlog B_b^T``. With ``gain = alpha/dt`` and no feed-forward this is
    the QP term of ``mink.FrameTask`` with ``cost**2`` as the diagonal weight.

    Args:
        frame: definition frame or link name.
        weight, gain, lm_damping, name: see :class:`Task`.
        weight_axes: ``"target"`` (W acts on ``e`` in the target's axes) or ``"world"``
            (W given in world axes, e.g. a world-frame covariance: the factor is rotated by
            ``B_t`` whenever the target changes).
    """

    OTHER_AXES = "world"

    def __init__(
        self,
        frame: str,
        weight: object = 1.0,
        gain: float | None = None,
        lm_damping: float = 0.0,
        weight_axes: str = "target",
        name: str | None = None,
    ):
        self.frame = frame
        self._handle = -1
        self._unit_key: np.ndarray | None = None  # the factor _unit was computed for
        self._unit = False
        super().__init__(weight_axes, weight, gain, lm_damping, name or f"pose:{frame}")

    def bind(self, model: ControlModel) -> None:
        super().bind(model)
        self._handle = model.frame(self.frame)

    # -- targets --------------------------------------------------------------------------

    def set_target_from_configuration(self, model: ControlModel) -> None:
        """Target = the frame's pose at the model's current configuration."""
        if self._handle < 0:
            self.bind(model)
        self.target = model.frame_pose(self._handle).copy()
        self._weight_changed()

    # -- evaluation -----------------------------------------------------------------------

    def _parts(self, model: ControlModel) -> tuple[np.ndarray, np.ndarray]:
        """Fill ``error``; return ``jlog(T_t^-1 T_b)`` (6, 6) and the body Jacobian (6, nv)."""
        require_target(self, self.target)
        self.error, jlog = lie.log_jlog(lie.inverse_multiply(self.target, model.frame_pose(self._handle)))
        return jlog, model.frame_jacobian_local(self._handle)

    def _evaluate(self, model: ControlModel) -> np.ndarray:
        jlog, body_jacobian = self._parts(model)
        np.matmul(jlog, body_jacobian, out=self.jacobian)
        # Feed-forward: world [p_dot; omega] -> body twist (B_b^T) -> error rate (jlog).
        return jlog @ block_rotation(model.frame_rotation(self._handle).T)

    def _unit_factor(self, factor: np.ndarray) -> bool:
        """Whether the factor is exactly the identity (weight 1: the products are skipped)."""
        if factor is not self._unit_key:
            self._unit_key = factor
            self._unit = bool(np.array_equal(factor, _EYE6))
        return self._unit

    def weighted_rows(self, model: ControlModel, dt: float, rows: np.ndarray, rhs: np.ndarray) -> float:
        # Fused per-tick path: rows = (F jlog) J_body; the same numbers as F @ compute().
        require_target(self, self.target)
        handle = self._handle
        error, jlog = lie.log_jlog(lie.inverse_multiply(self.target, model.frame_pose(handle)))
        self.error = error
        factor = self.effective_factor()
        gain = self.rate_gain(dt)
        # rhs = F b with b = M xi_ff - K e (target_velocity is refreshed by compute() only)
        if self._unit_factor(factor):
            np.dot(jlog, model.frame_jacobian_local(handle), out=rows)
            np.multiply(error, gain, out=rhs)
        else:
            np.matmul(factor @ jlog, model.frame_jacobian_local(handle), out=rows)
            np.matmul(factor, error, out=rhs)
            rhs *= gain
        if self._feedforward is not None:
            rhs += factor @ (jlog @ (block_rotation(model.frame_rotation(handle).T) @ self._feedforward))
        return self.lm_term(dt, rhs)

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
        # Fused path: error, rows, rhs and the H, c update in one kernel; the numbers of
        # weighted_rows (the reference) up to the order of the sums.
        if self.target is None:
            require_target(self, self.target)
        handle = self._handle
        gain = self.rate_gain(dt)
        feedforward = self._feedforward
        has_feedforward = feedforward is not None
        if not has_feedforward:
            feedforward = _ZERO6
        inputs = model.placement_inputs(handle)
        if inputs is not None:  # placement, body Jacobian and term in one call
            placed_pose_term(
                *inputs,
                self.target,
                self.effective_factor(),
                gain,
                feedforward,
                has_feedforward,
                self.error,
                rows,
                rhs,
                H,
                c,
                columns,
            )
        else:
            pose, jacobian = model.frame_pose_and_body_jacobian(handle)
            rotation = model.frame_rotation(handle) if has_feedforward else _EYE3
            pose_term(
                self.target,
                pose,
                jacobian,
                self.effective_factor(),
                gain,
                feedforward,
                rotation,
                has_feedforward,
                self.error,
                rows,
                rhs,
                H,
                c,
                columns,
            )
        return self.lm_term(dt, rhs)
