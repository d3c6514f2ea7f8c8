"""Talos standing in MuJoCo physics while both hands follow moving targets.

The stack is ``tasks/talos_standing.yaml``: floating base, both feet as hard equality
constraints, a centre-of-mass task, position tasks on both tool frames, a torso orientation
and a posture. The hand targets turn on circles (radius 5 cm, 0.5 Hz by default) in the
frontal (y-z) plane, in opposite phase, with their velocity as feed-forward. The joints are
driven by the simulator's PD + gravity compensation from the loop's position and velocity
targets (1 kHz physics, 2 ms ticks).

``run(out_dir)`` returns and saves (``metrics.json``) the acceptance numbers: pelvis (base)
height change, CoM drift, hand tracking errors, joint-limit margins, foot slip, tick
statuses and the per-stage tick time; a plot (``talos_standing.png``) of the hand
targets against the actual hands and of the CoM; and the executed time series
(``runs/standing.npz``, :data:`RUN_KEYS`). ``video=True`` also renders an MP4. The
files replace the output folder once complete (:mod:`tpgmm_wbc.scenarios.outputs`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..runtime.loop import ControlLoop, TickReport, TickStatus
from ..runtime.stack_file import load_stack
from ..simulation import Simulator
from .outputs import RunOutputs
from .progress import Progress
from .run_files import QUATERNION, SAMPLES, TIME, key, write_runs

STACK = "talos_standing"
HANDS = ("left_hand", "right_hand")
FRAMES = {"left_hand": "left_tool", "right_hand": "right_tool"}
SETTLE = 0.5  # s: tracking errors are measured after the first half second
TORSO = "torso_2_link"  # the torso orientation task's frame
FEET = ("left_foot", "right_foot")
#: The run file's name, ``runs/standing.npz``.
RUN = "standing"
WORLD = "world"
#: The arrays of ``runs/standing.npz`` (:mod:`tpgmm_wbc.scenarios.run_files`); every row is
#: measured after the tick's physics, the first one before the first tick.
RUN_KEYS = {
    "time": {**TIME, "description": "time since the start, s"},
    "q": key((SAMPLES, "n"), "rad", "", "measured joint positions (the robot's joint order, base excluded)"),
    "q_target": key((SAMPLES, "n"), "rad", "", "joint position targets commanded to the joint controller"),
    "base_position": key((SAMPLES, 3), "m", WORLD, "measured position of the floating base"),
    "base_orientation": key((SAMPLES, 4), QUATERNION, WORLD, "measured orientation of the floating base"),
    "torso_orientation": key((SAMPLES, 4), QUATERNION, WORLD, f"measured orientation of {TORSO} (torso task)"),
    "com": key((SAMPLES, 3), "m", WORLD, "measured centre of mass of the robot (com task)"),
    **{
        f"{hand}_{what}": key((SAMPLES, 3), "m", WORLD, f"{text} of {FRAMES[hand]} ({hand} task)")
        for hand in HANDS
        for what, text in (("position", "measured position"), ("target", "target position"))
    },
    **{f"{foot}_position": key((SAMPLES, 3), "m", WORLD, f"measured position of {foot} (hard task)") for foot in FEET},
}


@dataclass(frozen=True)
class CircleTarget:
    """A point on a circle in the world's y-z plane: ``centre + r [0, cos w t - cos phase...]``
    starting at ``start`` (so that the target starts where the hand is).

    Args:
        start: (3,) position at t = 0, m.
        radius: m; frequency: Hz; phase: rad.
    """

    start: np.ndarray
    radius: float = 0.05
    frequency: float = 0.5
    phase: float = 0.0

    def __call__(self, t: float) -> np.ndarray:
        a = 2 * np.pi * self.frequency * t + self.phase
        return self.start + self.radius * np.array(
            [0.0, np.cos(a) - np.cos(self.phase), np.sin(a) - np.sin(self.phase)]
        )

    def velocity(self, t: float) -> np.ndarray:
        """(3,) m/s, world: the feed-forward of the hand task."""
        w = 2 * np.pi * self.frequency
        a = w * t + self.phase
        return self.radius * w * np.array([0.0, -np.sin(a), np.cos(a)])


class _Log:
    """What the scenario records every tick (measured after the tick's physics)."""

    def __init__(self, loop: ControlLoop, targets: dict[str, CircleTarget]):
        self.loop = loop
        self.sim: Simulator = loop.plant.sim
        self.targets = targets
        self.rows: dict[str, list] = {
            k: []
            for k in (
                "time",
                "base_z",
                "base_position",
                "base_orientation",
                "torso_orientation",
                "com",
                "q",
                "q_target",
                *HANDS,
                *(f"{h}_target" for h in HANDS),
                "feet",
            )
        }
        self.statuses: dict[str, int] = {}
        self.reasons: list[str] = []
        self.timings: list[list[float]] = []
        self._com = loop.model

    def __call__(self, report: TickReport) -> None:
        sim, rows = self.sim, self.rows
        self.statuses[report.status.value] = self.statuses.get(report.status.value, 0) + 1
        if report.status is not TickStatus.OK and len(self.reasons) < 10:
            self.reasons.append(f"tick {report.tick}: {report.status.value}: {report.reason}")
        t = self.loop.elapsed
        q, _ = sim.robot_state()
        rows["time"].append(t)
        rows["base_z"].append(q[2])
        rows["base_position"].append(q[:3])
        rows["base_orientation"].append(q[3:7])
        rows["torso_orientation"].append(sim.frame_pose(TORSO).quaternion)
        rows["q"].append(q[7:])
        rows["q_target"].append(sim.controller.q_target.copy())
        rows["com"].append(self._measured_com())
        for hand in HANDS:
            rows[hand].append(sim.frame_pose(FRAMES[hand]).position)
            rows[f"{hand}_target"].append(self.targets[hand](t))
        rows["feet"].append(np.concatenate([sim.frame_pose(f).position for f in FEET]))
        if report.timing is not None:
            tm = report.timing
            self.timings.append([tm.kinematics, tm.targets, tm.models, tm.qp, tm.command, tm.physics, tm.total])

    def _measured_com(self) -> np.ndarray:
        data, robot = self.sim.data, self.sim.robot
        bodies = np.array(robot.mj_body_ids)
        mass = self.sim.model.body_mass[bodies]
        return mass @ data.xipos[bodies] / mass.sum()

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.array(v) for k, v in self.rows.items()}


