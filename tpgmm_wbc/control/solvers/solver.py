"""QP solver interface: ``min 1/2 x^T H x + c^T x`` s.t. ``lower <= x <= upper``,
``G x <= h``, ``A x = b``.

Every backend keeps its buffers between calls when the problem sizes do not change (a
control loop solves the same-shaped QP every tick; OSQP and ProxQP also keep their
workspace, DAQP is faster called afresh) and reports failure through
:class:`QPSolution` instead of raising. ``lower``/``upper`` may hold ``-inf``/``inf``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
from scipy.linalg.lapack import dposv

from .fast_path_kernels import box_optimum, unconstrained_optimum

# The unconstrained optimum is accepted when it is within this distance (rad/s) of the
# bounds, then clipped onto them: a joint resting on its limit (bound 0) with an optimum of
# +-1e-17 there is the QP's optimum to rounding (a strict test would send it to the backend).
_TOLERANCE = 1e-9
# After the unconstrained optimum violated a bound, it is not tried again for 1, 2, 4, ... up
# to this many solves (a bound that stays active costs the Cholesky at most every few ticks).
_MAX_BACKOFF = 8
# Active-set iterations of the compiled box path (fast_path_kernels.box_optimum) before the
# backend decides: a tick's QP has a few active bounds (Talos from home: 7-9, 10-16
# iterations), each iteration one Cholesky of the free block.
_BOX_ITERATIONS = 24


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
    keeps buffers or a workspace rebuilds them when this changes."""
    return c.shape[0], 0 if G is None else G.shape[0], 0 if A is None else A.shape[0]


class QPSolver(ABC):
    """One QP backend; subclasses implement :meth:`_solve`.

    Args:
        unconstrained_first: when there are no inequality or equality rows, first solve
            ``H x = -c`` (LAPACK ``dposv``, Cholesky) and return it if it satisfies the
            bounds: it is then the QP's optimum (what an active-set solver's first iterate
            would be), at a fraction of a solver call. Falls through to the backend when a
            bound is violated or H is not positive definite, and is skipped while the
            shortcut's last attempts violated a bound (backing off 1, 2, 4, ... 8 solves:
            the next one likely does too, but the shortcut is always tried again). On the
            compiled path, a violated bound is first tried as a box QP by a compiled active
            set (:func:`~.fast_path_kernels.box_optimum`), accepted only at its optimum.
        box_active_set: that second try (False: a violated bound goes to the backend).
        options: the backend's settings.
    """

    name: str = "solver"
    #: The fast path by one compiled call (:mod:`.fast_path_kernels`); False: LAPACK's
    #: ``dposv`` and the numpy bound test (the reference, the same optimum to rounding).
    compiled = True

    def __init__(self, unconstrained_first: bool = True, box_active_set: bool = True, **options: object):
        self.options = dict(options)
        self.unconstrained_first = unconstrained_first
        self.box_active_set = box_active_set
        self._scratch: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None  # the compiled path's
        self.calls = 0  # solves requested
        self.fast_solves = 0  # of which answered by the unconstrained fast path
        self._skip = 0  # solves left before the shortcut is tried again
        self._backoff = 1  # solves skipped after the next violation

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
            if self.unconstrained_first and G is None and A is None:
                if self._skip:
                    self._skip -= 1
                else:
                    x = self._unconstrained(H, c, lower, upper)
                    if x is not None:
                        self.fast_solves += 1
                        self._backoff = 1
                        return QPSolution(x, True, "optimum of the fast path (no bound active, or a box active set)", 0)
                    self._skip = self._backoff
                    self._backoff = min(2 * self._backoff, _MAX_BACKOFF)
            return self._solve(H, c, lower, upper, G, h, A, b)
        except Exception as exc:  # a backend error must not escape the control tick
            return QPSolution(np.zeros(c.shape[0]), False, f"{type(exc).__name__}: {exc}")

    def _unconstrained(self, H, c, lower, upper) -> np.ndarray | None:
        """``x = -H^-1 c`` (n,) if H is positive definite and x is within the bounds (to
        ``_TOLERANCE``, then clipped onto them), else None."""
        if not self.compiled:
            return self.unconstrained_reference(H, c, lower, upper)
        n = c.shape[0]
        if self._scratch is None or self._scratch[1].shape[0] != n:
            self._scratch = (np.zeros((n, n)), np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64))
        x = np.empty(n)  # a new array: it is the returned velocity
        bounded = lower is not None and upper is not None
        if not bounded and (lower is not None or upper is not None):
            return self.unconstrained_reference(H, c, lower, upper)
        lo, up = (lower, upper) if bounded else (x, x)
        factor, index, state = self._scratch
        if unconstrained_optimum(H, c, lo, up, bounded, _TOLERANCE, x, factor, index):
            return x
        # Some bounds active (e.g. a joint the posture pulls into its limit's margin): the
        # box QP's optimum by a compiled active set, accepted only where it is optimal.
        if (
            bounded
            and self.box_active_set
            and box_optimum(H, c, lower, upper, _TOLERANCE, _BOX_ITERATIONS, x, factor, index, state)
        ):
            return x
        return None

    @staticmethod
    def unconstrained_reference(H, c, lower, upper) -> np.ndarray | None:
        """The reference fast path: LAPACK's ``dposv`` and the numpy bound test."""
        _, x, info = dposv(H, c)
        if info != 0:
            return None
        np.negative(x, out=x)
        if lower is not None and not (lower <= x).all():
            if not (lower - _TOLERANCE <= x).all():
                return None
            np.maximum(x, lower, out=x)
        if upper is not None and not (x <= upper).all():
            if not (x <= upper + _TOLERANCE).all():
                return None
            np.minimum(x, upper, out=x)
        return x

    def clone(self) -> QPSolver:
        """A new solver with the same settings and its own buffers (one per QP level)."""
        return type(self)(
            unconstrained_first=self.unconstrained_first, box_active_set=self.box_active_set, **self.options
        )

    @abstractmethod
    def _solve(self, H, c, lower, upper, G, h, A, b) -> QPSolution: ...

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.options})"
