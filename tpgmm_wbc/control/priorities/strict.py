"""Strict (lexicographic) priorities: a sequence of QPs, or null-space projection.

Sequential QPs (``method="qp"``): level i minimises its tasks' weighted sum (plus the
damping) subject to the limits and to keeping the optimum of every level above,
``Jbar_<i (v - v*_{i-1}) = 0`` with ``Jbar_<i`` the stacked weighted Jacobians of the levels
above and the hard equalities. The kept rows are handled by a change of variables
``v = v*_{i-1} + Z z`` (Z an orthonormal basis of their null space, from one SVD; directions
with singular values below ``RANK_TOLERANCE`` times the largest count as free), so each
level's QP has no equality rows, the bounds become inequality rows, and ``z = 0`` is always
feasible. (With the kept equalities and active bounds together, DAQP and ProxQP report such
near-singular problems infeasible.) Directions a level does not see get a small weight towards
the previous solution (a tie-break; see ``NULL_REGULARIZATION``); a level whose QP still
fails is retried once damped. When the stack leaves freedom, a last QP takes the
minimum-norm velocity in it. Every level's solution is clipped into the exact bounds.

Null-space projection (``method="nullspace"``; no inequalities or bounds allowed), the
closed form that the QPs reproduce when no inequality is active:

    v_1 = J_1^+ b_1,  v_i = v_{i-1} + (J_i N_{i-1})^+ (b_i - J_i v_{i-1}),
    N_i = N_{i-1} - (J_i N_{i-1})^+ J_i N_{i-1}

i.e. ``v = J_1^+ b_1 + N_1 (J_2 N_1)^+ (b_2 - J_2 J_1^+ b_1)`` for two levels (rows weighted by
``F_k``; hard equalities as level 0). ``method="auto"`` picks null-space projection when the
controller has no bounds or inequality limits.

Near singular configurations (an arm stretched towards an unreachable target) an undamped
level asks for velocities beyond the limits and chatters; give that level a ``damping``
(e.g. 1.0 for a secondary hand task): it changes neither the levels above nor where the level
settles, only how fast it gets there.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ..errors import TaskDefinitionError
from ..result import SolveStatus
from ..tasks import Task
from ..tasks.hierarchy import damped_pinv
from .context import Objective
from .priority import Outcome, Priority
from .soft import RETRY_DAMPING, check_tasks

if TYPE_CHECKING:
    from ..model import ControlModel
    from .context import QPContext

METHODS = ("qp", "nullspace", "auto")
#: Relative singular-value cut-off for the kept rows and the pseudo-inverses.
RANK_TOLERANCE = 1e-9

#: Slack (rad/s) on the bounds and inequality rows of the levels solved in the null space of
#: the kept rows. The kept optimum often sits on many active bounds (velocity-limited ticks);
#: without slack the feasible set around it is a sliver that active-set solvers call
#: infeasible (0.2 % of ticks in a 20 000-tick random-target run with 1e-9, none with 1e-6).
#: Each level's solution is clipped back into the exact bounds, so the slack only lets a
#: kept level's rate move by up to ~1e-6 (units of its rows) when bounds are active.
INEQUALITY_RELAXATION = 1e-6

#: Weight of the directions a level does not see, relative to its Hessian's largest diagonal
#: entry; "does not see": singular values of its rows below NULL_SINGULAR times the largest
#: (so a near-singular direction is damped like in damped least squares).
NULL_REGULARIZATION = 1e-4
NULL_SINGULAR = 1e-3


def orthonormal_rows(matrix: np.ndarray, tolerance: float) -> np.ndarray:
    """Orthonormal basis (r, n) of the row space of ``matrix`` (SVD, relative ``tolerance``)."""
    if matrix.shape[0] == 0:
        return matrix
    _, s, vt = np.linalg.svd(matrix, full_matrices=False)
    if s.size == 0 or s[0] == 0.0:
        return vt[:0]
    return vt[: int(np.count_nonzero(s > tolerance * s[0]))]


def nullspace_solution(
    jacobians: Sequence[np.ndarray], targets: Sequence[np.ndarray], rcond: float = 1e-10, damping: float = 0.0
) -> np.ndarray:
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
    """

    def __init__(
        self, levels: Sequence[Task | Sequence[Task]], method: str = "qp", damping: float | Sequence[float] = 0.0
    ):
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
        super().__init__(levels)
        self.method = method
        self.dampings = dampings

    @property
    def supports_inequalities(self) -> bool:  # type: ignore[override]
        return self.method != "nullspace"

    def _allocate(self, model: ControlModel) -> None:
        self._objectives = [Objective(level, model.nv) for level in self.levels]
        self._identity = np.eye(model.nv)
        self._zeros = np.zeros(model.nv)

    def solve(self, ctx: QPContext) -> Outcome:
        bounded = ctx.G is not None or bool(np.isfinite(ctx.lower).any() or np.isfinite(ctx.upper).any())
        if self.method == "nullspace" or (self.method == "auto" and not bounded):
            return self._solve_nullspace(ctx)
        return self._solve_qp(ctx)

    def _solve_qp(self, ctx: QPContext) -> Outcome:
        nv = ctx.model.nv
        velocity = np.zeros(nv)
        basis = None  # Z (nv, k): free directions left by the levels solved so far
        kept = np.zeros((0, nv))
        iterations = 0
        if ctx.A is not None:  # hard equalities: exact at every level, as level "-1"
            velocity = np.linalg.lstsq(ctx.A, ctx.b, rcond=None)[0]
            basis, kept = self._reduce(kept, ctx.A)
        for i, objective in enumerate(self._objectives):
            H, c = objective.assemble(ctx.model, ctx.dt, ctx.damping + self.dampings[i])
            solution = self._solve_level(ctx, i, H, c, velocity, basis, objective.rows)
            iterations += max(solution.iterations, 0)
            if not solution.found:
                if i == 0:
                    return Outcome(
                        np.zeros(nv), SolveStatus.FAILED, f"level 0 QP failed: {solution.status}", 0, iterations
                    )
                return Outcome(velocity, SolveStatus.PARTIAL, f"level {i} QP failed: {solution.status}", i, iterations)
            velocity = solution.x
            basis, kept = self._reduce(kept, objective.rows)
            if basis.shape[1] == 0:  # fully determined: the lower levels have no freedom left
                return Outcome(velocity, SolveStatus.SOLVED, "", len(self._objectives), iterations)
        # the freedom the levels leave goes to the minimum-norm velocity
        # min 1/2 ||v||^2 over the freedom left, i.e. over z with v = v* + Z z
        k = basis.shape[1]
        solution = self._solve_level(
            ctx,
            len(self._objectives),
            np.eye(nv),
            np.zeros(nv),
            velocity,
            basis,
            None,
            reduced=(np.eye(k), basis.T @ velocity),
        )
        iterations += max(solution.iterations, 0)
        if not solution.found:
            return Outcome(
                velocity,
                SolveStatus.PARTIAL,
                f"minimum-norm QP failed: {solution.status}",
                len(self._objectives),
                iterations,
            )
        velocity = np.clip(solution.x, ctx.lower, ctx.upper)
        return Outcome(velocity, SolveStatus.SOLVED, "", len(self._objectives), iterations)

    def _null_regularization(self, H: np.ndarray, rows: np.ndarray | None) -> np.ndarray:
        """``eps P_n``: P_n the projector on the null space of ``rows`` (the level's weighted
        Jacobian in the current coordinates), eps relative to H's mean diagonal."""
        n = H.shape[0]
        if rows is None or rows.shape[0] == 0:
            return np.zeros((n, n))
        _, s, vt = np.linalg.svd(rows, full_matrices=True)
        rank = int(np.count_nonzero(s > NULL_SINGULAR * s[0])) if s.size and s[0] > 0 else 0
        null = vt[rank:]
        scale = max(float(np.diagonal(H).max()), 1e-300)
        return (NULL_REGULARIZATION * scale) * (null.T @ null)

    def _reduce(self, kept: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Keep ``rows`` too: the free basis Z (nv, k) and the orthonormal kept rows (r, nv),
        from one SVD of the stacked rows."""
        _, s, vt = np.linalg.svd(np.vstack([kept, rows]), full_matrices=True)
        rank = int(np.count_nonzero(s > RANK_TOLERANCE * s[0])) if s.size and s[0] > 0 else 0
        return vt[rank:].T, vt[:rank]

    def _solve_level(
        self,
        ctx: QPContext,
        level: int,
        H: np.ndarray,
        c: np.ndarray,
        velocity: np.ndarray,
        basis: np.ndarray | None,
        rows: np.ndarray | None,
        reduced: tuple[np.ndarray, np.ndarray] | None = None,
    ):
        """The level's QP: over v (first level, no hard equalities), or over z with
        v = v* + Z z, so that the kept optimum ``Jbar (v - v*) = 0`` holds by construction.

        The reduced form needs no equality rows: with active bounds and the kept equalities
        together, active-set solvers (DAQP, ProxQP) report near-singular problems
        infeasible; in z the bounds become inequality rows and ``z = 0`` is feasible.
        Directions the level's tasks do not see (the null space of its rows) only carry the
        tiny damping, which makes the Hessian near-singular (the same false infeasibility):
        they get a small weight ``NULL_REGULARIZATION * max(diag H)`` towards the previous
        solution, a tie-break that the levels below override and that leaves the level's own
        optimum unchanged unless bounds couple the two."""
        solver = ctx.solver(level)
        if basis is None:
            H = H + self._null_regularization(H, rows)
            solution = solver.solve(H, c, ctx.lower, ctx.upper, ctx.G, ctx.h)
            if solution.found:
                solution.x = np.clip(solution.x, ctx.lower, ctx.upper)
            return solution
        if reduced is None:
            Hz, cz = basis.T @ H @ basis, basis.T @ (H @ velocity + c)
            Hz += self._null_regularization(Hz, rows @ basis)
        else:
            Hz, cz = reduced
        relax = INEQUALITY_RELAXATION
        rows, rhs = [], []
        upper_finite, lower_finite = np.isfinite(ctx.upper), np.isfinite(ctx.lower)
        if upper_finite.any():
            rows.append(basis[upper_finite])
            rhs.append(ctx.upper[upper_finite] - velocity[upper_finite] + relax)
        if lower_finite.any():
            rows.append(-basis[lower_finite])
            rhs.append(velocity[lower_finite] - ctx.lower[lower_finite] + relax)
        if ctx.G is not None:
            rows.append(ctx.G @ basis)
            rhs.append(ctx.h - ctx.G @ velocity + relax)
        G = np.vstack(rows) if rows else None
        h = np.concatenate(rhs) if rhs else None
        solution = solver.solve(Hz, cz, None, None, G, h)
        if not solution.found:
            # z = 0 is feasible, so a failure is numerical (ill-conditioning near a singular
            # configuration): retry once with the whole level damped.
            retry = Hz + (RETRY_DAMPING * max(float(np.diagonal(Hz).max()), 1e-300)) * np.eye(Hz.shape[0])
            solution = solver.solve(retry, cz, None, None, G, h)
        if solution.found:
            solution.x = np.clip(velocity + basis @ solution.x, ctx.lower, ctx.upper)
        return solution

    def _solve_nullspace(self, ctx: QPContext) -> Outcome:
        jacobians, targets = [], []
        if ctx.A is not None:
            jacobians.append(ctx.A)
            targets.append(ctx.b)
        for objective in self._objectives:
            objective.assemble(ctx.model, ctx.dt, 0.0)
            jacobians.append(objective.rows.copy())
            targets.append(objective.rhs.copy())
        damping = np.sqrt(ctx.damping + max(self.dampings)) if max(self.dampings) > 0 else 0.0
        velocity = nullspace_solution(jacobians, targets, RANK_TOLERANCE, damping)
        return Outcome(velocity, SolveStatus.SOLVED, "", len(self._objectives), 0)
