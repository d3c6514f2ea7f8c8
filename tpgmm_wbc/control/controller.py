"""The controller: one call per tick from a configuration to a joint velocity.

    controller = Controller(robot, tasks_or_priority, limits, dt=0.002, solver="daqp")
    result = controller.solve(q)          # kinematics update + QP build + solve(s)
    q_next = controller.integrate(q, result.velocity)

``solve`` never raises and never returns NaN: a non-finite input, a failed QP or an error in
a task gives zero velocity (or, in a strict stack, the solution of the levels that
succeeded) with a :class:`SolveStatus` and a message.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np

from ..checks import check_positive
from ..robots import Robot
from .errors import LimitDefinitionError, TaskDefinitionError
from .limits import BoxLimit, EqualityLimit, InequalityLimit, Limit
from .model import ControlModel
from .priorities import Priority, QPContext, SoftPriority
from .result import SolveResult, SolveStatus
from .solvers import QPSolver, make_solver
from .tasks import Task


class Controller:
    """Differential IK as a QP (eqs. 3.58-3.66, 6.2.1; docs/method.md §7) in joint velocity.

    Args:
        robot: a loaded :class:`~tpgmm_wbc.robots.Robot` or a :class:`ControlModel`.
        tasks: a :class:`Priority` (soft, strict, hierarchy blend) or a sequence of tasks
            (a :class:`SoftPriority`).
        limits: :class:`BoxLimit`, :class:`InequalityLimit` and :class:`EqualityLimit`
            objects (e.g. ``ConfigurationLimit()``, ``VelocityLimit()``,
            ``EqualityConstraint(task)``, ``CollisionAvoidanceLimit(...)``).
        dt: tick (s), > 0: position limits are bounds over one tick; dead-beat gains are 1/dt.
        solver: ``"daqp"`` (default), ``"proxqp"``, ``"osqp"``, ``"qpsolvers:<name>"`` or a
            :class:`QPSolver`; ``solver_options`` are passed to it.
        damping: lambda >= 0 added to the Hessian diagonal of every QP (mink's default 1e-12).
        backend: kinematics backend of a new ControlModel (``"pinocchio"`` or ``"mujoco"``).
        profile: record per-tick timings in :attr:`SolveResult.timings`.
        fused: the compiled tick (default): the soft priorities' objective by per-task
            kernels, the configuration limit's bounds, body Jacobians and the solver's
            unconstrained fast path. False runs the reference path of each (numpy, Pinocchio's
            frame Jacobians, LAPACK's dposv): the same QP and velocity to rounding
            (tests/control/test_fused_objective.py). A ControlModel passed in is switched too.

    Raises:
        TaskDefinitionError, LimitDefinitionError, SolverError, UnknownFrameError: at
            construction, for anything malformed (never during :meth:`solve`).
    """

    def __init__(
        self,
        robot: Robot | ControlModel,
        tasks: Priority | Sequence[Task],
        limits: Sequence[Limit] = (),
        dt: float = 0.002,
        solver: str | QPSolver = "daqp",
        damping: float = 1e-12,
        backend: str = "pinocchio",
        solver_options: dict | None = None,
        profile: bool = False,
        fused: bool = True,
    ):
        self.model = robot if isinstance(robot, ControlModel) else ControlModel(robot, backend)
        self.priority = tasks if isinstance(tasks, Priority) else SoftPriority(tasks)
        self.dt = check_positive(dt, "dt")
        if not (np.isfinite(damping) and damping >= 0):
            raise TaskDefinitionError("damping", "a finite value >= 0", repr(damping))
        self.damping = float(damping)
        options = dict(solver_options or {})
        self.fused = bool(fused)
        first = make_solver(solver, **options)
        first.compiled = self.fused
        self._make_solver = self._clone_solver(first)
        self.solver_name = first.name
        self.limits = list(limits)
        bad = [lim for lim in self.limits if not isinstance(lim, Limit)]
        if bad:
            raise LimitDefinitionError("limits", "Limit objects", repr(bad))
        self._boxes = [lim for lim in self.limits if isinstance(lim, BoxLimit)]
        self._inequalities = [lim for lim in self.limits if isinstance(lim, InequalityLimit)]
        self._equalities = [lim for lim in self.limits if isinstance(lim, EqualityLimit)]
        if not self.priority.supports_inequalities and (self._boxes or self._inequalities):
            raise TaskDefinitionError(
                "tasks",
                "a priority scheme that supports bounds and inequalities (null-space projection does not)",
                type(self.priority).__name__,
            )
        self.priority.fused = self.fused
        self.model.compiled_jacobians = self.fused
        self.priority.bind(self.model)
        for limit in self.limits:
            limit.bind(self.model)
            if hasattr(limit, "compiled"):
                limit.compiled = self.fused
        nv = self.model.nv
        self._lower = np.full(nv, -np.inf)
        self._upper = np.full(nv, np.inf)
        self._ctx = QPContext(
            self.model, self.dt, self.damping, self._make_solver, self._lower, self._upper, solvers=[first]
        )
        self.profile = profile
        self.last_result: SolveResult | None = None
        self._q_shape = (self.model.nq,)
        self._levels = len(self.priority.levels)

    def _clone_solver(self, first: QPSolver):
        """A maker of the further levels' solvers: clones with the first's path (compiled or not)."""

        def make() -> QPSolver:
            solver = first.clone()
            solver.compiled = first.compiled
            return solver

        return make

    @property
    def tasks(self) -> list[Task]:
        return self.priority.tasks

    @property
    def levels(self) -> int:
        return len(self.priority.levels)

    # -- the tick -------------------------------------------------------------------------

    def solve(self, q: np.ndarray) -> SolveResult:
        """Joint velocity (nv,) for the configuration ``q`` (nq,) (canonical coordinates).

        Updates the kinematics at ``q``, evaluates every task and limit, builds and solves
        the QP(s). Never raises; see :class:`SolveStatus` for the fallbacks.
        """
        if self.profile:
            return self._solve_profiled(q)
        q = np.asarray(q, dtype=float)
        if q.shape != self._q_shape or not math.isfinite(np.dot(q, q)):
            return self._bad_configuration(q)
        try:
            self.model.update(q)
            self._build_limits()
            outcome = self.priority.solve(self._ctx)
        except Exception as exc:  # a task or limit error must not escape the tick
            return self._hold(SolveStatus.ERROR, f"{type(exc).__name__}: {exc}")
        return self._result(outcome)

    def _solve_profiled(self, q: np.ndarray) -> SolveResult:
        start = time.perf_counter()
        q = np.asarray(q, dtype=float)
        if q.shape != self._q_shape or not math.isfinite(np.dot(q, q)):
            return self._bad_configuration(q)
        try:
            self.model.update(q)
            t_kin = time.perf_counter()
            self._build_limits()
            t_lim = time.perf_counter()
            self._ctx.solver_seconds = 0.0
            outcome = self.priority.solve(self._ctx)
        except Exception as exc:
            return self._hold(SolveStatus.ERROR, f"{type(exc).__name__}: {exc}")
        result = self._result(outcome)
        end = time.perf_counter()
        solver = self._ctx.solver_seconds
        result.timings = {
            "kinematics": t_kin - start,
            "limits": t_lim - t_kin,
            "solve": end - t_lim,
            "build": end - t_lim - solver,
            "qp_solver": solver,
            "total": end - start,
        }
        return result

    def _result(self, outcome) -> SolveResult:
        velocity = outcome.velocity
        if not math.isfinite(np.dot(velocity, velocity)):
            return self._hold(
                SolveStatus.NONFINITE, "non-finite velocity (NaN/inf in a task target, weight or the QP data)"
            )
        result = SolveResult(
            velocity, outcome.status, outcome.message, outcome.levels_solved, self._levels, outcome.iterations
        )
        self.last_result = result
        return result

    def _bad_configuration(self, q: np.ndarray) -> SolveResult:
        got = f"shape {q.shape}" if q.shape != self._q_shape else "NaN/inf values"
        return self._hold(
            SolveStatus.NONFINITE, f"configuration q: expected ({self.model.nq},) finite values, got {got}"
        )

    def step(self, q: np.ndarray) -> tuple[np.ndarray, SolveResult]:
        """:meth:`solve` then :meth:`integrate`: ``(q_next, result)``."""
        result = self.solve(q)
        if result.status in (SolveStatus.NONFINITE,) and not math.isfinite(np.asarray(q, dtype=float).sum()):
            return np.asarray(q, dtype=float).copy(), result
        return self.integrate(q, result.velocity), result

    def integrate(self, q: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        """``q`` moved by ``velocity`` during one tick (on the manifold for a floating base)."""
        return self.model.integrate(np.asarray(q, dtype=float), velocity, self.dt)

    # -- internals ------------------------------------------------------------------------

    def _hold(self, status: SolveStatus, message: str) -> SolveResult:
        result = SolveResult(np.zeros(self.model.nv), status, message, 0, self._levels)
        self.last_result = result
        return result

    def _build_limits(self) -> None:
        ctx, model, dt = self._ctx, self.model, self.dt
        lower, upper = self._lower, self._upper
        if self._boxes:
            self._boxes[0].assign_bounds(model, dt, lower, upper)
            for box in self._boxes[1:]:
                box.bounds(model, dt, lower, upper)
            empty = lower > upper if len(self._boxes) > 1 else None  # one limit: never empty
            if empty is not None and empty.any():
                # Outside a position limit by more than the velocity limit allows to recover in
                # one tick: move back as fast as the velocity limit allows (bound nearest 0).
                fix = np.where(np.abs(lower) < np.abs(upper), lower, upper)
                lower[empty] = fix[empty]
                upper[empty] = fix[empty]
        if self._inequalities:
            rows = [lim.inequalities(model, dt) for lim in self._inequalities]
            rows = [r for r in rows if r is not None]
            ctx.G = np.vstack([r[0] for r in rows]) if rows else None
            ctx.h = np.concatenate([r[1] for r in rows]) if rows else None
        if self._equalities:
            rows = [lim.equalities(model, dt) for lim in self._equalities]
            ctx.A = np.vstack([r[0] for r in rows])
            ctx.b = np.concatenate([r[1] for r in rows])
