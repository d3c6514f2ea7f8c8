"""DAQP (dual active set, dense) called directly: simple bounds stay bounds (qpsolvers turns
them into general rows for mink). One ``daqp.solve`` call per QP: on the control tick's QPs it
is faster than updating a kept ``daqp.Model`` (17 vs 27 us fixed, 12 vs 22 us floating Talos,
benchmarks/bench_controller.py problem); only the bound and row buffers are reused."""

from __future__ import annotations

import daqp
import numpy as np

from .solver import QPSolution, QPSolver, problem_shape

# DAQP treats |bound| >= 1e30 as infinite.
_INF = 1e30
_EQUALITY = 5

_STATUS = {
    1: "optimal",
    2: "soft optimal",
    -1: "infeasible",
    -2: "cycling",
    -3: "unbounded",
    -4: "iteration limit",
    -5: "nonconvex",
    -6: "initial working set overdetermined",
}


class DaqpSolver(QPSolver):
    """DAQP. Options are DAQP settings (``primal_tol``, ``dual_tol``, ``iter_limit``, ...).
    The bound, sense and row buffers are reused while the problem's sizes are unchanged."""

    name = "daqp"

    def __init__(self, unconstrained_first: bool = True, **options: object):
        super().__init__(unconstrained_first, **options)
        self._shape: tuple[int, int, int] | None = None

    def clone(self) -> DaqpSolver:
        return DaqpSolver(self.unconstrained_first, **self.options)

    def _arrays(self, n: int, k: int, r: int) -> None:
        m = n + k + r
        self._bupper = np.empty(m)
        self._blower = np.empty(m)
        self._blower[n : n + k] = -_INF
        self._sense = np.zeros(m, dtype=np.int32)
        self._sense[n + k :] = _EQUALITY
        self._rows = np.empty((k + r, n))
        self._shape = (n, k, r)

    def _solve(self, H, c, lower, upper, G, h, A, b) -> QPSolution:
        shape = n, k, r = problem_shape(c, G, A)
        if shape != self._shape:
            self._arrays(n, k, r)
        bu, bl, rows = self._bupper, self._blower, self._rows
        if upper is None:
            bu[:n] = _INF
        else:
            np.minimum(upper, _INF, out=bu[:n])
        if lower is None:
            bl[:n] = -_INF
        else:
            np.maximum(lower, -_INF, out=bl[:n])
        if k:
            bu[n : n + k] = h
            rows[:k] = G
        if r:
            bu[n + k :] = b
            bl[n + k :] = b
            rows[k:] = A
        x, _, flag, info = daqp.solve(H, c, rows, bu, bl, self._sense, **self.options)
        if flag < 1 or not np.isfinite(x).all():
            return QPSolution(np.zeros(n), False, _STATUS.get(flag, f"exit flag {flag}"), int(info["iterations"]))
        return QPSolution(np.asarray(x), True, _STATUS.get(flag, "optimal"), int(info["iterations"]))
