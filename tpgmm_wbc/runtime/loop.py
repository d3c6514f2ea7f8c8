"""The control loop: measured state -> QP -> joint commands, one tick at a time.

Each tick (:meth:`ControlLoop.tick`, read it top to bottom):

1. read the measured state ``(q, v)`` of the plant (the MuJoCo simulation, or a kinematic
   integrator); a NaN/inf there holds the robot;
2. update the kinematics at the measured ``q``;
3. update the task targets: the target providers (task name -> function of time) and the
   user's update callback (which may also set a learned model's task parameters);
4. the skills (:class:`tpgmm_wbc.skills.Skill`: the stack file's learned models and any
   skill given to the loop): each reads the measured state and returns, per task, a
   target, a feed-forward and a covariance, which :func:`tpgmm_wbc.skills.apply` pushes
   into the task (weight ``scale * Sigma^-1``); a NaN/inf or an error there holds the robot;
5. build and solve the QP (:meth:`tpgmm_wbc.control.Controller.solve`; it never raises:
   a failed solve returns the core's fallback, zero velocity, with a status);
6. command the joints: velocity ``v*`` and position ``q*_j = q_j + v*_j dt`` (the pose the
   joints reach at the end of the tick, clipped to the joint limits), i.e. the targets
   of :class:`tpgmm_wbc.simulation.JointController`;
7. step the physics for one tick (``dt / 1 ms`` physics steps).

A *hold* commands zero velocity at the last commanded (else measured) joint positions
instead of the QP's output, and the tick's report says why. No exception leaves a tick:
anything raised inside becomes a hold with the error as the reason.

With ``timing=True`` every report carries the seconds spent in each stage
(:class:`TickTiming`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from enum import Enum

import numpy as np

from ..checks import entry_sum
from ..control.result import SolveResult, SolveStatus
from ..control.stack import TaskStack
from ..errors import InputError
from ..simulation import Simulator
from ..skills.skill import Skill, apply

#: The physics step and the tick must agree to this relative tolerance.
TICK_TOLERANCE = 1e-9


class TickStatus(str, Enum):
    """What a tick commanded.

    * ``OK``: the QP's solution;
    * ``PARTIAL``: a strict stack solved only its upper levels; their solution is commanded;
    * ``HOLD_STATE``: NaN/inf in the measured state: held;
    * ``HOLD_MODEL``: NaN/inf or an error in a skill's output (a learned model's): held;
    * ``HOLD_SOLVER``: the QP failed (or returned the core's zero-velocity fallback): held;
    * ``HOLD_ERROR``: an exception in a target provider, the callback or the loop: held.
    """

    OK = "ok"
    PARTIAL = "partial"
    HOLD_STATE = "hold_state"
    HOLD_MODEL = "hold_model"
    HOLD_SOLVER = "hold_solver"
    HOLD_ERROR = "hold_error"

    @property
    def held(self) -> bool:
        return self.value.startswith("hold")


@dataclass
class TickTiming:
    """Seconds spent in each stage of one tick."""

    kinematics: float = 0.0
    targets: float = 0.0
    models: float = 0.0  # the skills' update and their commands into the tasks
    qp: float = 0.0  # the controller's solve: limits, task assembly and QP(s)
    command: float = 0.0
    physics: float = 0.0
    total: float = 0.0
    solve: dict[str, float] | None = None  # the controller's own breakdown of ``qp``


@dataclass
class TickReport:
    """The outcome of one tick.

    Attributes:
        tick: index from 0; time: s at the tick's start (plant time since the loop started).
        status: see :class:`TickStatus`; reason: why it was held (empty when OK).
        velocity: (nv,) the commanded velocity (zeros when held).
        solve: the controller's result (None if the QP was not reached).
        timing: per-stage seconds when the loop times its ticks.
    """

    tick: int
    time: float
    status: TickStatus
    reason: str
    velocity: np.ndarray
    solve: SolveResult | None = None
    timing: TickTiming | None = None


# --------------------------------------------------------------------------- plants
class SimulatedPlant:
    """The MuJoCo simulation as the loop's plant: state in, PD joint targets out.

    Args:
        sim: the simulator (1 kHz physics).
        dt: control tick, s: a whole number of physics steps.
    """

    def __init__(self, sim: Simulator, dt: float):
        steps = dt / sim.timestep
        if abs(steps - round(steps)) > TICK_TOLERANCE * steps or round(steps) < 1:
            raise InputError("tick", f"a whole number of physics steps of {sim.timestep} s", f"{dt} s")
        self.sim = sim
        self.steps = int(round(steps))
        self.dt = float(dt)
        self.n_base_q = sim.robot.joint_map.n_base_q
        self.n_base_v = sim.robot.joint_map.n_base_v

    @property
    def time(self) -> float:
        return self.sim.time

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """Measured ``(q (nq,), v (nv,))``, canonical coordinates."""
        return self.sim.robot_state()

    def command(self, q_joints: np.ndarray, velocity: np.ndarray) -> None:
        """Joint position targets (n,) rad and the velocity (nv,) whose joint part is the
        joint velocity target (rad/s)."""
        self.sim.controller.set_targets(q=q_joints, v=velocity[self.n_base_v :], at=self.sim.time + self.dt)

    def hold(self) -> None:
        """Stay at the joints' position reference of now, zero velocity."""
        self.sim.controller.hold()

    def joint_targets(self) -> np.ndarray:
        return self.sim.controller.q_target

    def advance(self) -> None:
        self.sim.step(self.steps)


class KinematicPlant:
    """A perfect plant without dynamics: ``q`` moves by the commanded velocity each tick.

    For long kinematic runs (a robustness test over 1e5 ticks) where physics is not the
    point; the base of a floating robot moves with the commanded base velocity.
    """

    def __init__(self, stack: TaskStack, q: np.ndarray | None = None):
        self.model = stack.controller.model
        self.dt = stack.dt
        self.q = (stack.robot.home if q is None else np.asarray(q, dtype=float)).copy()
        self.v = np.zeros(self.model.nv)
        self.time = 0.0
        self.n_base_q = self.model.n_base_q
        self._velocity = np.zeros(self.model.nv)

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        return self.q.copy(), self.v.copy()

    def command(self, q_joints: np.ndarray, velocity: np.ndarray) -> None:
        self._velocity = velocity

    def hold(self) -> None:
        self._velocity = np.zeros(self.model.nv)

    def joint_targets(self) -> np.ndarray:
        return self.q[self.n_base_q :]

    def advance(self) -> None:
        self.q = self.model.integrate(self.q, self._velocity, self.dt)
        self.v = self._velocity
        self.time += self.dt


Plant = SimulatedPlant | KinematicPlant
TargetProvider = Callable[[float], object]


# ---------------------------------------------------------------------------- loop
class ControlLoop:
    """Runs a :class:`TaskStack` on a plant.

    Args:
        stack: the tasks, limits and controller (:func:`tpgmm_wbc.runtime.load_stack`).
        plant: a :class:`Simulator` (wrapped in :class:`SimulatedPlant`), or a plant.
        targets: task name -> function of the loop time t (s) returning the task's target
            (what its ``set_target`` takes: a point, angles, or a tuple of arguments). A
            provider with a ``velocity(t)`` method also sets the task's feed-forward.
        update: ``f(loop)`` called every tick after the target providers and before the
            skills, with the kinematics at the measured state (``loop.model``): set task
            targets, feed-forwards, learned models' frames (``model.set_frames``).
        skills: skills to evaluate every tick besides the stack's own (``stack.skills``).
        timing: record per-stage timings in each report.

    Attributes:
        time: s since :meth:`start` (the plant's clock).
        q, v: the last measured state.
        last: the last :class:`TickReport`.
    """

    def __init__(
        self,
        stack: TaskStack,
        plant: Plant | Simulator,
        targets: Mapping[str, TargetProvider] | None = None,
        update: Callable[[ControlLoop], None] | None = None,
        skills: Sequence[Skill] = (),
        timing: bool = False,
    ):
        if stack.controller is None:
            raise InputError("stack", "a stack with its controller (load_stack(..., build_controller=True))", "none")
        self.stack = stack
        self.controller = stack.controller
        self.model = self.controller.model
        self.plant = SimulatedPlant(plant, stack.dt) if isinstance(plant, Simulator) else plant
        self.targets = [
            (stack.target_of(name), provider, getattr(provider, "velocity", None))
            for name, provider in (targets or {}).items()
        ]
        self.update = update
        self.skills: list[Skill] = [*stack.skills, *skills]
        # every task a skill drives, resolved once (InputError naming a missing one)
        self._skill_tasks = {name: stack.task(name) for skill in self.skills for name in skill.task_names}
        self.timing = timing
        self.controller.profile = timing
        self.dt = stack.dt
        self.n_base_q = self.model.n_base_q
        self.n_base_v = self.model.n_base_v
        self._zero = np.zeros(self.model.nv)
        self._lower, self._upper = self.model.limits.lower, self.model.limits.upper
        self._t0 = 0.0
        self._ticks = 0
        self.time = 0.0
        self.q, self.v = self.plant.state()
        self.last: TickReport | None = None
        self.started = False

    @property
    def elapsed(self) -> float:
        """Plant time since :meth:`start`, s (after the last tick's physics)."""
        return self.plant.time - self._t0

    def start(self) -> None:
        """Targets of the ``current`` tasks (and the hard ones: the feet) from the measured
        state; the loop clock starts at 0."""
        q, _ = self.plant.state()
        if not (np.isfinite(q).all()):
            raise InputError("measured state", "finite values to start from", "NaN/inf")
        self.model.update(q)
        self.stack.set_current_targets()
        for skill in self.skills:
            skill.start(self.model)
        self._t0 = self.plant.time
        self.started = True

    # -- one tick --------------------------------------------------------------------------
    def tick(self) -> TickReport:
        """One control tick (see the module docstring); never raises."""
        if not self.started:
            self.start()
        clock = _Clock(True) if self.timing else _NO_CLOCK
        self.time = t = self.plant.time - self._t0
        try:
            # 1. measured state
            self.q, self.v = q, v = self.plant.state()
            if not (math.isfinite(entry_sum(q)) and math.isfinite(entry_sum(v))):
                return self._hold(TickStatus.HOLD_STATE, _nonfinite_reason(q, v), clock, None)

            # 2. kinematics at the measured configuration
            self.model.update(q)
            clock.lap("kinematics")

            # 3. targets: providers, then the user's callback
            for task, provider, velocity in self.targets:
                target = provider(t)
                task.set_target(*target) if isinstance(target, tuple) else task.set_target(target)
                if velocity is not None:
                    task.set_feedforward(velocity(t))
            if self.update is not None:
                self.update(self)
            clock.lap("targets")

            # 4. skills -> task targets, feed-forwards and weights
            reason = self._evaluate_skills(t)
            clock.lap("models")
            if reason:
                return self._hold(TickStatus.HOLD_MODEL, reason, clock, None)

            # 5. the QP (the core never raises; failures come back as a status)
            result = self.controller.solve(q)
            clock.lap("qp")
            if result.status not in (SolveStatus.SOLVED, SolveStatus.PARTIAL):
                return self._hold(TickStatus.HOLD_SOLVER, f"{result.status.value}: {result.message}", clock, result)

            # 6. command: joint velocity, and the joint positions reached at the end of the tick
            # (clipped: a joint that physics pushed past its limit is not commanded beyond it)
            velocity = result.velocity
            target = q[self.n_base_q :] + velocity[self.n_base_v :] * self.dt
            np.clip(target, self._lower, self._upper, out=target)
            self.plant.command(target, velocity)
            clock.lap("command")

            # 7. physics
            self.plant.advance()
            clock.lap("physics")
        except Exception as exc:  # nothing may escape the tick: hold and say why
            return self._hold(TickStatus.HOLD_ERROR, f"{type(exc).__name__}: {exc}", clock, None, advance=True)
        status = TickStatus.OK if result.status is SolveStatus.SOLVED else TickStatus.PARTIAL
        return self._report(status, result.message, velocity, result, clock)

    def run(self, ticks: int) -> list[TickReport]:
        """``ticks`` ticks; returns the reports whose status is not OK (holds, partial solves)."""
        unusual = []
        for _ in range(int(ticks)):
            report = self.tick()
            if report.status is not TickStatus.OK:
                unusual.append(report)
        return unusual

    # -- internals -------------------------------------------------------------------------
    def _evaluate_skills(self, t: float) -> str:
        """Update each skill once and push its commands into the tasks; the reason to hold, or ''."""
        for skill in self.skills:
            try:
                commands = skill.update(t, self.dt, self.model)
            except Exception as exc:
                return f"{skill.describe()}: {type(exc).__name__}: {exc}"
            for name, command in commands.items():
                if not command.finite():
                    return f"{skill.describe(name)}: non-finite target, feed-forward or covariance"
                try:
                    task = self._skill_tasks[name] if name in self._skill_tasks else self.stack.task(name)
                    apply(command, task)
                except Exception as exc:
                    return f"{skill.describe(name)}: {type(exc).__name__}: {exc}"
        return ""

    def _hold(
        self, status: TickStatus, reason: str, clock: _Clock, result: SolveResult | None, advance: bool = True
    ) -> TickReport:
        """Zero velocity at the held joint positions, physics still advancing."""
        try:
            self.plant.hold()
            clock.lap("command")
            if advance:
                self.plant.advance()
                clock.lap("physics")
        except Exception as exc:  # a plant that cannot even hold: report both
            reason = f"{reason}; then {type(exc).__name__} while holding: {exc}"
        return self._report(status, reason, self._zero, result, clock)

    def _report(
        self, status: TickStatus, reason: str, velocity: np.ndarray, result: SolveResult | None, clock: _Clock
    ) -> TickReport:
        timing = clock.timing(result) if self.timing else None
        report = TickReport(self._ticks, self.time, status, reason, velocity, result, timing)
        self._ticks += 1
        self.last = report
        return report


class _Clock:
    """Stage timer of one tick (does nothing unless enabled)."""

    def __init__(self, enabled: bool):
        self.enabled = enabled
        self.start = self.last = time.perf_counter() if enabled else 0.0
        self.laps: dict[str, float] = {}

    def lap(self, stage: str) -> None:
        if self.enabled:
            now = time.perf_counter()
            self.laps[stage] = now - self.last
            self.last = now

    def timing(self, result: SolveResult | None) -> TickTiming:
        out = TickTiming(**self.laps, total=self.last - self.start)
        out.solve = None if result is None else result.timings
        return out


_NO_CLOCK = _Clock(False)  # shared: an untimed tick allocates no timer


def _nonfinite_reason(q: np.ndarray, v: np.ndarray) -> str:
    for name, array in (("q", q), ("v", v)):
        bad = np.flatnonzero(~np.isfinite(array))
        if bad.size:
            return f"measured state {name}: non-finite at indices {bad[:6].tolist()} (value {array[bad[0]]})"
    return "measured state: non-finite"
