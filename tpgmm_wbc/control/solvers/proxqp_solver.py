"""ProxQP (proxsuite, dense, augmented Lagrangian) called directly with native box
constraints; the workspace is re-initialised only when the sizes change."""

from __future__ import annotations

import numpy as np
import proxsuite

from .solver import QPSolution, QPSolver, problem_shape

_INF = 1e20
_SOLVED = {proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED}


class ProxqpSolver(QPSolver):
    """ProxQP. Options: ``eps_abs`` (default 1e-9; the error on v is about eps_abs divided by
    the smallest eigenvalue of H), ``eps_rel`` (0), ``max_iter`` (default 1000: an infeasible
    problem is reported in a few ms instead of ProxQP's default of seconds)... Each solve
    starts from the previous solution."""

    name = "proxqp"

    def __init__(self, unconstrained_first: bool = True, eps_abs: float = 1e-9, **options: object):
        options = {"eps_rel": 0.0, "max_iter": 1000, **options}
        super().__init__(unconstrained_first, eps_abs=eps_abs, **options)
        self._shape: tuple[int, int, int] | None = None
        self._qp = None

    def clone(self) -> ProxqpSolver:
        return ProxqpSolver(self.unconstrained_first, **self.options)

    def _solve(self, H, c, lower, upper, G, h, A, b) -> QPSolution:
        shape = n, k, r = problem_shape(c, G, A)
        lbox = np.full(n, -_INF) if lower is None else np.maximum(lower, -_INF)
        ubox = np.full(n, _INF) if upper is None else np.minimum(upper, _INF)
        lin = None if k == 0 else np.full(k, -_INF)
        if shape != self._shape:
            qp = proxsuite.proxqp.dense.QP(n, r, k, True)
            for key, value in self.options.items():
                setattr(qp.settings, key, value)
            qp.settings.verbose = False
            qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            qp.init(H, c, A if r else None, b if r else None, G if k else None, lin, h if k else None, lbox, ubox)
            self._qp, self._shape = qp, shape
        else:
            self._qp.update(
                H=H,
                g=c,
                A=A if r else None,
                b=b if r else None,
                C=G if k else None,
                l=lin,
                u=h if k else None,
                l_box=lbox,
                u_box=ubox,
            )
        self._qp.solve()
        results = self._qp.results
        status = results.info.status
        x = results.x
        if status not in _SOLVED or not np.isfinite(x).all():
            self._shape = None
            return QPSolution(np.zeros(n), False, str(status), int(results.info.iter))
        return QPSolution(np.array(x), True, str(status), int(results.info.iter))
