"""DAQP (dual active set, dense) called directly: simple bounds stay bounds (qpsolvers turns
them into general rows for mink), and the workspace is reused across ticks (``daqp.Model``)."""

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
    The previous active set is reused while the problem's sizes are unchanged."""

    name = "daqp"

    def __init__(self, unconstrained_first: bool = True, **options: object):
        super().__init__(unconstrained_first, **options)
        self._shape: tuple[int, int, int] | None = None
        self._model: daqp.Model | None = None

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

    def _solve(self, H, c, lower, upper, G, h, A, b) -> QPSolution:
        shape = n, k, r = problem_shape(c, G, A)
        new = shape != self._shape
        if new:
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
        if new:
            self._model = daqp.Model()
            if self.options:
                self._model.settings = dict(self.options)
            self._model.setup(H, c, rows, bu, bl, self._sense)
            self._shape = shape
        else:
            self._model.update(H=H, f=c, A=rows if k + r else None, bupper=bu, blower=bl)
        x, _, flag, info = self._model.solve()
        if flag < 1 or not np.isfinite(x).all():
            self._shape = None  # do not warm start from a failed active set
            return QPSolution(np.zeros(n), False, _STATUS.get(flag, f"exit flag {flag}"), int(info["iterations"]))
        return QPSolution(np.asarray(x), True, _STATUS.get(flag, "optimal"), int(info["iterations"]))
