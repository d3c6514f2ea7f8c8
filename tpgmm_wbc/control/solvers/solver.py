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


@dataclass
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


class QPSolver(ABC):
    """One QP backend; subclasses implement :meth:`_solve`."""

    name: str = "solver"

    def __init__(self, **options: object):
        self.options = dict(options)

    def solve(self, H: np.ndarray, c: np.ndarray, lower: np.ndarray | None, upper: np.ndarray | None,
              G: np.ndarray | None = None, h: np.ndarray | None = None, A: np.ndarray | None = None,
              b: np.ndarray | None = None) -> QPSolution:
        """Solve the QP; never raises for numerical failures (``found=False`` instead)."""
        try:
            return self._solve(H, c, lower, upper, G, h, A, b)
        except Exception as exc:  # a backend error must not escape the control tick
            return QPSolution(np.zeros(c.shape[0]), False, f"{type(exc).__name__}: {exc}")

    @abstractmethod
    def _solve(self, H, c, lower, upper, G, h, A, b) -> QPSolution: ...

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.options})"
