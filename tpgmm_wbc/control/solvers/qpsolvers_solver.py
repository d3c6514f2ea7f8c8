"""Any solver of the qpsolvers package (convenient, but it rebuilds the problem every call)."""

from __future__ import annotations

import numpy as np
import qpsolvers

from .solver import QPSolution, QPSolver


class QpsolversSolver(QPSolver):
    """``qpsolvers.solve_problem`` with the given backend name (e.g. "daqp", "osqp")."""

    def __init__(self, backend: str, unconstrained_first: bool = True, **options: object):
        super().__init__(unconstrained_first, **options)
        self.backend = backend
        self.name = f"qpsolvers:{backend}"

    def clone(self) -> QpsolversSolver:
        return QpsolversSolver(
            self.backend, self.unconstrained_first, box_active_set=self.box_active_set, **self.options
        )

    def _solve(self, H, c, lower, upper, G, h, A, b) -> QPSolution:
        problem = qpsolvers.Problem(H, c, G, h, A, b, lower, upper)
        solution = qpsolvers.solve_problem(problem, solver=self.backend, **self.options)
        x = solution.x
        if not solution.found or x is None or not np.isfinite(x).all():
            return QPSolution(np.zeros(c.shape[0]), False, "not found")
        return QPSolution(np.asarray(x), True, "found")
