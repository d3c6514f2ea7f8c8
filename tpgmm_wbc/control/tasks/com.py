"""Centre-of-mass task (3-D, world axes)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ...checks import as_array
from .task import Task, require_target

if TYPE_CHECKING:
    from ..model import ControlModel


class ComTask(Task):
    """Drive the robot's centre of mass to a target point.

    Error ``e = c(q) - c_t`` (3,) m, world; Jacobian ``J_com`` (3, nv); feed-forward: the
    desired CoM velocity (3,) m/s. Scene objects are not part of the robot's mass.
    """

    def __init__(
        self, weight: object = 1.0, gain: float | None = None, lm_damping: float = 0.0, name: str | None = None
    ):
        self.target: np.ndarray | None = None
        super().__init__(3, weight, gain, lm_damping, name or "com")

    def set_target(self, position: object) -> None:
        """Target CoM (3,) m, world."""
        self.target = as_array(position, f"{self.name}.target", (3,)).copy()

    def set_target_from_configuration(self, model: ControlModel) -> None:
        if self._model is not model:
            self.bind(model)
        self.target = model.com().copy()

    def set_gaussian(self, mean: object, covariance: object, scale: float = 1.0) -> None:
        self.set_target(mean)
        self.set_weight_from_covariance(covariance, scale)

    def _evaluate(self, model: ControlModel) -> None:
        require_target(self, self.target)
        np.subtract(model.com(), self.target, out=self.error)
        self.jacobian[:] = model.com_jacobian()
        return None
