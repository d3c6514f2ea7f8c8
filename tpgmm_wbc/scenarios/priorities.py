"""Task priorities learned from demonstrations (thesis ch. 6, §6.3): G1 reaches with both
hands for targets that move apart until both cannot be reached, and the learned priority
decides which hand does; the models learned on G1 then drive Talos.

``run(out_dir, experiment="all")``:

1. ``demonstrate``: on a kinematic G1 (fixed base), the stack ``tasks/g1_priorities.yaml``
   with one candidate made dominant by hand (covariance 1e-6 against 1: the strict hierarchy),
   once left first and once right first, both hands tracking references moving apart
   laterally for :data:`DEMO_DURATION` s; recorded: the hands' Jacobians and tracking
   errors (:class:`tpgmm_wbc.skills.priorities.PriorityData`) at 50 Hz;
2. learning: one model per demonstration, each with both candidates (projection (6.9),
   K = 1), saved as model files;
3. ``reproduce``: each model on G1 in MuJoCo physics, from the stack file with its priorities
   skill, for fixed target pairs (reachable together, and not);
4. ``transfer``: the same models and stack on Talos (no new demonstration), targets placed
   the same way relative to its hands.

Targets are placed relative to each robot's hands at home: a lateral offset of
:data:`REACHABLE` m outwards (both reachable) or :data:`UNREACHABLE` m (not both).
"""

from __future__ import annotations

import time as clock
from pathlib import Path

import numpy as np

from ..control.stack import read_stack
from ..errors import InputError
from ..runtime.loop import ControlLoop, KinematicPlant
from ..runtime.stack_file import load_stack
from ..simulation import Simulator
from ..skills.priorities import PriorityData, PriorityModel, PrioritySkill, learn
from .outputs import RunOutputs, json_value
from .plotting import pyplot, save
from .progress import Progress
from .run_files import SAMPLES, TIME, key, write_runs

EXPERIMENTS = ("demonstrate", "reproduce", "transfer")
STACK = "g1_priorities"
HANDS = {"left": "left_tool", "right": "right_tool"}
TASKS = ("left_hand", "right_hand")  # the order of the demonstrations' data
CANDIDATES = ("left_first", "right_first")
ORDERS = ((0, 1), (1, 0))
DOMINANT, OTHER = 1e-6, 1.0  # the teacher's hand-set covariances (m^2): a strict hierarchy
DEMO_DURATION = 6.0  # s
RECORD_EVERY = 10  # ticks (2 ms): 50 Hz
#: Lateral offsets (m) of each hand's target outwards from its home position: reachable by
#: both, and too far for both at once (the shared waist can serve one of them).
REACHABLE, UNREACHABLE = 0.30, 0.44
FORWARD, UP = 0.0, 0.3  # m, the targets also this far forward and up from home
DEMO_START, DEMO_END = 0.0, 0.46  # m, the references' lateral offset at the start and the end
RUN_DURATION = 4.0  # s of each reproduction
SETTLED = 2.5  # s: errors are measured after this (the hands have converged)


def stack_content(robot: str = "g1", model: str | Path | None = None) -> dict:
    """``tasks/g1_priorities.yaml`` as a mapping, for ``robot`` and with ``model`` as the
    priorities skill's model file (None: no skill, the candidates' covariances set by hand)."""
    content = read_stack(STACK)[2]  # the shipped file's content, as a mapping
    content["robot"] = robot
    if model is None:
        content.pop("skills")
    else:
        content["skills"][0]["model"] = str(Path(model).resolve())
    return content


def _targets(home: dict[str, np.ndarray], lateral: float) -> dict[str, np.ndarray]:
    return {
        side: home[side] + np.array([FORWARD, lateral if side == "left" else -lateral, UP])
        for side in ("left", "right")
    }


def _home_hands(stack) -> dict[str, np.ndarray]:
    model = stack.controller.model
    model.update(stack.robot.home)
    return {side: model.frame_position(model.frame(frame)).copy() for side, frame in HANDS.items()}


