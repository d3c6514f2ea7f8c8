"""The learned sweeping skill on the simulated robot: one closed-loop run.

Every control tick (2 ms), the loop evaluates the skill at its stage 4
(:class:`tpgmm_wbc.skills.bimanual.skill.BimanualSkill`, a :class:`tpgmm_wbc.skills.Skill`):

1. measured hand poses from the kinematics at the measured joints;
2. task parameters, TP-GMM product + GMR, spring–dampers (4.6, 4.8) -> desired hand poses
   and velocities and the attractors' covariances;
3. through :func:`tpgmm_wbc.skills.apply`, each hand's position and orientation task gets
   the desired pose as target, its velocity as feed-forward and its learned precision
   ``Sigma^-1`` as weight (orientation: the rotation-vector covariance, world axes); a
   low-weight posture and the joint limits complete the QP (``tasks/talos_sweeping.yaml``);

then the loop solves the QP, commands the joints and steps MuJoCo. A push is an external
wrench on the right tool frame (:meth:`tpgmm_wbc.simulation.Simulator.apply_wrench`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ...control.stack import TaskStack
from ...errors import InputError
from ...geometry import quaternion as quat
from ...learning.tpgmm import TPGMM
from ...runtime.impedance import ImpedanceExecution
from ...runtime.loop import ControlLoop, TickReport
from ...skills.bimanual.skill import BimanualSkill
from .motion import AreaPose
from .scene import BROOM, HAND_FRAMES, HAND_TASKS, SweepScene, place, reach, start_posture

SETTLE = 0.2  # s at the start pose (the skill's time input held at 0)
TRACKING_GAIN = 50.0  # 1/s: the QP's feedback on the spring-dampers' pose (the teacher's)
COMPLIANCE = 0.0  # the QP tracks the spring-dampers' own state (see BimanualSkill)
#: How the robot executes the skill: ``tracking``, the QP tracks the spring–dampers' own state
#: on the stiff joint layer; ``impedance``, the thesis's loop: the spring–dampers act on the
#: measured hands as Cartesian impedances (:mod:`tpgmm_wbc.runtime.impedance`), the QP's joint
#: motion in their null space.
EXECUTIONS = ("tracking", "impedance")


def compliance_of(execution: str, compliance: float = COMPLIANCE) -> float:
    """The skill's compliance in an execution: ``compliance`` when tracking; 1 in the
    impedance loop, whose spring–dampers step from the measured pose."""
    return 1.0 if execution == "impedance" else compliance


@dataclass(frozen=True)
class Push:
    """A wrench on the right hand: ``force`` (3,) N and ``torque`` (3,) N m, world axes,
    from ``start`` s (skill time) for ``duration`` s."""

    force: tuple[float, float, float] = (0.0, -40.0, 0.0)
    torque: tuple[float, float, float] = (0.0, 0.0, 4.0)
    start: float = 3.0
    duration: float = 1.0
    frame: str = HAND_FRAMES["right"]


@dataclass
class RunLog:
    """What a run recorded at every tick (skill time ``t`` from 0; base frame)."""

    rows: dict[str, list] = field(
        default_factory=lambda: {
            k: []
            for k in (
                "time",
                "left_position",
                "left_orientation",
                "right_position",
                "right_orientation",
                "left_attractor",
                "left_attractor_orientation",
                "right_attractor",
                "right_attractor_orientation",
                "left_attractor_covariance",
                "right_attractor_covariance",
                "left_velocity",
                "right_velocity",
                "head",
                "q",
                "q_target",
                "force",
                "torque",
            )
        }
    )
    statuses: dict[str, int] = field(default_factory=dict)
    reasons: list[str] = field(default_factory=list)
    saturated_steps: int = 0  # physics steps with a joint torque at its motor's limit
    timings: list[list[float]] = field(default_factory=list)

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.array(v) for k, v in self.rows.items()}


TIMING_STAGES = (
    "kinematics",
    "task_parameters",
    "tpgmm",
    "spring_dampers",
    "qp_build",
    "qp_solve",
    "command",
    "physics",
    "total",
)


def initial_posture(
    scene: SweepScene, model: TPGMM, area: AreaPose, stack: TaskStack, iterations: int = 3
) -> np.ndarray:
    """Joints (n,) at rest at the skill's start for ``area``: IK onto the model's attractors
    at t = 0 (which depend on the hands' poses through frame 1: a few fixed-point rounds),
    starting from the teacher's nominal start pose for this area."""
    q = start_posture(scene.motion, area, stack, q=scene.home, orientation=True)
    skill = BimanualSkill(model, area.position, area.quaternion)
    kin = stack.controller.model
    handles = {side: kin.frame(f) for side, f in HAND_FRAMES.items()}
    for _ in range(iterations):
        kin.update(q)
        poses = {side: kin.frame_pose(h).copy() for side, h in handles.items()}
        left, right = skill.attractors(
            0.0, poses["left"][4:], poses["left"][:4], poses["right"][4:], poses["right"][:4]
        )
        targets = {
            "left_position": left.position,
            "left_orientation": left.orientation,
            "right_position": right.position,
            "right_orientation": right.orientation,
        }
        q = reach(stack, targets, q, tolerance=None)
    return q


def run(
    scene: SweepScene,
    model: TPGMM,
    area: AreaPose,
    duration: float,
    q0: np.ndarray | None = None,
    push: Push | None = None,
    sim=None,
    stack: TaskStack | None = None,
    observer: Callable | None = None,
    progress: Callable[[float], None] | None = None,
    compliance: float = COMPLIANCE,
    execution: str = "tracking",
) -> RunLog:
    """One reproduction of ``duration`` s (skill time) for ``area``; returns the log.

    Args:
        q0: start joints (default: :func:`initial_posture`).
        push: an optional wrench on the right hand.
        observer: called after every tick as ``observer(sim, skill)`` with the simulator and
            the run's :class:`BimanualSkill` (e.g. a video writer's frame grab drawing the
            skill's attractors, :mod:`.overlay`).
        compliance: see :class:`~tpgmm_wbc.skills.bimanual.skill.BimanualSkill` (tracking only;
            the impedance loop steps the spring–dampers from the measured pose, 1).
        execution: one of :data:`EXECUTIONS`.
    """
    if execution not in EXECUTIONS:
        raise InputError("execution", f"one of {', '.join(EXECUTIONS)}", repr(execution))
    sim = sim or scene.simulator()
    stack = stack or scene.stack()
    if q0 is None:
        q0 = initial_posture(scene, model, area, stack)
    place(sim, area, q0)
    skill = BimanualSkill(
        model,
        area.position,
        area.quaternion,
        compliance=compliance_of(execution, compliance),
        tasks=HAND_TASKS,
        frames=HAND_FRAMES,
        delay=SETTLE,
    )
    for name in skill.task_names:
        stack.task(name).gain = TRACKING_GAIN
    executor = ImpedanceExecution(skill, sim) if execution == "impedance" else None
    loop = ControlLoop(stack, sim, skills=[skill] + ([executor] if executor else []), timing=True)
    try:
        loop.start()
        return _run_loop(loop, sim, skill, stack, duration, push, observer, progress)
    finally:
        if executor is not None:  # the simulator may serve other runs
            executor.stop()


def _run_loop(
    loop: ControlLoop,
    sim,
    skill: BimanualSkill,
    stack: TaskStack,
    duration: float,
    push: Push | None,
    observer: Callable | None,
    progress: Callable[[float], None] | None,
) -> RunLog:
    """The ticks of one started run: the push scheduled, then every tick recorded."""
    if push is not None:
        sim.apply_wrench(
            push.frame,
            force=push.force,
            torque=push.torque,
            duration=push.duration,
            start=sim.time + SETTLE + push.start,
        )
    log = RunLog()
    saturated = sim.controller.saturated_steps
    ticks = int(round((SETTLE + duration) / stack.dt))
    for k in range(ticks):
        report = loop.tick()
        log.statuses[report.status.value] = log.statuses.get(report.status.value, 0) + 1
        if report.status.value != "ok" and len(log.reasons) < 10:
            log.reasons.append(f"tick {report.tick}: {report.status.value}: {report.reason}")
        if observer is not None:
            observer(sim, skill)
        if progress is not None and k % 250 == 0:
            progress(k / ticks)
        if loop.time < SETTLE or not skill.last:
            continue
        _record(log, skill, sim, report, push)
    log.saturated_steps = sim.controller.saturated_steps - saturated
    return log


def _record(log: RunLog, skill: BimanualSkill, sim, report: TickReport, push: Push | None) -> None:
    rows = log.rows
    t = skill.last["t"]
    rows["time"].append(t)
    for side, frame in HAND_FRAMES.items():
        pose = sim.frame_pose(frame)  # measured after the tick's physics
        rows[f"{side}_position"].append(pose.position)
        rows[f"{side}_orientation"].append(pose.quaternion)
        command = skill.last[side]
        rows[f"{side}_attractor"].append(command.target.position)
        rows[f"{side}_attractor_orientation"].append(command.target.orientation)
        rows[f"{side}_attractor_covariance"].append(command.target.position_covariance.copy())
        rows[f"{side}_velocity"].append(command.velocity)
    rows["head"].append(sim.frame_pose(f"{BROOM}_head").position)
    q, _ = sim.robot_state()
    rows["q"].append(q)
    rows["q_target"].append(sim.controller.q_target.copy())
    active = push is not None and push.start <= t < push.start + push.duration
    rows["force"].append(np.array(push.force) if active else np.zeros(3))
    rows["torque"].append(np.array(push.torque) if active else np.zeros(3))
    timing = report.timing
    if timing is not None and timing.solve is not None:
        st = skill.timing
        solve = timing.solve
        log.timings.append(
            [
                timing.kinematics,
                st.frames,
                st.tpgmm,
                st.dynamics,
                solve.get("build", 0.0) + solve.get("limits", 0.0) + solve.get("kinematics", 0.0),
                solve.get("qp_solver", 0.0),
                timing.command,
                timing.physics,
                timing.total,
            ]
        )


def relative_pose(
    left_position: np.ndarray, left_orientation: np.ndarray, right_position: np.ndarray, right_orientation: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The right hand seen from the left: position ``R_L^T (x_R - x_L)`` (T, 3) m and
    quaternion ``conj(e_L) * e_R`` (T, 4) (the thesis's Fig. 4.8 quantity)."""
    rotations = quat.to_matrix(left_orientation)
    position = np.einsum("tji,tj->ti", rotations, right_position - left_position)
    return position, quat.multiply(quat.conjugate(left_orientation), right_orientation)
