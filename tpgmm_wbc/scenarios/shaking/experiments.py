"""The shaking scenario's experiments (thesis §5.3), each a few physics runs of the skill.

* ``reproduce``: the P = 2 model for three bottle poses seen in no demonstration;
* ``ablation``: P = 1 with only the joint frame, and with only the bottle frame, for the
  first new pose;
* ``null_space``: both elbows' poses learned in the null space of the palms (5.17) next to
  the bottle frame, against the bottle frame alone: the elbows follow their demonstrated
  poses and the palms move as without them (a null-space operator at work).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from ...skills.configuration import ConfigurationModel
from ..observers import both
from .learning import ELBOWS, PALMS, AlignedDemonstrations, frame_poses
from .metrics import PHASES, grasp_errors, run_metrics
from .reproduction import RunLog, reproduce
from .scene import BottlePose, ShakeScene

Progress = Callable[[float], None] | None


def reproduce_poses(
    scene: ShakeScene,
    model_file: Path,
    poses: list[BottlePose],
    aligned: AlignedDemonstrations,
    duration: float | None = None,
    progress: Callable[[int, float], None] | None = None,
    observer=None,
    sim=None,
    live=None,
) -> tuple[list[dict], list[RunLog]]:
    """One run per pose; ``reproduce.poses[i]`` metrics and the logs. ``observer`` (e.g. a
    video writer of ``sim``'s renderer) watches the first run, on ``sim``; ``live`` (an
    ``f(sim, skill)``, the browser viewer's) watches every run."""
    metrics, logs = [], []
    for i, pose in enumerate(poses):
        log = reproduce(
            scene,
            model_file,
            pose,
            duration,
            sim=sim if i == 0 else None,
            observer=both(observer if i == 0 else None, live),
            progress=None if progress is None else (lambda f, i=i: progress(i, f)),
        )
        metrics.append(run_metrics(log, pose, aligned))
        logs.append(log)
    return metrics, logs


ABLATIONS = ("joint_frame_only", "bottle_frame_only")


def ablation(
    scene: ShakeScene,
    model_files: dict[str, Path],
    poses: list[BottlePose],
    aligned: AlignedDemonstrations,
    duration: float | None = None,
    progress: Progress = None,
) -> tuple[dict, dict[str, list[RunLog]]]:
    """Each of :data:`ABLATIONS` for every pose: per model, the metrics of each pose
    (``poses``) and their means over the poses of the issue's two numbers."""
    metrics: dict = {}
    logs: dict[str, list[RunLog]] = {}
    runs = len(ABLATIONS) * len(poses)
    for k, name in enumerate(ABLATIONS):
        per_pose = []
        for i, pose in enumerate(poses):
            done = k * len(poses) + i
            log = reproduce(
                scene,
                model_files[name],
                pose,
                duration,
                progress=None if progress is None else (lambda f, d=done: progress((d + f) / runs)),
            )
            per_pose.append(run_metrics(log, pose, aligned))
            logs.setdefault(name, []).append(log)
        metrics[name] = {
            "grasp_position_error_m": float(np.mean([m["grasp_position_error_m"] for m in per_pose])),
            "shoulder_amplitude_ratio": float(np.mean([m["shoulder_amplitude_ratio"] for m in per_pose])),
            "poses": per_pose,
        }
    return metrics, logs


def _elbows(robot, q: np.ndarray, joints: list[str] | None = None) -> np.ndarray:
    """World positions (N, 2, 3) of the elbows along ``q``: full configurations (N, nq), or
    the skill's ``joints`` (N, k) with the other joints at home (fixed base)."""
    if joints is not None:
        full = np.tile(robot.home, (q.shape[0], 1))
        full[:, [robot.joint_names.index(j) for j in joints]] = q
        q = full
    return frame_poses(robot, q, ELBOWS)[:, :, 4:]


def null_space(
    scene: ShakeScene,
    model_file: Path,
    pose: BottlePose,
    aligned: AlignedDemonstrations,
    without: RunLog,
    duration: float | None = None,
    progress: Progress = None,
) -> tuple[dict, dict[str, dict[str, np.ndarray]]]:
    """The null-space model's run against ``without`` (the bottle frame alone, same pose).

    Metrics over the reach-and-grasp phase: each run's elbow distance to the elbows' learned
    mean pose (the (5.17) frame's GMR), the palms' distance between the two runs, and each
    run's grasp errors. Returns the metrics and the series for the figure.
    """
    robot = scene.robot
    model = ConfigurationModel.load(model_file)
    log = reproduce(scene, model_file, pose, duration, progress=progress)
    runs = {"null_space": log.arrays(), "bottle_frame_only": without.arrays()}
    series: dict[str, dict[str, np.ndarray]] = {}
    start, end = (aligned.phases[p] for p in PHASES["reach_grasp"])
    elbow_frame = model.frames[1]
    metrics: dict = {"secondary_points": ELBOWS, "primary_points": PALMS, "form": elbow_frame.form}
    for name, rows in runs.items():
        t = rows["time"]
        window = (t >= start) & (t < end)
        elbows = _elbows(robot, rows["q"], log.joints)
        palms = np.stack([rows["left_position"], rows["right_position"]], axis=1)
        learned = model.local_gmr(t)[1][0]  # (N, m w): the elbows' learned mean positions (or poses)
        w = elbow_frame.width
        target = np.stack([learned[:, w * i : w * i + 3] for i in range(len(ELBOWS))], axis=1)
        error = np.linalg.norm(elbows - target, axis=2)[window]
        series[name] = {
            "time": t,
            "left_elbow": elbows[:, 0],
            "right_elbow": elbows[:, 1],
            "left_palm": palms[:, 0],
            "right_palm": palms[:, 1],
        }
        run_log = log if name == "null_space" else without
        distance, angle = grasp_errors(run_log, pose)
        metrics[name] = {
            "elbow_error_mean_m": float(error.mean()),
            "elbow_error_max_m": float(error.max()),
            "grasp_position_error_m": distance,
            "grasp_orientation_error_deg": angle,
            "grasp_engaged": run_log.grasp_time is not None,
        }
    a, b = series["null_space"], series["bottle_frame_only"]
    n = min(a["time"].size, b["time"].size)
    window = (a["time"][:n] >= start) & (a["time"][:n] < end)
    gap = np.max([np.linalg.norm(a[f"{s}_palm"][:n] - b[f"{s}_palm"][:n], axis=1)[window] for s in ("left", "right")])
    metrics["palm_gap_max_m"] = float(gap)
    metrics["elbow_error_ratio"] = float(
        metrics["null_space"]["elbow_error_mean_m"] / metrics["bottle_frame_only"]["elbow_error_mean_m"]
    )
    metrics["ticks"] = dict(log.statuses)
    demos = [_elbows(robot, d.q) for d in aligned.demos]
    series["demonstrations"] = {
        "time": aligned.time,
        "left_elbow": np.array([d[:, 0] for d in demos]),
        "right_elbow": np.array([d[:, 1] for d in demos]),
    }
    return metrics, series
