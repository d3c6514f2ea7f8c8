"""The scripted teacher: grasps and shakes the bottle for several bottle poses, and records it.

The teacher is independent of any learner. It runs in MuJoCo physics with the whole-body
controller (``tasks/g1_shaking.yaml``, DAQP, tick 2 ms) through the phases of
:mod:`.motion`: in the reach, grasp and bring phases it tracks minimum-jerk palm poses (the
hand tasks at gain 50/s plus the references' velocities as feed-forward); in the shake phase
the hand tasks are off and the upper-body posture task (weight :data:`SHAKE_WEIGHT`) drives
both shoulder pitch joints on the sine and holds every other arm and waist joint at its
value at the start of shaking (configuration space, as thesis ch. 5; ``docs/method.md``).

G1's shoulder pitch axes are not collinear (each tilted 16 deg about x, URDF ``rpy`` +-0.279):
the same pitch on both arms turns the palms about different axes and moves them apart and
together by up to about 5 cm at 0.25 rad, against the welded bottle (measured with every
other joint held, nominal demonstration: the palms' distance varied 14.5-19.2 cm through the
shake, the welds stretching; with the relative pose kept: 16.8-17.0 cm). So, by default, the
teacher keeps the palms' relative pose while
shaking (task ``hands``, high weight) and their lateral positions (the palms' position tasks,
y row only: else the pair swings about 3.5 cm sideways each stroke), and holds the other
arm joints softly, the shoulder pitch and waist joints exactly (``hold_chain``).
The grasp (:class:`.grasp.Grasp`) is updated every tick and must have engaged by the end of
the grasp phase (:class:`GraspFailedError` otherwise).

What is recorded is what was *measured*, at 100 Hz (:class:`~tpgmm_wbc.simulation.Recorder`):
the palms' poses (world = the control model's base frame for the fixed base), the joints and
the bottle's pose; each demonstration has its own bottle pose and a human-like variation of
the motion (:func:`.motion.varied`).
"""

from __future__ import annotations

import time as wallclock
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ...control.stack import TaskStack
from ...errors import TpgmmWbcError
from ...geometry import quaternion as quat
from ...runtime.loop import ControlLoop
from ...simulation import Recorder, Simulator
from ...skills.bimanual.recording import BimanualRecording
from .grasp import Grasp, grasp_targets
from .motion import CARRY_ORIENTATION, CARRY_POSITION, GRASP_MOVE, SHAKE_JOINTS, PoseSegment, ShakeMotion, varied
from .scene import BOTTLE, HAND_FRAMES, HAND_TASKS, NOMINAL_BOTTLE, BottlePose, ShakeScene, place

RATE = 100.0  # Hz, recording rate
TEACHER_GAIN = 50.0  # 1/s, the hand tasks' feedback gain while demonstrating
SHAKE_WEIGHT = 100.0  # the upper-body posture's weight on the shoulder pitch and waist joints while shaking
HOLD_WEIGHT = 1.0  # ... and on the other arm joints
HANDS_WEIGHT = 100.0  # the palms' relative pose while shaking (the hand tasks: weight 0...)
LATERAL_WEIGHT = 10.0  # ...but for the palms' lateral (y) positions, held with this weight
SHAKE_GAIN = 50.0  # 1/s, the upper-body posture's gain
UPPER_BODY, HANDS = "upper_body", "hands"
SPREAD = 0.06  # m, the demonstrations' bottle positions: within +-SPREAD in x and y of the nominal
YAW_SPREAD = float(np.deg2rad(20.0))  # rad, and yaws within +-YAW_SPREAD


class GraspFailedError(TpgmmWbcError, RuntimeError):
    """A demonstration's palms did not reach their grasp poses (the grasp never engaged)."""


def bottle_poses(n: int, nominal: BottlePose = NOMINAL_BOTTLE, seed: int = 0) -> list[BottlePose]:
    """``n`` demonstration bottle poses spread over the tray around ``nominal``: positions
    on a stratified (Latin-hypercube) sample of ``+-SPREAD`` m in x and y, yaws over
    ``+-YAW_SPREAD``, reproducibly (``seed``)."""
    rng = np.random.default_rng(seed)
    if n == 1:
        return [nominal]
    strata = (np.arange(n) + rng.uniform(0.2, 0.8, (3, n))) / n  # (3, n) in (0, 1), one per stratum
    u = np.array([rng.permutation(row) for row in strata])
    dx, dy, yaw = (2.0 * u - 1.0) * np.array([[SPREAD], [SPREAD], [YAW_SPREAD]])
    return [
        BottlePose((nominal.center[0] + float(a), nominal.center[1] + float(b)), nominal.yaw + float(c))
        for a, b, c in zip(dx, dy, yaw)
    ]


