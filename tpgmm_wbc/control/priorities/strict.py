"""Strict (lexicographic) priorities: a sequence of QPs, or null-space projection.

Sequential QPs (``method="qp"``): level i minimises its tasks' weighted sum (plus the
damping) subject to the limits and to keeping the optimum of every level above:
``Jbar_<i (v - v*_{i-1}) = 0``, with ``Jbar_<i`` the stacked weighted Jacobians of the levels
above (and the hard equalities). The kept rows are passed to the solver as an orthonormal
basis of their row space (SVD, directions with singular value below ``rank_tolerance``
times the largest are dropped), so redundant or rank-deficient levels never make the
equalities degenerate. When the stack leaves freedom, a last QP takes the minimum-norm
velocity in it (well conditioned, unlike a tiny damping).

Null-space projection (``method="nullspace"``; no inequalities or bounds allowed), the
closed form that the QPs reproduce when no inequality is active:

    v_1 = J_1^+ b_1,  v_i = v_{i-1} + (J_i N_{i-1})^+ (b_i - J_i v_{i-1}),
    N_i = N_{i-1} - (J_i N_{i-1})^+ J_i N_{i-1}

i.e. ``v = J_1^+ b_1 + N_1 (J_2 N_1)^+ (b_2 - J_2 J_1^+ b_1)`` for two levels (rows weighted by
``F_k``; hard equalities as level 0). ``method="auto"`` picks null-space projection when the
controller has no bounds or inequality limits.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Sequence

import numpy as np

from ..errors import TaskDefinitionError
from ..result import SolveStatus
from ..tasks import Task
from ..tasks.hierarchy import damped_pinv
from .context import Objective
from .priority import Outcome, Priority
from .soft import check_tasks

if TYPE_CHECKING:
    from ..model import ControlModel
    from .context import QPContext

METHODS = ("qp", "nullspace", "auto")


def orthonormal_rows(matrix: np.ndarray, tolerance: float) -> np.ndarray:
    """Orthonormal basis (r, n) of the row space of ``matrix`` (SVD, relative ``tolerance``)."""
    if matrix.shape[0] == 0:
        return matrix
    _, s, vt = np.linalg.svd(matrix, full_matrices=False)
    if s.size == 0 or s[0] == 0.0:
        return vt[:0]
    return vt[: int(np.count_nonzero(s > tolerance * s[0]))]


def nullspace_solution(jacobians: Sequence[np.ndarray], targets: Sequence[np.ndarray], rcond: float = 1e-10,
                       damping: float = 0.0) -> np.ndarray:
    """Strict hierarchy by recursive null-space projection (see the module docstring).

    Args:
        jacobians: per level (m_i, nv), highest priority first.
        targets: per level (m_i,) desired rates.
        rcond: pseudo-inverse cut-off; damping: optional damped least squares.
    """
    nv = jacobians[0].shape[1]
    v = np.zeros(nv)
    projector = np.eye(nv)
    for jac, target in zip(jacobians, targets):
        projected = jac @ projector
        pinv = damped_pinv(projected, damping, rcond)
        v = v + pinv @ (target - jac @ v)
        projector = projector - pinv @ projected
    return v


class StrictPriority(Priority):
    """Lexicographic stack of levels (each a list of tasks summed with their weights).

    Args:
        levels: highest priority first; each a task or a sequence of tasks.
        method: ``"qp"``, ``"nullspace"`` or ``"auto"`` (see the module docstring).
        damping: per-level extra damping (added to the controller's); a float for all levels
            or one per level.
        rank_tolerance: relative singular-value cut-off for the kept rows / pseudo-inverses.
        minimum_norm: solve the final minimum-norm QP when the levels leave freedom.
    """

    def __init__(self, levels: Sequence[Task | Sequence[Task]], method: str = "qp",
                 damping: float | Sequence[float] = 0.0, rank_tolerance: float = 1e-9, minimum_norm: bool = True):
        if method not in METHODS:
            raise TaskDefinitionError("method", f"one of {', '.join(METHODS)}", repr(method))
        levels = [check_tasks([lv] if isinstance(lv, Task) else lv, f"levels[{i}]") for i, lv in enumerate(levels)]
        if not levels:
            raise TaskDefinitionError("levels", "at least one level", "none")
        if len({id(t) for lv in levels for t in lv}) != sum(len(lv) for lv in levels):
            raise TaskDefinitionError("levels", "each task in one level only", "a task in several levels")
        dampings = [float(damping)] * len(levels) if np.isscalar(damping) else [float(d) for d in damping]
        if len(dampings) != len(levels) or not all(np.isfinite(d) and d >= 0 for d in dampings):
            raise TaskDefinitionError("damping", f"a value >= 0 or {len(levels)} of them", repr(damping))
        if not 0.0 < rank_tolerance < 1.0:
            raise TaskDefinitionError("rank_tolerance", "a value in (0, 1)", repr(rank_tolerance))
        super().__init__(levels)
        self.method = method
        self.dampings = dampings
        self.rank_tolerance = float(rank_tolerance)
        self.minimum_norm = minimum_norm

    @property
    def supports_inequalities(self) -> bool:  # type: ignore[override]
        return self.method != "nullspace"

    def _allocate(self, model: "ControlModel") -> None:
        self._objectives = [Objective(level, model.nv) for level in self.levels]
        self._identity = np.eye(model.nv)
        self._zeros = np.zeros(model.nv)

    def solve(self, ctx: "QPContext") -> Outcome:
        bounded = ctx.G is not None or bool(np.isfinite(ctx.lower).any() or np.isfinite(ctx.upper).any())
        if self.method == "nullspace" or (self.method == "auto" and not bounded):
            return self._solve_nullspace(ctx)
        return self._solve_qp(ctx)

    def _solve_qp(self, ctx: "QPContext") -> Outcome:
        nv = ctx.model.nv
        kept = ctx.A if ctx.A is not None else np.zeros((0, nv))
        kept_rhs = ctx.b if ctx.b is not None else np.zeros(0)
        velocity, iterations = None, 0
        for i, objective in enumerate(self._objectives):
            H, c = objective.assemble(ctx.model, ctx.dt, ctx.damping + self.dampings[i])
            solution = ctx.solve(i, H, c, kept if kept.shape[0] else None, kept_rhs if kept.shape[0] else None)
            iterations += max(solution.iterations, 0)
            if not solution.found:
                if velocity is None:
                    return Outcome(np.zeros(nv), SolveStatus.FAILED, f"level 0 QP failed: {solution.status}", 0,
                                   iterations)
                return Outcome(velocity, SolveStatus.PARTIAL, f"level {i} QP failed: {solution.status}", i,
                               iterations)
            velocity = solution.x
            # Keep this level's optimum: the rows of every level so far, orthonormalised.
            kept = orthonormal_rows(np.vstack([kept, objective.rows]), self.rank_tolerance)
            kept_rhs = kept @ velocity
        if self.minimum_norm and kept.shape[0] < nv:
            solution = ctx.solve(len(self._objectives), self._identity, self._zeros,
                                 kept if kept.shape[0] else None, kept_rhs if kept.shape[0] else None)
            iterations += max(solution.iterations, 0)
            if solution.found:
                velocity = solution.x
            else:
                return Outcome(velocity, SolveStatus.PARTIAL, f"minimum-norm QP failed: {solution.status}",
                               len(self._objectives), iterations)
        return Outcome(velocity, SolveStatus.SOLVED, "", len(self._objectives), iterations)

    def _solve_nullspace(self, ctx: "QPContext") -> Outcome:
        jacobians, targets = [], []
        if ctx.A is not None:
            jacobians.append(ctx.A)
            targets.append(ctx.b)
        for i, objective in enumerate(self._objectives):
            objective.assemble(ctx.model, ctx.dt, 0.0)
            jacobians.append(objective.rows.copy())
            targets.append(objective.rhs.copy())
        damping = np.sqrt(ctx.damping + max(self.dampings)) if max(self.dampings) > 0 else 0.0
        velocity = nullspace_solution(jacobians, targets, self.rank_tolerance, damping)
        return Outcome(velocity, SolveStatus.SOLVED, "", len(self._objectives), 0)
