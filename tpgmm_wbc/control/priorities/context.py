"""The per-tick QP data shared by the priority schemes, and the objective assembly (eq. 3.61):

    H = sum_k J_k^T W_k J_k + (lambda + sum_k mu_k) I,   c = -sum_k J_k^T W_k b_k

built as ``H = R^T R`` from the stacked weighted rows ``R = [F_1 J_1; F_2 J_2; ...]``
(``F_k^T F_k = W_k``) and ``c = -R^T r`` with ``r = [F_1 b_1; ...]`` (one product for all
tasks, as mink does): the reference path. The fused path (``fused=True``, the soft
priorities' default) adds each task's term to ``H`` and ``c`` in place with one compiled call
per built-in task (:mod:`tpgmm_wbc.control.objective_kernels`; any other task through its
``weighted_rows`` and one compiled accumulation): the same terms, summed in another order.
Buffers are allocated once per task list.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..objective_kernels import add_diagonal, start
from ..solvers import QPSolution, QPSolver

if TYPE_CHECKING:
    from ..model import ControlModel
    from ..tasks import Task


class Objective:
    """Assembles ``(H, c)`` of a fixed list of tasks into preallocated buffers.

    Args:
        tasks: the tasks summed.
        nv: number of velocity coordinates.
        fuse_constant: add tasks whose Jacobian does not depend on q (posture) through a
            cached ``J^T W J`` and ``J^T W`` instead of stacking their rows (then ``rows``
            holds only the other tasks' rows; strict stacks need every row and pass False).
        fused: add each task's term in place (:meth:`Task.add_term`) instead of one product
            of the stacked rows (the reference path); only with ``fuse_constant``.
    """

    def __init__(self, tasks: Sequence[Task], nv: int, fuse_constant: bool = False, fused: bool = False):
        self.tasks = list(tasks)
        self.nv = nv
        self.fused = bool(fused and fuse_constant)
        self._varying = [t for t in self.tasks if t.jacobian_varies or not fuse_constant]
        self._constant = [t for t in self.tasks if not (t.jacobian_varies or not fuse_constant)]
        offset = sum(task.dim for task in self._varying)
        self.rows = np.zeros((offset, nv))
        self.rhs = np.zeros(offset)
        # (task, its rows, its rhs) with the views built once
        self._blocks = []
        offset = 0
        for task in self._varying:
            self._blocks.append((task, self.rows[offset : offset + task.dim], self.rhs[offset : offset + task.dim]))
            offset += task.dim
        self.H = np.zeros((nv, nv))
        self.c = np.zeros(nv)
        self._diagonal = self.H.reshape(-1)[:: nv + 1]
        # Cache of the constant tasks' J^T W J (summed) and J^T W (nv, m), keyed by the
        # identity of each task's factor and Jacobian arrays (replaced, never mutated).
        self._constant_key: list[object] = [None] * len(self._constant)
        self._constant_H = np.zeros((nv, nv))
        self._constant_maps: list[np.ndarray] = [np.zeros((nv, t.dim)) for t in self._constant]
        self._scratch = np.zeros(nv)
        self._columns = np.zeros(nv, dtype=np.int64)  # scratch of the kernels
        # constant tasks with a compiled share of c (posture), else None
        self._constant_fused = [getattr(t, "add_constant_rhs", None) for t in self._constant]

    def _refresh_constant(self) -> None:
        self._constant_H[:] = 0.0
        for i, task in enumerate(self._constant):
            weighted = task.effective_factor() @ task.jacobian
            self._constant_H += weighted.T @ weighted
            self._constant_maps[i] = np.ascontiguousarray(weighted.T @ task.effective_factor())
            self._constant_key[i] = (task.effective_factor(), task.jacobian)

    def assemble(self, model: ControlModel, dt: float, damping: float) -> tuple[np.ndarray, np.ndarray]:
        """``(H (nv, nv), c (nv,))`` at the model's configuration (buffers reused)."""
        if self.fused:
            return self._assemble_fused(model, dt, damping)
        return self.assemble_reference(model, dt, damping)

    def _assemble_fused(self, model: ControlModel, dt: float, damping: float) -> tuple[np.ndarray, np.ndarray]:
        H, c, columns = self.H, self.c, self._columns
        mu = 0.0  # the LM terms, added to the diagonal after the damping
        if self._constant:
            for i, task in enumerate(self._constant):
                key = self._constant_key[i]
                if key is None or key[0] is not task.effective_factor() or key[1] is not task.jacobian:
                    self._refresh_constant()  # a weight (or a task's matrix) was replaced
                    break
            if self._constant_fused[0] is None:
                start(H, self._constant_H, c, damping)
            for i, task in enumerate(self._constant):
                fused = self._constant_fused[i]
                if fused is not None:
                    # the first one also starts H = constant_H + damping I, c = 0 (one call fewer)
                    fused(model, dt, self._constant_maps[i], c, (H, self._constant_H, damping) if i == 0 else None)
                    b = task.target_velocity
                else:
                    jac, b = task.compute(model, dt)
                    if jac is not self._constant_key[i][1]:  # compute replaced its matrix
                        self._refresh_constant()
                        start(H, self._constant_H, self._scratch, damping)  # (c is kept)
                    np.dot(self._constant_maps[i], b, out=self._scratch)
                    c -= self._scratch
                if task.lm_damping > 0.0:
                    weighted = task.effective_factor() @ b
                    mu += task.lm_damping * dt * dt * float(weighted @ weighted)
        else:
            start(H, self._constant_H, c, damping)  # (no constant task: constant_H is zero)
        for task, task_rows, task_rhs in self._blocks:
            mu += task.add_term(model, dt, task_rows, task_rhs, H, c, columns)
        if mu != 0.0:
            add_diagonal(H, mu)
        return H, c

    def assemble_reference(self, model: ControlModel, dt: float, damping: float) -> tuple[np.ndarray, np.ndarray]:
        """The reference assembly: every task's ``weighted_rows``, then ``H = R^T R`` (one product)."""
        rows, rhs, H, c = self.rows, self.rhs, self.H, self.c
        mu = damping
        for task, task_rows, task_rhs in self._blocks:
            mu += task.weighted_rows(model, dt, task_rows, task_rhs)
        if rows.shape[0]:
            # np.dot: the same BLAS products as np.matmul with less call overhead per tick
            np.dot(rows.T, rows, out=H)
            np.dot(rhs, rows, out=c)
            np.negative(c, out=c)
        else:
            H[:] = 0.0
            c[:] = 0.0
        if self._constant:
            stale = False
            for i, task in enumerate(self._constant):
                jac, _ = task.compute(model, dt)
                key = self._constant_key[i]
                stale = stale or key is None or key[0] is not task.effective_factor() or key[1] is not jac
            if stale:  # a weight (or a task's matrix) was replaced
                self._refresh_constant()
            for i, task in enumerate(self._constant):
                b = task.target_velocity
                np.dot(self._constant_maps[i], b, out=self._scratch)
                c -= self._scratch
                if task.lm_damping > 0.0:
                    weighted = task.effective_factor() @ b
                    mu += task.lm_damping * dt * dt * float(weighted @ weighted)
            H += self._constant_H
        self._diagonal += mu
        return H, c


@dataclass
class QPContext:
    """Everything a priority scheme needs for one tick (owned and refreshed by the controller).

    Attributes:
        model: kinematics at the tick's configuration.
        dt: tick (s).
        damping: lambda, added to every level's Hessian diagonal.
        make_solver: builds one QP backend per level (each keeps its own buffers and shortcut state).
        lower, upper: (nv,) merged box bounds (rad/s).
        G, h: stacked inequality rows, or None.
        A, b: stacked hard equality rows, or None.
        solver_seconds: time spent inside the QP backends this tick (the rest of a solve is
            building the problem).
    """

    model: ControlModel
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
    solver_seconds: float = 0.0

    def solver(self, level: int) -> QPSolver:
        """The QP backend of one level (created on first use, then kept)."""
        while len(self.solvers) <= level:
            self.solvers.append(self.make_solver())
        return self.solvers[level]

    def solve(
        self, level: int, H: np.ndarray, c: np.ndarray, A: np.ndarray | None = None, b: np.ndarray | None = None
    ) -> QPSolution:
        """One QP with the tick's bounds and inequalities and the given equalities."""
        start = time.perf_counter()
        solution = self.solver(level).solve(H, c, self.lower, self.upper, self.G, self.h, A, b)
        self.solver_seconds += time.perf_counter() - start
        return solution
