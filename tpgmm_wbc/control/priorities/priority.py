"""Base class of the priority schemes: how the tasks' terms are combined into QPs."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..result import SolveStatus

if TYPE_CHECKING:
    from ..model import ControlModel
    from ..tasks import Task
    from .context import QPContext


@dataclass(slots=True)
class Outcome:
    """What a priority scheme returns to the controller."""

    velocity: np.ndarray
    status: SolveStatus
    message: str = ""
    levels_solved: int = 0
    iterations: int = -1


class Priority(ABC):
    """A stack of tasks: ``levels`` (highest priority first), each a list of tasks summed."""

    #: Whether the scheme supports inequality and box limits.
    supports_inequalities = True
    #: Whether the objective is assembled by the compiled per-task path (soft priorities;
    #: False: the reference numpy path). Set by the controller before :meth:`bind`.
    fused = True

    def __init__(self, levels: list[list[Task]]):
        self.levels = levels

    @property
    def tasks(self) -> list[Task]:
        """Every task of the stack (each once)."""
        seen, out = set(), []
        for level in self.levels:
            for task in level:
                if id(task) not in seen:
                    seen.add(id(task))
                    out.append(task)
        return out

    def bind(self, model: ControlModel) -> None:
        """Bind every task to the model and allocate the per-level buffers."""
        for task in self.tasks:
            task.bind(model)
        self._allocate(model)

    @abstractmethod
    def _allocate(self, model: ControlModel) -> None: ...

    @abstractmethod
    def solve(self, ctx: QPContext) -> Outcome:
        """Joint velocity for this tick (never raises for solver failures)."""
