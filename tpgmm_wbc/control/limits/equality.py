"""Hard equality constraints: tasks satisfied exactly (e.g. feet fixed on the floor)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..errors import LimitDefinitionError
from ..tasks.task import Task
from .limit import EqualityLimit

if TYPE_CHECKING:
    from ..model import ControlModel


class EqualityConstraint(EqualityLimit):
    """``J v = b`` for a task (its Jacobian and desired rate ``b = M xi_ff - K e``; its weight
    is ignored). E.g. ``EqualityConstraint(FramePoseTask("left_foot", gain=...))`` with the
    target set to the foot's pose keeps the foot where it is (the feedback corrects drift).
    Like mink's ``constraints``.
    """

    def __init__(self, task: Task):
        if not isinstance(task, Task):
            raise LimitDefinitionError("task", "a Task", type(task).__name__)
        self.task = task
        self.name = f"equality:{task.name}"

    def bind(self, model: ControlModel) -> None:
        super().bind(model)
        self.task.bind(model)

    def equalities(self, model: ControlModel, dt: float) -> tuple[np.ndarray, np.ndarray]:
        return self.task.compute(model, dt)
