"""Soft priorities: one QP, the weighted sum of every task's term (eq. 3.61; docs/method.md §7)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ..errors import TaskDefinitionError
from ..result import SolveStatus
from ..tasks import Task
from .context import Objective
from .priority import Outcome, Priority

#: Damping (relative to the Hessian's largest diagonal entry) of the one retry of a failed QP.
RETRY_DAMPING = 1e-2

if TYPE_CHECKING:
    from ..model import ControlModel
    from .context import QPContext


def check_tasks(tasks: object, name: str) -> list[Task]:
    """A non-empty list of distinct Task objects, or TaskDefinitionError."""
    try:
        tasks = list(tasks)  # type: ignore[arg-type]
    except TypeError:
        raise TaskDefinitionError(name, "a sequence of Task objects", type(tasks).__name__) from None
    bad = [t for t in tasks if not isinstance(t, Task)]
    if not tasks or bad:
        raise TaskDefinitionError(name, "a non-empty sequence of Task objects", repr(bad or tasks))
    if len({id(t) for t in tasks}) != len(tasks):
        raise TaskDefinitionError(name, "each task once", "a repeated task")
    return tasks


class SoftPriority(Priority):
    """``min_v sum_k 1/2 || J_k v - b_k ||^2_W_k + lambda/2 ||v||^2`` subject to the limits.

    The relative importance of tasks is their weights. Without active limits the optimum is
    ``v = (sum_k J_k^T W_k J_k + lambda I)^-1 sum_k J_k^T W_k b_k``, the product of the
    tasks' Gaussians mapped to joint space (docs/method.md §7).
    """

    def __init__(self, tasks: Sequence[Task]):
        super().__init__([check_tasks(tasks, "tasks")])

    def _allocate(self, model: ControlModel) -> None:
        self._objective = Objective(self.levels[0], model.nv, fuse_constant=True, fused=self.fused)

    def solve(self, ctx: QPContext) -> Outcome:
        H, c = self._objective.assemble(ctx.model, ctx.dt, ctx.damping)
        solution = ctx.solve(0, H, c, ctx.A, ctx.b)
        message = ""
        if not solution.found:
            # A near-singular H (no regularising task, tiny damping) with active bounds can make
            # active-set solvers report a feasible problem infeasible: retry once damped.
            first = solution.status
            retry = H + (RETRY_DAMPING * max(float(np.diagonal(H).max()), 1e-300)) * np.eye(H.shape[0])
            solution = ctx.solve(0, retry, c, ctx.A, ctx.b)
            if not solution.found:
                return Outcome(
                    np.zeros(ctx.model.nv), SolveStatus.FAILED, f"QP failed: {first}", 0, solution.iterations
                )
            message = f"solved by the damped retry (first attempt: {first})"
        return Outcome(solution.x, SolveStatus.SOLVED, message, 1, solution.iterations)