def simulate(
    duration: float = 10.0,
    radius: float = 0.05,
    frequency: float = 0.5,
    timing: bool = True,
    video: Path | None = None,
    progress: Callable[[float], None] | None = None,
) -> tuple[dict, dict[str, np.ndarray]]:
    """Run the scenario; returns ``(metrics, recorded arrays)``. ``progress`` is called with
    the fraction of the ticks done, now and then."""
    stack = load_stack(STACK)
    sim = Simulator(stack.robot)
    loop = ControlLoop(stack, sim, timing=timing)
    loop.start()
    model = loop.model
    targets = {}
    for hand, phase in zip(HANDS, (0.0, np.pi)):
        start = model.frame_position(model.frame(FRAMES[hand])).copy()
        targets[hand] = CircleTarget(start, radius, frequency, phase)
    loop.targets = [(stack.task(h), targets[h], targets[h].velocity) for h in HANDS]
    log = _Log(loop, targets)
    log(TickReport(-1, 0.0, TickStatus.OK, "", np.zeros(model.nv)))  # the initial state
    log.statuses.clear()
    writer = None
    if video is not None:
        from ..simulation import SceneRenderer, VideoWriter

        writer = VideoWriter(SceneRenderer(sim, 640, 480), video, fps=30)
        sim.observers.append(writer)
    ticks = int(round(duration / stack.dt))
    fell_at = None
    for k in range(ticks):
        log(loop.tick())
        if fell_at is None and sim.is_fallen():
            fell_at = sim.time
        if progress is not None and k % 100 == 99:
            progress((k + 1) / ticks)
    if writer is not None:
        writer.close()
    data = log.arrays()
    return _metrics(stack, data, log, fell_at, duration), data


