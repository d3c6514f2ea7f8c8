"""The per-tick QP data shared by the priority schemes, and the objective assembly (eq. 3.61):

    H = sum_k J_k^T W_k J_k + (lambda + sum_k mu_k) I,   c = -sum_k J_k^T W_k b_k

built as ``H = R^T R`` from the stacked weighted rows ``R = [F_1 J_1; F_2 J_2; ...]``
(``F_k^T F_k = W_k``) and ``c = -R^T r`` with ``r = [F_1 b_1; ...]`` (one product for all
tasks, as mink does). Buffers are allocated once per task list.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Callable, Sequence

import numpy as np

from ..solvers import QPSolution, QPSolver

if TYPE_CHECKING:
    from ..model import ControlModel
    from ..tasks import Task


class Objective:
    """Assembles ``(H, c)`` of a fixed list of tasks into preallocated buffers."""

    def __init__(self, tasks: Sequence["Task"], nv: int):
        self.tasks = list(tasks)
        self.nv = nv
        sizes = [t.dim for t in self.tasks]
        self._slices = []
        offset = 0
        for size in sizes:
            self._slices.append(slice(offset, offset + size))
            offset += size
        self.rows = np.zeros((offset, nv))
        self.rhs = np.zeros(offset)
        self.H = np.zeros((nv, nv))
        self.c = np.zeros(nv)
        self._diagonal = self.H.reshape(-1)[:: nv + 1]

    def assemble(self, model: "ControlModel", dt: float, damping: float) -> tuple[np.ndarray, np.ndarray]:
        """``(H (nv, nv), c (nv,))`` at the model's configuration (buffers reused)."""
        rows, rhs = self.rows, self.rhs
        mu = damping
        for task, block in zip(self.tasks, self._slices):
            mu += task.weighted_rows(model, dt, rows[block], rhs[block])
        if rows.shape[0]:
            np.matmul(rows.T, rows, out=self.H)
            np.matmul(rhs, rows, out=self.c)
            np.negative(self.c, out=self.c)
        else:
            self.H[:] = 0.0
            self.c[:] = 0.0
        self._diagonal += mu
        return self.H, self.c


@dataclass
class QPContext:
    """Everything a priority scheme needs for one tick (owned and refreshed by the controller).

    Attributes:
        model: kinematics at the tick's configuration.
        dt: tick (s).
        damping: lambda, added to every level's Hessian diagonal.
        make_solver: builds one QP backend per level (each keeps its own warm start).
        lower, upper: (nv,) merged box bounds (rad/s).
        G, h: stacked inequality rows, or None.
        A, b: stacked hard equality rows, or None.
    """

    model: "ControlModel"
    dt: float
    damping: float
    make_solver: Callable[[], QPSolver]
    lower: np.ndarray
    upper: np.ndarray
    G: np.ndarray | None = None
    h: np.ndarray | None = None
    A: np.ndarray | None = None
    b: np.ndarray | None = None
    solvers: list[QPSolver] = field(default_factory=list)

    def solve(self, level: int, H: np.ndarray, c: np.ndarray, A: np.ndarray | None = None,
              b: np.ndarray | None = None) -> QPSolution:
        """One QP with the tick's bounds and inequalities and the given equalities."""
        while len(self.solvers) <= level:
            self.solvers.append(self.make_solver())
        return self.solvers[level].solve(H, c, self.lower, self.upper, self.G, self.h, A, b)