def demonstrate(order: int) -> PriorityData:
    """A strict hierarchy (candidate ``order`` dominant) on a kinematic G1 tracking references
    that move apart; the hands' stacked Jacobians and tracking errors at 50 Hz."""
    stack = load_stack(stack_content("g1"))
    for j, name in enumerate(CANDIDATES):
        stack.task(name).set_covariance((DOMINANT if j == order else OTHER) * np.eye(6))
    home = _home_hands(stack)
    plant = KinematicPlant(stack)
    loop = ControlLoop(stack, plant)
    loop.start()
    model = loop.model
    frames = [model.frame(HANDS[s]) for s in ("left", "right")]
    times, jacobians, rates = [], [], []
    ticks = int(round(DEMO_DURATION / stack.dt))
    for k in range(ticks):
        s = min(k * stack.dt / DEMO_DURATION, 1.0)
        targets = _targets(home, DEMO_START + (DEMO_END - DEMO_START) * s)
        for side, task in zip(("left", "right"), TASKS):
            stack.task(task).set_target(targets[side])
        if k % RECORD_EVERY == 0:
            model.update(plant.q)
            times.append(k * stack.dt)
            jacobians.append(np.vstack([model.frame_jacobian(f)[:3] for f in frames]))
            rates.append(
                np.concatenate([targets[side] - model.frame_position(f) for side, f in zip(("left", "right"), frames)])
            )
        loop.tick()
    return PriorityData(np.array(times), np.array(jacobians), np.array(rates), (3, 3))


def reproduce(robot: str, model_file: Path, lateral: float, duration: float = RUN_DURATION) -> dict[str, np.ndarray]:
    """The learned priorities on ``robot`` (fixed base) in MuJoCo for fixed targets
    ``lateral`` m outwards; the hands' errors over time (N,), m, and the statuses."""
    stack = load_stack(stack_content(robot, model_file))
    sim = Simulator(stack.robot)
    sim.reset(stack.robot.home)
    home = _home_hands(stack)
    targets = _targets(home, lateral)
    loop = ControlLoop(stack, sim)
    loop.start()  # (sets the tasks' targets to the measured state: the fixed targets after it)
    for side, task in zip(("left", "right"), TASKS):
        stack.task(task).set_target(targets[side])
    rows: dict[str, list] = {"time": [], "left_error": [], "right_error": [], "left_position": [], "right_position": []}
    statuses: dict[str, int] = {}
    for k in range(int(round(duration / stack.dt))):
        report = loop.tick()
        statuses[report.status.value] = statuses.get(report.status.value, 0) + 1
        if k % RECORD_EVERY:
            continue
        rows["time"].append(loop.time)
        for side, frame in HANDS.items():
            position = sim.frame_pose(frame).position
            rows[f"{side}_position"].append(position)
            rows[f"{side}_error"].append(float(np.linalg.norm(position - targets[side])))
    out = {k: np.array(v) for k, v in rows.items()}
    out["statuses"] = statuses
    out["targets"] = targets
    return out


def _errors(run: dict, primary: str) -> dict:
    secondary = "right" if primary == "left" else "left"
    settled = run["time"] >= SETTLED
    return {
        "primary": primary,
        "primary_error_max_m": float(run[f"{primary}_error"][settled].max()),
        "secondary_error_max_m": float(run[f"{secondary}_error"][settled].max()),
        "secondary_error_mean_m": float(run[f"{secondary}_error"][settled].mean()),
    }


def _robot_metrics(robot: str, files: dict[str, Path]) -> tuple[dict, dict]:
    metrics, runs = {}, {}
    for name, primary in (("left_priority", "left"), ("right_priority", "right")):
        reachable = reproduce(robot, files[name], REACHABLE)
        unreachable = reproduce(robot, files[name], UNREACHABLE)
        r, u = _errors(reachable, primary), _errors(unreachable, primary)
        metrics[name] = {
            "primary_error_max_m": max(r["primary_error_max_m"], u["primary_error_max_m"]),
            "secondary_error_reachable_max_m": r["secondary_error_max_m"],
            "secondary_error_unreachable_mean_m": u["secondary_error_mean_m"],
            "reachable": r,
            "unreachable": u,
            "statuses": {"reachable": reachable["statuses"], "unreachable": unreachable["statuses"]},
        }
        runs[f"{robot}_{name}_reachable"] = reachable
        runs[f"{robot}_{name}_unreachable"] = unreachable
    return metrics, runs


RUN_KEYS = {
    "time": {**TIME, "description": "time since the loop's start, s"},
    **{
        f"{side}_{what}": key((SAMPLES, *shape), unit, "world (fixed base)", f"measured {side} hand {what}")
        for side in ("left", "right")
        for what, shape, unit in (("position", (3,), "m"), ("error", (), "m"))
    },
}


def run(out_dir: str | Path = "out/priorities", experiment: str = "all", progress: bool = True) -> dict:
    """Run the scenario; returns the metrics (also ``metrics.json``)."""
    chosen = EXPERIMENTS if experiment == "all" else (experiment,)
    if any(e not in EXPERIMENTS for e in chosen):
        raise InputError("experiment", f"one of {', '.join(EXPERIMENTS)} or all", repr(experiment))
    stages = ["demonstrations", "learning", *[e for e in chosen if e != "demonstrate"], "figures"]
    with RunOutputs(out_dir) as outputs, Progress(stages, enabled=progress) as bar:
        metrics = _run(outputs, bar, chosen)
        outputs.commit(metrics, default=json_value)
    return metrics


