"""The scripted teacher: sweeps for several area poses and records what the robot did.

The teacher is independent of the learner: it tracks the parametric motion of
:mod:`.motion` (moved with the area) with the whole-body controller in MuJoCo physics, the
hand tasks at gain 50/s plus the motion's velocities as feed-forward. What is recorded is
what was *measured* (the tool frames' poses and the joints, at 100 Hz, by a
:class:`~tpgmm_wbc.simulation.Recorder`), as a kinesthetic
demonstration would be; each demonstration has its own area pose and a human-like
variation of the motion (:func:`.motion.varied`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ...control.stack import TaskStack
from ...runtime.loop import ControlLoop
from ...simulation import Recorder, Simulator
from ...skills.bimanual.recording import BimanualRecording
from .motion import AreaPose, SweepMotion, varied
from .scene import AREA, BROOM, HAND_FRAMES, HAND_TASKS, TORSO_AXIS, SweepScene, hand_targets, place, start_posture

RATE = 100.0  # Hz, recording rate
SETTLE = 0.3  # s at the start pose before the motion starts
TEACHER_GAIN = 50.0  # 1/s, the hand tasks' feedback gain while demonstrating


def demonstration_areas(
    n: int, base: AreaPose, spread: float = np.deg2rad(12.0), shift: float = 0.03, seed: int = 0
) -> list[AreaPose]:
    """``n`` area poses around ``base``: turned about the torso axis over ``[-spread, spread]``
    (rad) and shifted by up to ``shift`` m, reproducibly (``seed``)."""
    rng = np.random.default_rng(seed)
    angles = np.linspace(-spread, spread, n) if n > 1 else np.zeros(1)
    out = []
    for angle in angles:
        pose = base.rotated_about(TORSO_AXIS, float(angle))
        dx, dy = rng.uniform(-shift, shift, 2)
        out.append(AreaPose((pose.center[0] + dx, pose.center[1] + dy), pose.yaw))
    return out


@dataclass
class TeacherRun:
    """One demonstration: the recording and what the teacher aimed at (for figures)."""

    recording: BimanualRecording
    motion: SweepMotion
    area: AreaPose
    head: np.ndarray  # (T, 3) broom head, m, base frame
    statuses: dict[str, int]


def demonstrate(
    scene: SweepScene,
    motion: SweepMotion,
    area: AreaPose,
    sim: Simulator | None = None,
    stack: TaskStack | None = None,
    progress: Callable[[float], None] | None = None,
) -> TeacherRun:
    """Run one demonstration in physics and record it at :data:`RATE`.

    Args:
        scene: the compiled scene; motion: this demonstration's motion; area: its area pose.
        progress: called with the fraction done, now and then.
    """
    sim = sim or scene.simulator()
    stack = stack or scene.stack()
    q0 = start_posture(motion, area, stack, q=scene.home)
    place(sim, area, q0)
    loop = ControlLoop(stack, sim)
    tasks = {side: (stack.task(p), stack.task(o)) for side, (p, o) in HAND_TASKS.items()}
    for pos, ori in tasks.values():
        pos.gain = ori.gain = TEACHER_GAIN
    rotation = area.rotation

    def follow(loop: ControlLoop) -> None:
        t = max(loop.time - SETTLE, 0.0)
        targets = hand_targets(motion, area, t)
        velocities = motion.velocities(t) if loop.time > SETTLE else None
        for side, (pos, ori) in tasks.items():
            pos.set_target(targets[f"{side}_position"])
            ori.set_target(targets[f"{side}_orientation"])
            pos.set_feedforward(None if velocities is None else rotation @ velocities[f"{side}_position"])
            ori.set_feedforward(None if velocities is None else rotation @ velocities[f"{side}_orientation"])

    loop.update = follow
    loop.start()
    settle_ticks = int(round(SETTLE / stack.dt))
    motion_ticks = int(round(motion.duration / stack.dt))
    total = settle_ticks + motion_ticks
    statuses: dict[str, int] = {}
    recorder = None
    for k in range(total):
        if k == settle_ticks:  # samples the state now, then every 1 / RATE s of physics
            recorder = Recorder(
                sim,
                frames=list(HAND_FRAMES.values()),
                objects=[f"{BROOM}_head"],
                every=int(round(1.0 / (RATE * sim.timestep))),
            )
        report = loop.tick()
        statuses[report.status.value] = statuses.get(report.status.value, 0) + 1
        if progress is not None and k % 500 == 0:
            progress(k / total)
    recorder.detach()
    data = recorder.arrays()
    recording = BimanualRecording.from_samples(
        data,
        HAND_FRAMES,
        RATE,
        area.position,
        area.quaternion,
        metadata={
            "robot": scene.robot.name,
            "base": "fixed",
            "joint_names": list(scene.robot.joint_names),
            "frames": dict(HAND_FRAMES),
            "object": AREA,
            "teacher": "scripted sweep (tpgmm_wbc.scenarios.sweeping)",
            "rate_hz": RATE,
            "area": {"center": list(area.center), "yaw": area.yaw},
            "motion": {k: v for k, v in motion.__dict__.items()},
        },
    )
    return TeacherRun(recording, motion, area, data[f"{BROOM}_head/position"], statuses)


def demonstrations(
    scene: SweepScene, areas: list[AreaPose], seed: int = 1, progress: Callable[[int, float], None] | None = None
) -> list[TeacherRun]:
    """One demonstration per area pose, each with its own variation of the motion."""
    rng = np.random.default_rng(seed)
    sim, stack = scene.simulator(), scene.stack()
    runs = []
    for i, area in enumerate(areas):
        motion = varied(scene.motion, rng)
        runs.append(
            demonstrate(
                scene, motion, area, sim, stack, progress=None if progress is None else (lambda f, i=i: progress(i, f))
            )
        )
    return runs


__all__ = ["TeacherRun", "demonstrate", "demonstrations", "demonstration_areas"]
