"""Bimanual sweeping (thesis ch. 4): demonstrations, learning and the three experiments.

``run(out_dir, experiment="all")`` does everything end to end on Talos in MuJoCo:

1. the scene (:mod:`.scene`) and 4 scripted demonstrations of 8 s at 100 Hz, each for its
   own area pose (:mod:`.teacher`), saved as recordings and as a learning dataset;
2. learning (:mod:`.learning`): the 15-D TP-GMM with P = 2 (other hand, area) and the
   comparison model with P = 1 (area), K = 10, with the BIC of other K reported;
3. the experiments (:mod:`.experiments`): ``reproduce``, ``perturb`` (stiff tracking),
   ``perturb_impedance`` (the thesis's impedance loop), ``extrapolate``;
4. ``metrics.json``, the figures (:mod:`.figures`), the executed time series of every run
   (``runs/<experiment>.npz``, :mod:`.runs`) and, on request, an MP4 of each experiment or
   an interactive viewer.

The files are staged and replace the output folder as a whole once the run is complete
(:mod:`tpgmm_wbc.scenarios.outputs`); progress is shown on a terminal only.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from pathlib import Path

from ...learning.storage import save_dataset, save_model
from ..observers import both
from ..outputs import RunOutputs, json_value
from ..progress import Progress
from ..run_files import write_runs
from . import experiments as ex
from . import learning
from .overlay import HandOverlay
from .reproduction import Push
from .runs import experiment_runs
from .scene import NOMINAL_AREA, build_scene
from .teacher import demonstration_areas, demonstrations

#: ``perturb`` pushes the robot executing the skill on its stiff joint layer (the QP tracks the
#: spring–dampers' own state); ``perturb_impedance`` is the same push with the thesis's
#: impedance loop (the spring–dampers act on the measured hands, reproduction.EXECUTIONS).
EXPERIMENTS = ("reproduce", "perturb", "perturb_impedance", "extrapolate")
N_DEMONSTRATIONS = 4
BIC_CANDIDATES = (6, 8, 10, 12, 14)
# The videos' free camera: in front of the robot, to its left, framing the robot and both
# the demonstrated and the extrapolated area (m, degrees).
VIDEO_VIEW = {"lookat": (0.5, 0.2, 0.6), "distance": 3.6, "azimuth": 160.0, "elevation": -22.0}
# The reproduction's close-up of both hands, where the learned precision (the attractors'
# covariance ellipsoids, about a centimetre across) can be seen.
HANDS_VIEW = {"lookat": (0.45, -0.1, 0.88), "distance": 0.8, "azimuth": 130.0, "elevation": -10.0}


def run(
    out_dir: str | Path = "out/sweeping",
    experiment: str = "all",
    video: bool = False,
    viewer: bool = False,
    duration: float | None = None,
    n_demonstrations: int = N_DEMONSTRATIONS,
    progress: bool = True,
    bic: bool = True,
    live: Callable | None = None,
) -> dict:
    """Run the sweeping scenario; returns the metrics (also written to ``metrics.json``).

    Args:
        experiment: one of :data:`EXPERIMENTS` or ``all``.
        video: write ``<experiment>.mp4`` for reproduce and extrapolate.
        viewer: open MuJoCo's interactive viewer on the reproduction (needs a display).
        duration: s of each reproduction (default: the demonstrations' 8 s); shorter runs
            are for tests.
        progress: a progress bar on stderr if it is a terminal (never in a log).
        bic: also fit the other K of :data:`BIC_CANDIDATES` and report their BIC (K = 10 is used).
        live: an extra ``observer(sim, skill)`` called after every tick of the reproduce,
            extrapolate and perturb runs (each model's pushed and unpushed runs; ``tpgmm-wbc
            run sweeping --view``: the browser viewer,
            :class:`tpgmm_wbc.viewer.live.LiveView`); None: nothing is called.

    The files (``metrics.json`` last, listing them all in ``files``) replace ``out_dir`` once
    the run is complete; a failure or an interrupt leaves ``out_dir`` as it was.
    """
    chosen = EXPERIMENTS if experiment == "all" else (experiment,)
    if any(e not in EXPERIMENTS for e in chosen):
        from ...errors import InputError

        raise InputError("experiment", f"one of {', '.join(EXPERIMENTS)} or all", repr(experiment))
    stages = (
        [f"demonstration {i + 1}/{n_demonstrations}" for i in range(n_demonstrations)] + ["learning"] + list(chosen)
    )
    with RunOutputs(out_dir) as outputs, Progress(stages, enabled=progress) as bar:
        metrics = _run(outputs, bar, chosen, video, viewer, duration, n_demonstrations, bic, live)
        outputs.commit(metrics, default=json_value)
    return metrics


def _run(
    outputs: RunOutputs,
    bar: Progress,
    chosen: tuple[str, ...],
    video: bool,
    viewer: bool,
    duration: float | None,
    n_demonstrations: int,
    bic: bool,
    live: Callable | None = None,
) -> dict:
    """The scenario, writing into the staging folder ``outputs.folder``; returns the metrics."""
    out = outputs.folder
    wall = time.perf_counter()

    scene = build_scene()
    runs = demonstrations(scene, demonstration_areas(n_demonstrations, NOMINAL_AREA), seed=1, progress=bar.at)
    recordings = [r.recording for r in runs]
    for i, recording in enumerate(recordings):
        recording.save(outputs.path(f"demonstrations/demonstration_{i}.npz"))
    bar.at(n_demonstrations, 0.0)

    candidates = BIC_CANDIDATES if bic else ()
    skills = {
        "P2": learning.learn(recordings, learning.N_COMPONENTS, with_other_hand=True, candidates=candidates),
        "P1": learning.learn(recordings, learning.N_COMPONENTS, with_other_hand=False),
    }
    metrics: dict = {
        "scenario": "sweeping",
        "robot": "talos (fixed base)",
        "demonstrations": len(recordings),
        "demonstration_rate_hz": recordings[0].rate,
        "demonstration_duration_s": float(recordings[0].time[-1]),
        "teacher": {f"demonstration_{i}": {"statuses": r.statuses} for i, r in enumerate(runs)},
        "learning": {},
    }
    for name, skill in skills.items():
        save_dataset(out / f"dataset_{name}.npz", skill.dataset)
        save_model(
            out / f"model_{name}.npz",
            skill.model,
            metadata={"skill": "sweeping", "frames": skill.dataset.metadata["frames"]},
        )
        metrics["learning"][name] = {
            "n_components": skill.model.n_components,
            "components_with_weight": int((skill.model.priors > 1e-6).sum()),
            "largest_prior": float(skill.model.priors.max()),
            "em_iterations": int(skill.model.fit_result.n_iter),
            "em_converged": bool(skill.model.fit_result.converged),
            "bic": skill.bic,
        }
    bar.next()

    sim, stack = scene.simulator(), scene.stack()
    logs = {}
    ideal = None  # the skill-alone push analyses, shared by the two push experiments
    for name in chosen:
        writer = None
        hands = HandOverlay()
        if video and name in ("reproduce", "extrapolate"):
            from ...simulation import SceneRenderer, VideoWriter

            renderer = SceneRenderer(sim, 960, 720, camera=None)
            renderer.look_at(**(HANDS_VIEW if name == "reproduce" else VIDEO_VIEW))
            hands = HandOverlay(fade=sim.model)
            renderer.overlays.append(hands)
            writer = VideoWriter(renderer, out / f"{name}.mp4", fps=30)
        observer = _viewer_observer(sim, hands) if viewer and name == "reproduce" else _video_observer(writer, hands)
        observer = both(observer, live)
        if name == "reproduce":
            result = ex.reproduce(
                scene,
                skills["P2"],
                recordings,
                duration=duration,
                stack=stack,
                sim=sim,
                progress=bar,
                observer=observer,
            )
        elif name in ("perturb", "perturb_impedance"):
            push = Push()
            if duration is not None:
                push = Push(start=min(push.start, 0.3 * duration), duration=min(push.duration, 0.3 * duration))
            result = ex.perturb(
                scene,
                skills,
                recordings,
                push=push,
                duration=duration,
                stack=stack,
                sim=sim,
                progress=bar,
                execution="impedance" if name == "perturb_impedance" else "tracking",
                ideal=ideal,
                observer=live,
            )
            ideal = {key: result.metrics[key] for key in ("ideal_tracking", "ideal_impedance")}
        else:
            result = ex.extrapolate(
                scene,
                skills["P2"],
                recordings,
                NOMINAL_AREA,
                duration=duration,
                stack=stack,
                sim=sim,
                progress=bar,
                observer=observer,
            )
        if writer is not None:
            writer.close()
            result.metrics["video"] = outputs.final(f"{name}.mp4")
        metrics[name] = result.metrics
        logs[name] = result.logs
        metrics.setdefault("runs", {}).update(
            write_runs(outputs, experiment_runs(name, result.logs, result.metrics, stack.dt))
        )
        bar.next()
    bar.close()

    from . import figures

    metrics["figures"] = [outputs.final(p) for p in figures.save_all(out, recordings, logs, metrics)]
    metrics["wall_time_s"] = time.perf_counter() - wall
    simulated = sum(
        len(log["time"]) for exp in logs.values() for log in exp.values() if isinstance(log, dict) and "time" in log
    )
    metrics["simulated_control_s"] = simulated * stack.dt
    metrics["control_tick_ms"] = 1e3 * stack.dt
    return metrics


def _video_observer(writer, hands: HandOverlay) -> Callable | None:
    """``observer(sim, skill)`` for a reproduction: hands the skill to the overlay, then
    lets the video writer grab its frame; None without a writer."""
    if writer is None:
        return None

    def observe(sim, skill) -> None:
        hands.skill = skill
        writer(sim)

    return observe


def _viewer_observer(sim, hands: HandOverlay) -> Callable | None:
    """A passive MuJoCo viewer synced after every tick, drawing ``hands`` (the skill's
    attractors and covariances) into its user scene; or None (with a message) without a display."""
    import os

    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        print("\n--viewer: no display here (DISPLAY unset); running without the viewer", file=sys.stderr)
        return None
    import mujoco.viewer

    handle = mujoco.viewer.launch_passive(sim.model, sim.data)

    def observe(_sim, skill) -> None:
        if not handle.is_running():
            return
        hands.skill = skill
        with handle.lock():
            handle.user_scn.ngeom = 0
            hands(handle.user_scn)
        handle.sync()

    return observe


_STAGE_NAMES = {
    "kinematics": "kinematics",
    "task_parameters": "task parameters",
    "tpgmm": "TP-GMM",
    "spring_dampers": "spring-dampers",
    "qp_build": "QP build",
    "qp_solve": "QP solve",
    "command": "command",
    "physics": "physics",
    "total": "total",
}


def _perturb_lines(experiment: str, m: dict) -> list[str]:
    """The summary of one push experiment: the physical ratios, recovery, the ideal ones."""
    lines = []
    r = m.get("P2_over_P1", {})
    if r:
        lines.append(
            f"{experiment:<12} ({m['execution']}) P2/P1 relative angle {r['relative_angle_error_mean']:.2f}, "
            f"relative position {r['relative_position_error_mean']:.2f} (left hand's frame) / "
            f"{r['relative_position_error_base_frame_mean']:.2f} (base frame); recovery P1 "
            f"{m['P1']['recovery_time_s']:.2f} s, P2 {m['P2']['recovery_time_s']:.2f} s; right hand pushed "
            f"{100 * m['P2']['right_hand_displacement_max_m']:.1f} cm at most"
        )
    for key, words in (("ideal_tracking", "ideal tracking (shifted hand)"), ("ideal_impedance", "ideal impedance")):
        ideal = m.get(key, {}).get("P2_over_P1", {})
        if ideal:
            lines.append(
                f"             {words}: P2/P1 relative angle {ideal['relative_angle_error_mean']:.2f}, "
                f"relative position {ideal['relative_position_error_mean']:.2f}; recovery P2 "
                f"{m[key]['P2']['recovery_time_s']:.2f} s"
            )
    if "impedance" in m:
        ratios = ", ".join(
            f"{side} {min(h['damping_ratio']):.2f}-{max(h['damping_ratio']):.2f} "
            f"({min(h['apparent_mass_kg']):.1f}-{max(h['apparent_mass_kg']):.1f} kg)"
            for side, h in m["impedance"].items()
        )
        lines.append(f"             the thesis's gains on the arms' apparent mass: damping ratio {ratios}")
    if "coupling" in m:
        c = m["coupling"]
        lz, rz = c["left_follows_right"]["rotation"][2], c["right_follows_left"]["rotation"][2]
        pred = c["predicted_steady_state_P2_over_P1"]
        lines.append(
            "             coupling: left attractor follows the right hand "
            f"{c['left_follows_right']['position'][1]:.2f} along y, {lz:.2f} about z; right follows left "
            f"{c['right_follows_left']['position'][1]:.2f}, {rz:.2f}; "
            f"steady state predicts P2/P1 angle {pred['relative_angle_error']:.2f}, "
            f"position {pred['relative_position_error']:.2f}"
        )
    return lines


def summary(metrics: dict) -> str:
    """A few lines of the run's main numbers (the issue's acceptance figures) for the
    terminal; ``metrics.json`` has them all."""
    lines = [
        f"sweeping, {metrics['robot']}: {metrics['demonstrations']} demonstrations; "
        + "; ".join(
            f"{name} K = {m['n_components']} ({m['components_with_weight']} with weight, "
            f"EM {m['em_iterations']} iterations)"
            for name, m in metrics["learning"].items()
        )
    ]
    if "reproduce" in metrics:
        m = metrics["reproduce"]
        hands = ", ".join(
            f"{side} {100 * t['position_rmse_m']:.2f} cm / {t['orientation_rmse_deg']:.1f} deg"
            for side, t in m["tracking"].items()
        )
        ok, total = m["statuses"].get("ok", 0), sum(m["statuses"].values())
        lines.append(
            f"reproduce    RMSE {hands} (aim < 2 cm, < 5 deg); {ok}/{total} ticks ok; "
            f"{m['joint_limits']['measured_beyond_limit_ticks']} ticks beyond a joint limit"
        )
        share = m["smoothness"]["high_frequency_share"]
        lines.append(
            f"             hand motion above {m['smoothness']['cutoff_hz']} Hz: left {100 * share['left']:.2f} %, "
            f"right {100 * share['right']:.2f} % of the variance (aim <= 0.5 %)"
        )
    for experiment in ("perturb", "perturb_impedance"):
        if experiment in metrics:
            lines += _perturb_lines(experiment, metrics[experiment])
    if "extrapolate" in metrics:
        m = metrics["extrapolate"]
        yaw = ", ".join(f"{side} {v:+.3f}" for side, v in m["yaw_offset_rad"].items())
        lines.append(
            f"extrapolate  yaw offsets {yaw} rad (area turned {m['turn_about_torso_axis_deg']:.0f} deg); "
            f"broom head {100 * m['head_to_sweep_point_min_m']:.1f} cm from the sweep point"
        )
    timing = next(
        (metrics[e]["tick_time_ms"] for e in ("reproduce", "extrapolate") if metrics.get(e, {}).get("tick_time_ms")),
        None,
    )
    if timing:
        stages = "  ".join(f"{_STAGE_NAMES.get(k, k)} {v:.2f}" for k, v in timing.items())
        lines.append(f"per tick, median ms (tick {metrics['control_tick_ms']:.2f}): {stages}")
    lines.append(
        f"wall time {metrics['wall_time_s']:.0f} s for {metrics['simulated_control_s']:.0f} s of closed-loop control "
        f"({metrics['simulated_control_s'] / metrics['wall_time_s']:.2f} x real time; the demonstrations and the "
        "learning are in the wall time, not in the control time)"
    )
    return "\n".join(lines)


__all__ = ["EXPERIMENTS", "run", "summary"]
