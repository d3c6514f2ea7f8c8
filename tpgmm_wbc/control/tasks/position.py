"""Position task: the origin of one frame at a target point (3-D, world axes)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ...checks import as_array
from ..objective_kernels import position_term
from .task import Task, require_target

if TYPE_CHECKING:
    from ..model import ControlModel

_ZERO3 = np.zeros(3)


class PositionTask(Task):
    """Drive the origin of ``frame`` to a target point.

    Error ``e = p_b - p_t`` (3,) m, world axes; Jacobian: the linear rows of the world-aligned
    frame Jacobian (3, nv); feed-forward: the desired world velocity ``p_dot`` (3,) m/s.
    A learned position Gaussian: mean (3,) m, covariance (3, 3) m^2 in world axes.
    """

    def __init__(
        self,
        frame: str,
        weight: object = 1.0,
        gain: float | None = None,
        lm_damping: float = 0.0,
        name: str | None = None,
    ):
        self.frame = frame
        self.target: np.ndarray | None = None
        self._handle = -1
        super().__init__(3, weight, gain, lm_damping, name or f"position:{frame}")

    def bind(self, model: ControlModel) -> None:
        super().bind(model)
        self._handle = model.frame(self.frame)

    def set_target(self, position: object) -> None:
        """Target point (3,) m, world."""
        self.target = as_array(position, f"{self.name}.target", (3,)).copy()

    def set_target_from_configuration(self, model: ControlModel) -> None:
        if self._handle < 0:
            self.bind(model)
        self.target = model.frame_position(self._handle).copy()

    def set_gaussian(self, mean: object, covariance: object, scale: float = 1.0) -> None:
        """Learned target ``N(mean (3,), covariance (3, 3))``: target = mean, W = scale Sigma^-1."""
        self.set_target(mean)
        self.set_weight_from_covariance(covariance, scale)

    def _evaluate(self, model: ControlModel) -> None:
        require_target(self, self.target)
        np.subtract(model.frame_position(self._handle), self.target, out=self.error)
        self.jacobian[:] = model.frame_jacobian(self._handle)[:3]
        return None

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
        # Fused path (objective_kernels.position_term): the numbers of weighted_rows (the
        # reference) up to the order of the sums.
        require_target(self, self.target)
        handle = self._handle
        feedforward = self._feedforward
        position_term(
            model.frame_position(handle),
            self.target,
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