def _metrics(stack, data: dict[str, np.ndarray], log: _Log, fell_at: float | None, duration: float) -> dict:
    limits = stack.controller.model.limits
    q, q_target = data["q"], data["q_target"]
    margin = np.minimum(q - limits.lower, limits.upper - q)  # measured (T, n), rad
    target_margin = np.minimum(q_target - limits.lower, limits.upper - q_target)
    settled = data["time"] >= min(SETTLE, 0.5 * duration)
    hands = {}
    for hand in HANDS:
        error = np.linalg.norm(data[hand] - data[f"{hand}_target"], axis=1)[settled]
        hands[hand] = {"rms_m": float(np.sqrt(np.mean(error**2))), "max_m": float(error.max())}
    com = data["com"]
    feet = data["feet"]
    out = {
        "duration_s": duration,
        "ticks": int(sum(log.statuses.values())),
        "fallen": fell_at is not None,
        "fell_at_s": fell_at,
        "pelvis_height_change_m": float(np.abs(data["base_z"] - data["base_z"][0]).max()),
        "com_drift_horizontal_m": float(np.linalg.norm(com[:, :2] - com[0, :2], axis=1).max()),
        "com_drift_vertical_m": float(np.abs(com[:, 2] - com[0, 2]).max()),
        "hand_tracking_error": hands,
        "foot_slip_m": float(np.linalg.norm((feet - feet[0]).reshape(len(feet), 2, 3), axis=2).max()),
        "joint_limit_margin_min_rad": float(margin.min()),
        "joint_limit_margin_joint": stack.robot.joint_names[int(np.argmin(margin.min(axis=0)))],
        "joint_limit_violations": int((margin < -1e-6).sum()),
        "commanded_limit_margin_min_rad": float(target_margin.min()),
        "statuses": dict(log.statuses),
        "unusual_ticks": log.reasons,
    }
    if log.timings:
        names = ("kinematics", "targets", "models", "qp", "command", "physics", "total")
        mean = np.mean(log.timings, axis=0)
        out["tick_time_ms"] = {n: float(1e3 * m) for n, m in zip(names, mean)}
    return out


def run_file(data: dict[str, np.ndarray], dt: float | None = None) -> tuple[dict[str, np.ndarray], dict]:
    """The recorded arrays as the run file ``runs/standing.npz``: ``(arrays, metadata)``
    with the keys of :data:`RUN_KEYS`."""
    arrays = {k: data[k] for k in ("time", "q", "q_target", "base_position", "base_orientation", "torso_orientation")}
    arrays["com"] = data["com"]
    for hand in HANDS:
        arrays[f"{hand}_position"], arrays[f"{hand}_target"] = data[hand], data[f"{hand}_target"]
    for i, foot in enumerate(FEET):
        arrays[f"{foot}_position"] = data["feet"][:, 3 * i : 3 * i + 3]
    time = data["time"]
    metadata = {
        "scenario": "talos_standing",
        "experiment": RUN,
        "robot": "talos",
        "base": "floating",
        "stack": STACK,
        "dt_s": float(time[1] - time[0]) if dt is None and len(time) > 1 else dt,
        "push": None,
        "keys": {k: RUN_KEYS[k] for k in arrays},
    }
    return arrays, metadata