def new_poses(nominal: BottlePose = NOMINAL_BOTTLE) -> list[BottlePose]:
    """Three bottle poses seen in no demonstration, inside their spread: near the middle,
    between demonstrations off the axes, and near an edge (5 cm to the left, turned 17 deg)."""
    x, y = nominal.center
    return [
        BottlePose((x + 0.01, y - 0.015), nominal.yaw + float(np.deg2rad(4.0))),
        BottlePose((x - 0.035, y + 0.03), nominal.yaw - float(np.deg2rad(10.0))),
        BottlePose((x + 0.03, y + 0.05), nominal.yaw + float(np.deg2rad(17.0))),
    ]


@dataclass
class TeacherRun:
    """One demonstration: the recording and what the teacher did (for figures and tests).

    Attributes:
        recording: the measured palms, joints and the bottle's initial pose (the object frame).
        motion: this demonstration's motion; pose: its bottle pose.
        bottle: (T, 7) the bottle's measured pose at the recording's samples: position (3,) m,
            quaternion (4,), world.
        grasp: the grasp (its engagement time and errors).
        statuses: tick status -> count.
        saturated: phase -> physics steps with a torque limit reached (the joint
            controller's ``saturated_steps``, ``settle`` included); wall_time: s.
    """

    recording: BimanualRecording
    motion: ShakeMotion
    pose: BottlePose
    bottle: np.ndarray
    grasp: Grasp
    statuses: dict[str, int]
    saturated: dict[str, int]
    wall_time: float


def _pose(sim: Simulator, name: str) -> tuple[np.ndarray, np.ndarray]:
    pose = sim.frame_pose(name)
    return pose.position.copy(), pose.quaternion.copy()


