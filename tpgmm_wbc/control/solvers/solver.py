"""QP solver interface: ``min 1/2 x^T H x + c^T x`` s.t. ``lower <= x <= upper``,
``G x <= h``, ``A x = b``.

Every backend keeps its workspace between calls when the problem sizes do not change (a
control loop solves the same-shaped QP every tick) and reports failure through
:class:`QPSolution` instead of raising. ``lower``/``upper`` may hold ``-inf``/``inf``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
from scipy.linalg.lapack import dposv

# A bound is "active" in a solution within this distance (rad/s).
_ACTIVE = 1e-9


@dataclass(slots=True)
class QPSolution:
    """Outcome of one QP solve.

    Attributes:
        x: (n,) solution (zeros when ``found`` is False).
        found: whether the solver reports an optimal solution.
        status: the solver's own status, in words.
        iterations: solver iterations (-1 if unknown).
    """

    x: np.ndarray
    found: bool
    status: str
    iterations: int = -1


def problem_shape(c: np.ndarray, G: np.ndarray | None, A: np.ndarray | None) -> tuple[int, int, int]:
    """``(n, k, r)``: variables, inequality rows and equality rows of a QP; a solver that
    keeps a workspace rebuilds it when this changes."""
    return c.shape[0], 0 if G is None else G.shape[0], 0 if A is None else A.shape[0]


class QPSolver(ABC):
    """One QP backend; subclasses implement :meth:`_solve`.

    Args:
        unconstrained_first: when there are no inequality or equality rows, first solve
            ``H x = -c`` (LAPACK ``dposv``, Cholesky) and return it if it satisfies the
            bounds: it is then the QP's optimum (what an active-set solver's first iterate
            would be), at a fraction of a solver call. Falls through to the backend when a
            bound is violated or H is not positive definite, and is skipped while the
            backend's last solution had an active bound (the next one likely has too).
        options: the backend's settings.
    """

    name: str = "solver"

    def __init__(self, unconstrained_first: bool = True, **options: object):
        self.options = dict(options)
        self.unconstrained_first = unconstrained_first
        self.calls = 0  # solves requested
        self.fast_solves = 0  # of which answered by the unconstrained fast path
        self._bounds_active = False

    def solve(
        self,
        H: np.ndarray,
        c: np.ndarray,
        lower: np.ndarray | None,
        upper: np.ndarray | None,
        G: np.ndarray | None = None,
        h: np.ndarray | None = None,
        A: np.ndarray | None = None,
        b: np.ndarray | None = None,
    ) -> QPSolution:
        """Solve the QP; never raises for numerical failures (``found=False`` instead)."""
        self.calls += 1
        try:
            if self.unconstrained_first and G is None and A is None and not self._bounds_active:
                _, x, info = dposv(H, c)
                if info == 0:
                    np.negative(x, out=x)
                    if (lower is None or (lower <= x).all()) and (upper is None or (x <= upper).all()):
                        self.fast_solves += 1
                        return QPSolution(x, True, "unconstrained optimum within bounds", 0)
            solution = self._solve(H, c, lower, upper, G, h, A, b)
            if self.unconstrained_first and solution.found:
                x = solution.x
                self._bounds_active = bool(
                    (lower is not None and (x <= lower + _ACTIVE).any())
                    or (upper is not None and (x >= upper - _ACTIVE).any())
                )
            return solution
        except Exception as exc:  # a backend error must not escape the control tick
            return QPSolution(np.zeros(c.shape[0]), False, f"{type(exc).__name__}: {exc}")

    def clone(self) -> QPSolver:
        """A new solver with the same settings and its own workspace (one per QP level)."""
        return type(self)(unconstrained_first=self.unconstrained_first, **self.options)

    @abstractmethod
    def _solve(self, H, c, lower, upper, G, h, A, b) -> QPSolution: ...

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.options})"
