"""Bimanual shaking (thesis ch. 5, §5.3): G1 reaches, grasps and shakes a bottle, learned in
configuration space from operational- and configuration-space demonstrations.

``run(out_dir, experiment="all")`` does everything end to end on G1 (fixed base) in MuJoCo:

1. the scene (:mod:`.scene`: a tray, a free bottle, the grasp's welds) and 10 scripted
   demonstrations of about 13 s at 100 Hz, each for its own bottle pose (:mod:`.teacher`):
   reach and grasp with both palms and bring the bottle to the chest in operational space,
   then shake it with sines on both shoulder pitch joints; saved as recordings;
2. learning (:mod:`.learning`): DTW alignment, then the configuration-space TP-GMM with
   K = 10 and per-arm P = 2 (the bottle frame (5.15) through the upper-body pseudo-inverse,
   the joint frame (5.13)), the two P = 1 ablations and the null-space model (5.17); the
   BIC of other K; the aligned demonstrations as a dataset file;
3. the experiments (:mod:`.experiments`): ``reproduce`` (three new bottle poses),
   ``ablation``, ``null_space``;
4. ``metrics.json``, the figures (:mod:`.figures`, after Figs. 5.4–5.7), the executed runs
   (``runs/*.npz``, :mod:`.runs`), the shake-frequency table (:mod:`.amplitude`) and, on
   request, an MP4 of the first reproduction.

The files are staged and replace the output folder as a whole once the run is complete.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ...errors import InputError
from ..outputs import RunOutputs, json_value
from ..progress import Progress
from ..run_files import write_runs
from . import amplitude, figures, learning
from . import experiments as ex
from .motion import ShakeMotion
from .reproduction import SKILL_STACK
from .runs import run_file
from .scene import NOMINAL_BOTTLE, build_scene
from .teacher import bottle_poses, demonstrations, new_poses

EXPERIMENTS = ("reproduce", "ablation", "null_space")
N_DEMONSTRATIONS = 10
#: Shake frequencies (Hz) of the table of what GMR over time holds (synthetic joints with the
#: teacher's phase timing, K = 10 and 20).
FREQUENCIES = (0.25, 0.35, 0.5, 0.75, 1.0)
#: A camera in front of the robot, to its left, framing the robot, the tray and the chest.
VIDEO_VIEW = {"lookat": (0.3, 0.0, 1.0), "distance": 1.9, "azimuth": 150.0, "elevation": -15.0}


def run(
    out_dir: str | Path = "out/shaking",
    experiment: str = "all",
    video: bool = False,
    duration: float | None = None,
    n_demonstrations: int = N_DEMONSTRATIONS,
    progress: bool = True,
    bic: bool = True,
    frequency_table: bool = True,
    live=None,
) -> dict:
    """Run the shaking scenario; returns the metrics (also written to ``metrics.json``).

    Args:
        experiment: one of :data:`EXPERIMENTS` or ``all``.
        video: write ``reproduce.mp4`` (the first new bottle pose).
        duration: s of each reproduction (default: the demonstrations' plus 0.5 s); shorter
            runs are for tests.
        n_demonstrations: at least 2 (DTW needs a reference and another).
        bic: also fit the other K of :data:`.learning.BIC_CANDIDATES` (K = 10 is used).
        frequency_table: also measure the shake-frequency limit of GMR over time
            (:func:`.amplitude.amplitude_table`).
        live: an extra ``observer(sim, skill)`` called after every tick of the reproduce runs
            (``tpgmm-wbc run shaking --view``: :class:`tpgmm_wbc.viewer.live.LiveView`); None:
            nothing is called.
    """
    chosen = EXPERIMENTS if experiment == "all" else (experiment,)
    if any(e not in EXPERIMENTS for e in chosen):
        raise InputError("experiment", f"one of {', '.join(EXPERIMENTS)} or all", repr(experiment))
    if int(n_demonstrations) < 2:
        raise InputError("n_demonstrations", "at least 2", repr(n_demonstrations))
    if "null_space" in chosen and "ablation" not in chosen:
        chosen = (*chosen, "ablation")  # its comparison run is the bottle-frame ablation's
    chosen = tuple(e for e in EXPERIMENTS if e in chosen)
    stages = [f"demonstration {i + 1}/{n_demonstrations}" for i in range(n_demonstrations)] + ["learning"]
    stages += list(chosen) + ["figures"]
    with RunOutputs(out_dir) as outputs, Progress(stages, enabled=progress) as bar:
        metrics = _run(outputs, bar, chosen, video, duration, int(n_demonstrations), bic, frequency_table, live)
        outputs.commit(metrics, default=json_value)
    return metrics


def _run(outputs, bar, chosen, video, duration, n_demonstrations, bic, frequency_table, live=None) -> dict:
    out = outputs.folder
    wall = time.perf_counter()
    scene = build_scene()
    robot = scene.robot
    poses = bottle_poses(n_demonstrations, NOMINAL_BOTTLE, seed=0)
    runs = demonstrations(scene, poses, seed=1, progress=bar.at)
    for i, r in enumerate(runs):
        r.recording.save(outputs.path(f"demonstrations/demonstration_{i}.npz"))
    bar.at(n_demonstrations, 0.0)

    aligned = learning.align_runs(robot, runs)
    models, bic_values = learning.learn_models(robot, aligned, bic_candidates=learning.BIC_CANDIDATES if bic else ())
    files = {}
    for name, model in models.items():
        files[name] = outputs.path(f"model/{name}.npz")
        model.save(files[name], robot=robot.name, extra={"scenario": "shaking", "model": name})
    for i, recording in enumerate(learning.aligned_recordings(robot, aligned, runs)):
        recording.save(outputs.path(f"dataset/aligned_{i}.npz"))
    metrics: dict = {
        "scenario": "shaking",
        "robot": "g1 (fixed base)",
        "skill_stack": f"tasks/{SKILL_STACK}.yaml",
        "demonstrations": len(runs),
        "demonstration_rate_hz": float(1.0 / np.diff(runs[0].recording.time).mean()),
        "demonstration_durations_s": [float(r.recording.time[-1]) for r in runs],
        "aligned_duration_s": float(aligned.time[-1]),
        "dtw": {
            "reference": int(aligned.alignment.reference),
            "distances": aligned.alignment.distances.tolist(),
        },
        "shake": {"frequency_hz": aligned.frequency, "amplitude_rad": aligned.amplitude},
        "teacher": [
            {"statuses": r.statuses, "grasp_time_s": r.grasp.time, "grasp_errors": r.grasp.errors} for r in runs
        ],
        "learning": {
            name: {
                "frames": [f.name for f in m.frames],
                "n_components": m.tpgmm.n_components,
                "em_iterations": int(m.tpgmm.fit_result.n_iter),
                "em_converged": bool(m.tpgmm.fit_result.converged),
            }
            for name, m in models.items()
        },
    }
    if bic_values:
        metrics["learning"]["P2"]["bic"] = {str(k): v for k, v in bic_values.items()}
    if frequency_table:
        nominal = ShakeMotion()
        rows = amplitude.amplitude_table(
            FREQUENCIES, (10, 20), duration=nominal.duration, shake_start=nominal.phase_starts["shake"]
        )
        metrics["shake_frequency_limit"] = [
            {
                "frequency_hz": r.frequency,
                "n_components": r.n_components,
                "amplitude_ratio": r.amplitude_ratio,
                "frequency_ratio": r.frequency_ratio,
            }
            for r in rows
        ]
        (out / "shake_frequency_limit.md").write_text(amplitude.format_table(rows) + "\n")
    bar.next()

    new = new_poses(NOMINAL_BOTTLE)
    dt = 0.002

    def stage(experiment: str) -> int:  # the progress bar's stage of an experiment
        return n_demonstrations + 1 + chosen.index(experiment)

    logs, run_files = {}, {}
    for name in chosen:
        here = stage(name)
        if name == "reproduce":
            writer, observer, sim = None, None, None
            if video:
                from ...simulation import SceneRenderer, VideoWriter

                sim = scene.simulator()
                renderer = SceneRenderer(sim, 960, 720, camera=None)
                renderer.look_at(**VIDEO_VIEW)
                writer = VideoWriter(renderer, out / "reproduce.mp4", fps=30)

                def observer(sim, skill, writer=writer):
                    writer(sim)

            result, pose_logs = ex.reproduce_poses(
                scene,
                files["P2"],
                new,
                aligned,
                duration,
                progress=lambda i, f, k=here: bar.at(k, (i + f) / len(new)),
                observer=observer,
                sim=sim,
                live=live,
            )
            metrics["reproduce"] = {"poses": result}
            if writer is not None:
                writer.close()
                metrics["reproduce"]["video"] = outputs.final("reproduce.mp4")
            for i, (log, pose) in enumerate(zip(pose_logs, new)):
                run_files[f"reproduce_{i}"] = run_file(f"reproduce_{i}", log, pose, "P2", dt)
            logs["reproduce"] = pose_logs
        elif name == "ablation":
            result, ablation_logs = ex.ablation(
                scene, files, new, aligned, duration, progress=lambda f, k=here: bar.at(k, f)
            )
            metrics["ablation"] = result
            for model_name, per_pose in ablation_logs.items():
                for i, (log, pose) in enumerate(zip(per_pose, new)):
                    key = f"ablation_{model_name}_{i}"
                    run_files[key] = run_file(key, log, pose, model_name, dt)
            logs["ablation"] = ablation_logs
        else:
            result, series = ex.null_space(
                scene,
                files["null_space"],
                new[0],
                aligned,
                logs["ablation"]["bottle_frame_only"][0],
                duration,
                progress=lambda f, k=here: bar.at(k, f),
            )
            metrics["null_space"] = result
            logs["null_space"] = series
        bar.next()
    metrics["runs"] = write_runs(outputs, run_files)

    paths = []
    joints = models["P2"].joints
    if "reproduce" in logs:
        first = logs["reproduce"][0].arrays()
        local = learning.local_demonstrations(robot, models["P2"], aligned)
        paths += figures.fig_5_4_5_5(out, models["P2"], local, first, new[0], aligned)
        paths.append(figures.fig_5_6(out, models["P2"], local, first, joints, aligned))
        paths.append(figures.fig_5_7(out, models["P2"], first, joints, aligned))
        if "ablation" in logs:
            paths.append(
                figures.fig_ablation(
                    out,
                    {"P2": first, **{k: v[0].arrays() for k, v in logs["ablation"].items()}},
                    joints,
                    aligned,
                )
            )
    if "null_space" in logs:
        paths.append(figures.fig_null_space(out, logs["null_space"], aligned))
    metrics["figures"] = [outputs.final(p) for p in paths]
    bar.next()
    bar.close()
    metrics["wall_time_s"] = time.perf_counter() - wall
    return metrics


def summary(metrics: dict) -> str:
    """The run's main numbers (the issue's acceptance figures); ``metrics.json`` has them all."""
    lines = [
        f"shaking, {metrics['robot']}: {metrics['demonstrations']} demonstrations at "
        f"{metrics['demonstration_rate_hz']:.0f} Hz, DTW-aligned to {metrics['aligned_duration_s']:.1f} s; "
        f"shake {metrics['shake']['frequency_hz']:.2f} Hz, {metrics['shake']['amplitude_rad']:.2f} rad; "
        f"P2 K = {metrics['learning']['P2']['n_components']}"
    ]
    bic = metrics["learning"]["P2"].get("bic")
    if bic:
        lines.append("BIC " + ", ".join(f"K={k}: {v:.4g}" for k, v in bic.items()))
    for i, m in enumerate(metrics.get("reproduce", {}).get("poses", [])):
        dom = m["frame_dominance"]
        lines.append(
            f"reproduce {i} bottle {m['bottle']['center_m'][0]:.2f}, {m['bottle']['center_m'][1]:+.2f} m, "
            f"{m['bottle']['yaw_deg']:+.0f} deg: grasp {100 * m['grasp_position_error_m']:.2f} cm / "
            f"{m['grasp_orientation_error_deg']:.1f} deg (aim < 1 cm, < 5 deg), grasped {m['bottle_grasped']}; "
            f"shoulder amplitude ratio {m['shoulder_amplitude_ratio']:.2f}, frequency ratio "
            f"{m['shoulder_frequency_ratio']:.3f}; bottle frame rules the shoulders "
            f"{100 * dom['reach_grasp'].get('bottle', 0):.0f} % of reach-and-grasp, joint frame "
            f"{100 * dom['shaking'].get('joints', 0):.0f} % of shaking"
        )
    if "ablation" in metrics:
        a = metrics["ablation"]
        lines.append(
            f"ablation: joint frame only grasp {100 * a['joint_frame_only']['grasp_position_error_m']:.1f} cm; "
            f"bottle frame only shoulder amplitude ratio {a['bottle_frame_only']['shoulder_amplitude_ratio']:.2f}"
        )
    if "null_space" in metrics:
        n = metrics["null_space"]
        lines.append(
            f"null space (5.17): elbows {100 * n['null_space']['elbow_error_mean_m']:.1f} cm from their learned "
            f"poses, {100 * n['bottle_frame_only']['elbow_error_mean_m']:.1f} cm without the frame; palms "
            f"{1e3 * n['palm_gap_max_m']:.1f} mm apart between the two runs"
        )
    for row in metrics.get("shake_frequency_limit", []):
        if row["n_components"] == 10:
            lines.append(
                f"  GMR K=10 holds a {row['frequency_hz']:.2f} Hz shake at amplitude ratio {row['amplitude_ratio']:.2f}"
            )
    lines.append(f"wall time {metrics['wall_time_s']:.0f} s")
    return "\n".join(lines)


__all__ = ["EXPERIMENTS", "run", "summary"]