def _compose(
    frame: tuple[np.ndarray, np.ndarray], local: tuple[np.ndarray, np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    return frame[0] + quat.to_matrix(frame[1]) @ local[0], quat.multiply(frame[1], local[1])


def demonstrate(
    scene: ShakeScene,
    motion: ShakeMotion,
    pose: BottlePose,
    sim: Simulator | None = None,
    stack: TaskStack | None = None,
    progress: Callable[[float], None] | None = None,
    hold_chain: bool = True,
) -> TeacherRun:
    """Run one demonstration in physics and record it at :data:`RATE`.

    Args:
        scene: the compiled scene; motion: this demonstration's motion; pose: its bottle pose.
        progress: called with the fraction done, now and then.
        hold_chain: while shaking, keep the palms' relative pose (task ``hands``, weight
            :data:`HANDS_WEIGHT`) and hold the arm joints other than the shoulder pitch
            softly (:data:`HOLD_WEIGHT`); False: the thesis's rule as it is, every upper-body
            joint but the shoulder pitch held at :data:`SHAKE_WEIGHT` (see the module docstring).

    Raises:
        GraspFailedError: the grasp did not engage by the end of the grasp phase.
    """
    wall = wallclock.perf_counter()
    sim = sim or scene.simulator()
    stack = stack or scene.stack()
    place(sim, pose, scene.home)
    grasp = Grasp(sim, height=motion.grasp_height)
    loop = ControlLoop(stack, sim)
    hands = {side: (stack.task(p), stack.task(o)) for side, (p, o) in HAND_TASKS.items()}
    upper, relative = stack.task(UPPER_BODY), stack.task(HANDS)
    weights = {task.name: task.weight.copy() for pair in hands.values() for task in pair}
    for pos, ori in hands.values():
        pos.gain = ori.gain = TEACHER_GAIN
    upper.set_weight(0.0)
    upper.gain = SHAKE_GAIN
    model = loop.model
    upper_index = np.array([model.joint_index(n) for n in upper.joints])
    shake_rows = np.array([list(upper.joints).index(n) for n in SHAKE_JOINTS])
    held = set(SHAKE_JOINTS) | set(scene.robot.definition.joint_groups["waist"])
    upper_weights = np.array([SHAKE_WEIGHT if n in held or not hold_chain else HOLD_WEIGHT for n in upper.joints])
    relative.set_weight(0.0)
    relative.gain = SHAKE_GAIN

    starts = {k: motion.settle + v for k, v in motion.phase_starts.items()}  # loop time
    pregrasp = grasp_targets(pose, motion.grasp_height, outward=motion.outward)
    at_grasp = grasp_targets(pose, motion.grasp_height)
    plan: dict[str, dict[str, PoseSegment]] = {}
    state: dict[str, object] = {}

    def segment(side: str, key: str, t0: float, duration: float, start, end) -> PoseSegment:
        plan.setdefault(key, {})[side] = PoseSegment(t0, duration, start, end)
        return plan[key][side]

    def track(segments: dict[str, PoseSegment], t: float) -> None:
        for side, (pos, ori) in hands.items():
            p, e, v, w = segments[side].at(t)
            pos.set_target(p)
            ori.set_target(e)
            pos.set_feedforward(v)
            ori.set_feedforward(w)

    def follow(loop: ControlLoop) -> None:
        t = loop.time
        if t < starts["reach"]:
            return  # settling: the targets of the loop's start
        if "reach" not in plan:
            for side in HAND_TASKS:
                target = (pregrasp[f"{side}_position"], pregrasp[f"{side}_orientation"])
                segment(side, "reach", starts["reach"], motion.reach, _pose(sim, HAND_FRAMES[side]), target)
                move = motion.grasp * GRASP_MOVE
                final = (at_grasp[f"{side}_position"], at_grasp[f"{side}_orientation"])
                segment(side, "grasp", starts["grasp"], move, target, final)
        if t < starts["grasp"]:
            track(plan["reach"], t)
        elif t < starts["bring"]:
            if not grasp.engaged:
                track(plan["grasp"], t)
            elif "hold" not in state:  # engaged: the palms stay where the welds hold them
                state["hold"] = True
                bottle = _pose(sim, BOTTLE)
                for side, (pos, ori) in hands.items():
                    hp, he = _compose(bottle, grasp.relative[side])
                    pos.set_target(hp)
                    ori.set_target(he)
                    pos.set_feedforward(None)
                    ori.set_feedforward(None)
        elif t < starts["shake"]:
            if "bring" not in plan:
                if not grasp.engaged:
                    raise GraspFailedError(_failure(grasp))
                carried = (np.array(CARRY_POSITION), np.array(CARRY_ORIENTATION))
                plan["bring_bottle"] = {
                    "bottle": PoseSegment(starts["bring"], motion.bring, _pose(sim, BOTTLE), carried)
                }
                plan["bring"] = {}
            p, e, v, w = plan["bring_bottle"]["bottle"].at(t)
            for side, (pos, ori) in hands.items():
                local = grasp.relative[side]
                hp, he = _compose((p, e), local)
                pos.set_target(hp)
                ori.set_target(he)
                pos.set_feedforward(v + np.cross(w, hp - p))
                ori.set_feedforward(w)
        else:
            if "q0" not in state:
                state["q0"] = loop.q[model.n_base_q + upper_index].copy()
                for pos, ori in hands.values():
                    pos.set_weight(0.0)
                    ori.set_weight(0.0)
                upper.set_weight(upper_weights)
                if hold_chain:
                    relative.set_target_from_configuration(model)
                    relative.set_weight(HANDS_WEIGHT)
                    for side, (pos, _) in hands.items():  # and their lateral position
                        pos.set_target(model.frame_position(model.frame(HAND_FRAMES[side])))
                        pos.set_feedforward(None)
                        pos.set_weight([0.0, LATERAL_WEIGHT, 0.0])
            offset, rate = motion.shake_offset(t - starts["shake"])
            target = state["q0"].copy()
            target[shake_rows] += offset
            velocity = np.zeros(len(target))
            velocity[shake_rows] = rate
            upper.set_target(target)
            upper.set_feedforward(velocity)

    loop.update = follow
    loop.start()
    settle_ticks = int(round(motion.settle / stack.dt))
    total = settle_ticks + int(round(motion.duration / stack.dt))
    statuses: dict[str, int] = {}
    phase_ticks = {int(round(v / stack.dt)): k for k, v in starts.items() if k != "end"}
    saturation: dict[str, int] = {}
    saturated0 = sim.controller.saturated_steps
    recorder = None
    failure = None
    try:
        for k in range(total):
            if k == settle_ticks:  # samples the state now, then every 1 / RATE s of physics
                recorder = Recorder(
                    sim,
                    frames=list(HAND_FRAMES.values()),
                    objects=[BOTTLE],
                    every=int(round(1.0 / (RATE * sim.timestep))),
                )
            if k in phase_ticks:
                saturation[phase_ticks[k]] = sim.controller.saturated_steps
            report = loop.tick()
            statuses[report.status.value] = statuses.get(report.status.value, 0) + 1
            if report.status.value == "hold_error" and "GraspFailedError" in report.reason:
                failure = report.reason
                break
            grasp.update(sim)
            if progress is not None and k % 500 == 0:
                progress(k / total)
    finally:
        for name, weight in weights.items():
            stack.task(name).set_weight(weight)
        upper.set_weight(0.0)
        relative.set_weight(0.0)
        if recorder is not None:
            recorder.detach()
    if failure is not None or not grasp.engaged:
        raise GraspFailedError(_failure(grasp))
    data = recorder.arrays()
    t_record = motion.settle
    recording = BimanualRecording.from_samples(
        data,
        HAND_FRAMES,
        RATE,
        pose.position,
        pose.quaternion,
        metadata={
            "robot": scene.robot.name,
            "base": "fixed",
            "joint_names": list(scene.robot.joint_names),
            "frames": dict(HAND_FRAMES),
            "object": BOTTLE,
            "object_frame": "the bottle's initial pose (the tray's frame: it does not move with the bottle)",
            "teacher": "scripted grasp and shake (tpgmm_wbc.scenarios.shaking)",
            "rate_hz": RATE,
            "bottle": {"center": list(pose.center), "yaw": pose.yaw},
            "phase_starts_s": motion.phase_starts,
            "shake": {
                "joints": list(SHAKE_JOINTS),
                "amplitude_rad": motion.amplitude,
                "frequency_hz": motion.frequency,
                "ramp_s": motion.ramp,
            },
            "grasp": {
                "time_s": grasp.time - t_record,
                "position_error_m": {side: e[0] for side, e in grasp.errors.items()},
                "angle_error_rad": {side: e[1] for side, e in grasp.errors.items()},
                "height_m": motion.grasp_height,
            },
            "motion": dict(motion.__dict__),
        },
    )
    bottle = np.hstack([data[f"{BOTTLE}/position"], data[f"{BOTTLE}/quaternion"]])
    marks = [*saturation.values(), sim.controller.saturated_steps]
    saturated = {name: marks[i + 1] - marks[i] for i, name in enumerate(saturation)}
    saturated["settle"] = (marks[0] if marks else sim.controller.saturated_steps) - saturated0
    return TeacherRun(recording, motion, pose, bottle, grasp, statuses, saturated, wallclock.perf_counter() - wall)


def _failure(grasp: Grasp) -> str:
    errors = ", ".join(
        f"{side} {100 * d:.1f} cm / {np.rad2deg(a):.1f} deg" for side, (d, a) in grasp.hand_errors().items()
    )
    return (
        f"the grasp did not engage by the end of the grasp phase (palms from their grasp poses: {errors}; "
        f"tolerance {100 * grasp.position_tolerance:.1f} cm / {np.rad2deg(grasp.angle_tolerance):.0f} deg)"
    )


def demonstrations(
    scene: ShakeScene,
    poses: list[BottlePose],
    seed: int = 1,
    progress: Callable[[int, float], None] | None = None,
    motion: ShakeMotion | None = None,
) -> list[TeacherRun]:
    """One demonstration per bottle pose, each with its own variation of ``motion``
    (``frequency``: the nominal shake frequency, Hz)."""
    rng = np.random.default_rng(seed)
    motion = motion or ShakeMotion()
    sim, stack = scene.simulator(), scene.stack()
    runs = []
    for i, pose in enumerate(poses):
        runs.append(
            demonstrate(
                scene,
                varied(motion, rng),
                pose,
                sim,
                stack,
                progress=None if progress is None else (lambda f, i=i: progress(i, f)),
            )
        )
    return runs


__all__ = [
    "GraspFailedError",
    "TeacherRun",
    "bottle_poses",
    "demonstrate",
    "demonstrations",
    "new_poses",
]