def _run(outputs: RunOutputs, bar: Progress, chosen: tuple[str, ...]) -> dict:
    wall = clock.perf_counter()
    demos = {"left_priority": demonstrate(0), "right_priority": demonstrate(1)}
    bar.next()
    files, models = {}, {}
    metrics: dict = {"scenario": "priorities", "robot": "g1 (fixed base)", "learning": {}}
    for name, demo in demos.items():
        model = learn([demo], ORDERS)
        models[name] = model
        files[name] = outputs.path(f"model/{name}.npz")
        model.save(files[name], demo.sizes, {"scenario": "priorities", "candidates": list(CANDIDATES)})
        metrics["learning"][name] = {
            "log_det": dict(zip(CANDIDATES, model.log_determinants().tolist())),
            "ranking": [CANDIDATES[j] for j in model.ranking()],
        }
    bar.next()
    runs: dict = {}
    if "reproduce" in chosen:
        metrics["g1"], g1_runs = _robot_metrics("g1", files)
        runs |= g1_runs
        bar.next()
    if "transfer" in chosen:
        metrics["talos"], talos_runs = _robot_metrics("talos", files)
        runs |= talos_runs
        bar.next()
    metrics["runs"] = write_runs(
        outputs,
        {
            name: (
                {k: np.asarray(run[k], float) for k in RUN_KEYS},
                {
                    "scenario": "priorities",
                    "experiment": name,
                    "keys": RUN_KEYS,
                    "targets": {s: v.tolist() for s, v in run["targets"].items()},
                },
            )
            for name, run in runs.items()
        },
    )
    metrics["figures"] = [outputs.final(p) for p in _figures(outputs.folder, demos, runs)]
    bar.next()
    metrics["wall_time_s"] = clock.perf_counter() - wall
    return metrics


def _figures(out: Path, demos: dict[str, PriorityData], runs: dict) -> list[Path]:
    from ..skills.priorities import project

    plt = pyplot()
    paths = []
    fig, axes = plt.subplots(2, 2, figsize=(10, 6), sharex=True)
    for row, (name, demo) in enumerate(demos.items()):
        for col, projected in enumerate(project(demo, ORDERS)):
            ax = axes[row, col]
            first, second = (TASKS[k].replace("_hand", "") for k in ORDERS[col])
            ax.plot(demo.time, np.linalg.norm(projected[:, :3], axis=1), label=f"{first} (primary)")
            ax.plot(demo.time, np.linalg.norm(projected[:, 3:], axis=1), label=f"{second} (secondary)")
            ax.set_title(f"{name} demonstration seen from {CANDIDATES[col]}", fontsize=9)
            ax.set_ylabel("|projected error|, m")
            ax.legend(fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("t, s")
    paths.append(save(fig, out / "fig_6_5_projected_errors.png"))
    shown = [k for k in runs if k.endswith("_unreachable")]
    if shown:
        fig, axes = plt.subplots(1, len(shown), figsize=(4 * len(shown), 3.2), sharey=True, squeeze=False)
        for ax, name in zip(axes[0], shown):
            run = runs[name]
            ax.plot(run["time"], run["left_error"] * 100, label="left hand")
            ax.plot(run["time"], run["right_error"] * 100, label="right hand")
            ax.set_title(name.replace("_unreachable", "").replace("_", " "), fontsize=9)
            ax.set_xlabel("t, s")
        axes[0][0].set_ylabel("distance to target, cm")
        axes[0][0].legend(fontsize=7)
        paths.append(save(fig, out / "fig_6_6_reaching.png"))
    return paths


def summary(metrics: dict) -> str:
    lines = [f"priorities, {metrics['robot']}: two demonstrations (left first, right first), K = 1"]
    for name, m in metrics["learning"].items():
        lines.append(f"  {name}: log det " + ", ".join(f"{k} {v:.1f}" for k, v in m["log_det"].items()))
    for robot in ("g1", "talos"):
        for name, m in metrics.get(robot, {}).items():
            lines.append(
                f"{robot} {name}: primary {100 * m['primary_error_max_m']:.2f} cm (aim < 1), secondary reachable "
                f"{100 * m['secondary_error_reachable_max_m']:.2f} cm (aim < 1), unreachable mean "
                f"{100 * m['secondary_error_unreachable_mean_m']:.1f} cm"
            )
    lines.append(f"wall time {metrics['wall_time_s']:.0f} s")
    return "\n".join(lines)


__all__ = ["EXPERIMENTS", "PrioritySkill", "PriorityModel", "run", "summary"]
