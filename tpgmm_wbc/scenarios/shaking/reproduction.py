"""The learned shaking skill on the simulated G1: one closed-loop run from a stack file.

The run is built the way a user would run the skill without this scenario: the stack file
``tasks/g1_shaking_skill.yaml`` names the skill (``type: configuration``) and its model file;
here the model file is the one just learned and the object is the run's bottle pose
(:func:`skill_stack`). Every control tick (2 ms) the loop evaluates the skill
(:class:`tpgmm_wbc.skills.configuration.ConfigurationSkill`: GMR over time in each frame, the
frames' candidate configurations at the measured joints, their product as the target and
weight of one joint task), solves the QP, commands the joints and steps MuJoCo; after the
physics, the grasp engages if both palms are at the bottle (:class:`.grasp.Grasp`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...control.stack import TaskStack, read_stack
from ...runtime.loop import ControlLoop
from ...runtime.stack_file import load_stack
from ...simulation import Simulator
from ...skills.configuration import ConfigurationSkill
from .grasp import Grasp
from .scene import HAND_FRAMES, BottlePose, ShakeScene, bottle_pose, place

SKILL_STACK = "g1_shaking_skill"
RECORD_EVERY = 5  # ticks: the run is recorded at 100 Hz (2 ms ticks)
EXTRA = 0.5  # s run after the demonstrations' duration (the skill holds its last output)


def skill_stack(scene: ShakeScene, model_file: str | Path, pose: BottlePose, gain: float | None = None) -> TaskStack:
    """The skill's stack file with ``model_file`` and the bottle pose as its skill entry."""
    content = read_stack(SKILL_STACK)[2]  # the shipped file's content, as a mapping
    entry = content["skills"][0]
    entry["model"] = str(Path(model_file).resolve())
    entry["object"] = {"position": pose.position.tolist(), "orientation": pose.quaternion.tolist()}
    if gain is not None:
        next(t for t in content["tasks"] if t["name"] == entry.get("task", "configuration"))["gain"] = float(gain)
    return load_stack(content, robot=scene.robot)


@dataclass
class RunLog:
    """A run sampled at 100 Hz (``time`` s from the loop's start: the skill's clock until the
    demonstrations' duration, which it then holds; world frame; SI units).

    Arrays (after :meth:`arrays`): ``time (N,)``, ``q (N, k)`` the skill's joints measured,
    ``reference (N, k)`` the product's mean, ``candidates (N, P, k)`` each frame's candidate,
    ``variances (N, P, k)`` the diagonal of its covariance, ``product_variance (N, k)``,
    ``{side}_position (N, 3)``, ``{side}_orientation (N, 4)`` the palms measured,
    ``bottle_position (N, 3)``, ``bottle_orientation (N, 4)``, ``engaged (N,)``.
    """

    joints: list[str]
    frames: list[str]
    rows: dict[str, list] = field(default_factory=dict)
    statuses: dict[str, int] = field(default_factory=dict)
    reasons: list[str] = field(default_factory=list)
    grasp_time: float | None = None
    grasp_errors: dict[str, tuple[float, float]] = field(default_factory=dict)
    saturated_steps: int = 0
    tick_seconds: list[float] = field(default_factory=list)  # per tick without the physics
    tick_total: list[float] = field(default_factory=list)  # with it (real time: below the tick)

    def add(self, **values: object) -> None:
        for key, value in values.items():
            self.rows.setdefault(key, []).append(np.array(value, dtype=float))

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.array(v) for k, v in self.rows.items()}


def reproduce(
    scene: ShakeScene,
    model_file: str | Path,
    pose: BottlePose,
    duration: float | None = None,
    sim: Simulator | None = None,
    observer: Callable[[Simulator, ConfigurationSkill], None] | None = None,
    progress: Callable[[float], None] | None = None,
    gain: float | None = None,
) -> RunLog:
    """Run the skill of ``model_file`` for a bottle at ``pose`` from the scene's start posture.

    Args:
        duration: s of skill time (default: the model's, plus :data:`EXTRA`).
        observer: ``f(sim, skill)`` after every tick (videos).
        gain: the joint task's gain, 1/s (default: the stack file's).
    """
    sim = sim or scene.simulator()
    place(sim, pose, scene.home)
    grasp = Grasp(sim)
    stack = skill_stack(scene, model_file, pose, gain)
    skill = next(s for s in stack.skills if isinstance(s, ConfigurationSkill))
    duration = skill.model.duration + EXTRA if duration is None else float(duration)
    loop = ControlLoop(stack, sim, timing=True)
    loop.start()
    t0 = sim.time
    log = RunLog(list(skill.model.joints), [f.name for f in skill.model.frames])
    joints = np.array([scene.robot.joint_names.index(j) for j in skill.model.joints])
    saturated = sim.controller.saturated_steps
    ticks = int(round(duration / stack.dt))
    for k in range(ticks):
        report = loop.tick()
        log.statuses[report.status.value] = log.statuses.get(report.status.value, 0) + 1
        if report.status.value != "ok" and len(log.reasons) < 10:
            log.reasons.append(f"tick {report.tick}: {report.status.value}: {report.reason}")
        if report.timing is not None:
            log.tick_seconds.append(report.timing.total - report.timing.physics)
            log.tick_total.append(report.timing.total)
        grasp.update(sim)
        if observer is not None:
            observer(sim, skill)
        if progress is not None and k % 250 == 0:
            progress(k / ticks)
        if k % RECORD_EVERY or skill.last is None:
            continue
        last = skill.last
        q, _ = sim.robot_state()
        rows = {
            "time": loop.time,  # the tick's (the skill's clock, clamped at the end, is min(time, duration))
            "q": q[sim.robot.joint_map.n_base_q + joints],
            "reference": last.mean,
            "candidates": np.array(last.means),
            "variances": np.array([np.diag(c) for c in last.covariances]),
            "product_variance": np.diag(last.covariance),
            "engaged": float(grasp.engaged),
        }
        for side, frame in HAND_FRAMES.items():
            hand = sim.frame_pose(frame)
            rows[f"{side}_position"], rows[f"{side}_orientation"] = hand.position, hand.quaternion
        rows["bottle_position"], rows["bottle_orientation"] = bottle_pose(sim)
        log.add(**rows)
    log.grasp_time = None if grasp.time is None else grasp.time - t0
    log.grasp_errors = dict(grasp.errors)
    log.saturated_steps = sim.controller.saturated_steps - saturated
    return log