def plot(data: dict[str, np.ndarray], path: Path) -> Path:
    """Hand targets vs actual (y and z displacement of each hand), hand errors, and the CoM
    and pelvis drift over time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = data["time"]
    fig, axes = plt.subplots(4, 1, figsize=(9, 10), sharex=True)
    for row, hand in enumerate(HANDS):
        start = data[f"{hand}_target"][0]
        for axis, colour in ((1, "tab:blue"), (2, "tab:red")):
            name = "xyz"[axis]
            axes[row].plot(
                t,
                1e3 * (data[f"{hand}_target"][:, axis] - start[axis]),
                color=colour,
                alpha=0.35,
                lw=4,
                label=f"target {name}",
            )
            axes[row].plot(t, 1e3 * (data[hand][:, axis] - start[axis]), color=colour, lw=1, label=f"actual {name}")
        axes[row].set_ylabel(f"{hand.replace('_', ' ')}, mm")
        axes[row].legend(ncol=4, fontsize=8, loc="upper right")
    for hand, colour in zip(HANDS, ("tab:green", "tab:purple")):
        error = np.linalg.norm(data[hand] - data[f"{hand}_target"], axis=1)
        axes[2].plot(t, 1e3 * error, color=colour, label=hand.replace("_", " "))
    axes[2].set_ylabel("hand error, mm")
    axes[2].legend(fontsize=8, loc="upper right")
    com = data["com"]
    for axis, name in enumerate("xyz"):
        axes[3].plot(t, 1e3 * (com[:, axis] - com[0, axis]), label=f"CoM {name}")
    axes[3].plot(t, 1e3 * (data["base_z"] - data["base_z"][0]), "k--", label="pelvis z")
    axes[3].set_ylabel("drift from start, mm")
    axes[3].set_xlabel("time, s")
    axes[3].legend(ncol=4, fontsize=8, loc="upper right")
    fig.suptitle("Talos standing in MuJoCo (feet hard, CoM task): hands on moving targets")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def run(
    out_dir: str | Path = "out/talos_standing",
    duration: float = 10.0,
    radius: float = 0.05,
    frequency: float = 0.5,
    video: bool = False,
    progress: bool = True,
) -> dict:
    """Simulate, save ``metrics.json`` and ``talos_standing.png`` (and ``talos_standing.mp4``
    when ``video``) in ``out_dir``; returns the metrics. ``progress``: a bar on stderr if it
    is a terminal."""
    with RunOutputs(out_dir) as outputs, Progress([f"{duration:g} s simulated"], enabled=progress) as bar:
        video_path = outputs.path("talos_standing.mp4") if video else None
        metrics, data = simulate(duration, radius, frequency, video=video_path, progress=bar)
        bar.close()
        metrics["plot"] = outputs.final(plot(data, outputs.path("talos_standing.png")))
        metrics["runs"] = write_runs(outputs, {RUN: run_file(data)})
        if video:
            metrics["video"] = outputs.final("talos_standing.mp4")
        outputs.commit(metrics)
    return metrics


def summary(metrics: dict) -> str:
    """The run's main numbers in a few lines; ``metrics.json`` has them all."""
    hands = ", ".join(
        f"{hand.split('_')[0]} {1e3 * e['rms_m']:.1f} mm (max {1e3 * e['max_m']:.1f})"
        for hand, e in metrics["hand_tracking_error"].items()
    )
    ok, total = metrics["statuses"].get("ok", 0), sum(metrics["statuses"].values())
    fallen = f"FELL at {metrics['fell_at_s']:.2f} s" if metrics["fallen"] else "standing"
    lines = [
        f"talos_standing: {metrics['duration_s']:g} s in MuJoCo physics, {fallen}; {ok}/{total} ticks ok",
        f"drift        pelvis height {1e3 * metrics['pelvis_height_change_m']:.1f} mm, CoM "
        f"{1e3 * metrics['com_drift_horizontal_m']:.1f} mm horizontal / {1e3 * metrics['com_drift_vertical_m']:.1f} mm "
        f"vertical, feet {1e3 * metrics['foot_slip_m']:.2f} mm",
        f"hands        RMS error {hands}",
        f"joint limits smallest margin {metrics['joint_limit_margin_min_rad']:.3f} rad "
        f"({metrics['joint_limit_margin_joint']}), {metrics['joint_limit_violations']} violations",
    ]
    if "tick_time_ms" in metrics:
        lines.append("per tick, mean ms: " + "  ".join(f"{k} {v:.2f}" for k, v in metrics["tick_time_ms"].items()))
    return "\n".join(lines)
