"""Selection task: some coordinates of another task (e.g. only the height of a hand)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ..errors import TaskDefinitionError
from .task import Task

if TYPE_CHECKING:
    from ..model import ControlModel


class SelectionTask(Task):
    """Rows ``S`` of a task: error ``S e``, Jacobian ``S J``, rate ``S b`` (k = len(rows)).

    The wrapped task's targets, gain and feed-forward are used (set them on it); this task's
    own weight (k, k) replaces the wrapped task's. E.g. the vertical position of thesis
    §6.3.4 is ``SelectionTask(PositionTask("tool"), [2])``.

    Args:
        task: the wrapped task.
        rows: indices of its coordinates to keep (distinct, in range).
    """

    def __init__(
        self, task: Task, rows: Sequence[int], weight: object = 1.0, lm_damping: float = 0.0, name: str | None = None
    ):
        rows = [int(r) for r in rows]
        if not isinstance(task, Task):
            raise TaskDefinitionError("task", "a Task", type(task).__name__)
        if not rows or len(set(rows)) != len(rows) or min(rows) < 0 or max(rows) >= task.dim:
            raise TaskDefinitionError("rows", f"distinct indices in [0, {task.dim})", repr(rows))
        self.task = task
        self.rows = np.array(rows, dtype=int)
        super().__init__(len(rows), weight, task.gain, lm_damping, name or f"{task.name}{rows}")

    def bind(self, model: ControlModel) -> None:
        self.task.bind(model)
        super().bind(model)

    def _evaluate(self, model: ControlModel) -> None:
        return None

    def compute(self, model: ControlModel, dt: float) -> tuple[np.ndarray, np.ndarray]:
        jacobian, b = self.task.compute(model, dt)
        self.error = self.task.error[self.rows]
        self.jacobian = jacobian[self.rows]
        self.target_velocity = b[self.rows]
        return self.jacobian, self.target_velocity
