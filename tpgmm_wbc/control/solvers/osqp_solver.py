"""OSQP (ADMM, sparse) called directly: the workspace is set up once per problem size and
its numbers updated every tick (qpsolvers rebuilds it on every call)."""

from __future__ import annotations

import numpy as np
import osqp
import scipy.sparse as sp

from .solver import QPSolution, QPSolver, problem_shape


class OsqpSolver(QPSolver):
    """OSQP with a dense pattern (upper triangle of H; bounds, G and A rows stacked).

    Options are OSQP settings; defaults: ``eps_abs = eps_rel = 1e-9``, ``max_iter`` 20000.
    Polishing (exact solution on the detected active set) runs as a second, warm-started
    solve only when some constraint is active: OSQP prints a line on every polish attempt
    without an active set, whatever ``verbose`` says.
    """

    name = "osqp"

    def clone(self) -> OsqpSolver:
        return OsqpSolver(
            self.unconstrained_first, box_active_set=self.box_active_set, polishing=self.polish, **self.options
        )

    def __init__(self, unconstrained_first: bool = True, **options: object):
        settings = {"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iter": 20000, "verbose": False}
        settings.update(options)
        self.polish = bool(settings.pop("polishing", True))
        super().__init__(unconstrained_first, **settings)
        self._shape: tuple[int, int, int] | None = None
        self._solver: osqp.OSQP | None = None

    def _setup_pattern(self, n: int, k: int, r: int) -> None:
        rows, cols = np.triu_indices(n)
        order = np.lexsort((rows, cols))  # CSC: column-major
        self._p_rows, self._p_cols = rows[order], cols[order]
        m = n + k + r
        pattern = np.zeros((m, n), dtype=bool)
        pattern[np.arange(n), np.arange(n)] = True
        pattern[n:] = True
        a_cols, a_rows = np.nonzero(pattern.T)  # column-major order
        self._a_rows, self._a_cols = a_rows, a_cols
        self._full = np.zeros((m, n))
        self._full[np.arange(n), np.arange(n)] = 1.0
        self._l = np.empty(m)
        self._u = np.empty(m)
        self._l[n : n + k] = -np.inf

    def _solve(self, H, c, lower, upper, G, h, A, b) -> QPSolution:
        shape = n, k, r = problem_shape(c, G, A)
        new = shape != self._shape
        if new:
            self._setup_pattern(n, k, r)
        full, lo, u = self._full, self._l, self._u
        if k:
            full[n : n + k] = G
            u[n : n + k] = h
        if r:
            full[n + k :] = A
            lo[n + k :] = b
            u[n + k :] = b
        lo[:n] = -np.inf if lower is None else lower
        u[:n] = np.inf if upper is None else upper
        px = H[self._p_rows, self._p_cols]
        ax = full[self._a_rows, self._a_cols]
        if new:
            m = n + k + r
            indptr_p = np.concatenate([[0], np.cumsum(np.bincount(self._p_cols, minlength=n))])
            indptr_a = np.concatenate([[0], np.cumsum(np.bincount(self._a_cols, minlength=n))])
            P = sp.csc_matrix((px, self._p_rows, indptr_p), shape=(n, n))
            Acsc = sp.csc_matrix((ax, self._a_rows, indptr_a), shape=(m, n))
            self._solver = osqp.OSQP()
            self._solver.setup(P=P, q=c, A=Acsc, l=lo, u=u, polishing=False, **self.options)
            self._shape = shape
        else:
            self._solver.update(Px=px, q=c, Ax=ax, l=lo, u=u)
        result = self._solver.solve(raise_error=False)
        if self.polish and result.info.status_val == 1 and np.abs(result.y).max(initial=0.0) > 1e-9:
            self._solver.update_settings(polishing=True)
            result = self._solver.solve(raise_error=False)
            self._solver.update_settings(polishing=False)
        x = result.x
        found = result.info.status_val == 1 and x is not None and np.isfinite(x).all()
        if not found:
            self._shape = None
            return QPSolution(np.zeros(n), False, str(result.info.status), int(result.info.iter))
        return QPSolution(np.array(x), True, str(result.info.status), int(result.info.iter))
