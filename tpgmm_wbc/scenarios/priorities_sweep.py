"""The priorities scenario (thesis ch. 6) as a sweep: the hands' targets, which priority was
demonstrated, and where the learned priority holds.

A :class:`~tpgmm_wbc.scenarios.sweepable.ScenarioSweep` (``tpgmm-wbc sweep``,
``docs/sweeps.md``). Learning is the scenario's: one strict-hierarchy demonstration on a
kinematic G1 (:func:`.priorities.demonstrate`, left hand first or right hand first) and its
model (:func:`tpgmm_wbc.skills.priorities.learn`). A cell is one reproduction
(:func:`.priorities.reproduce`) with both hands' targets ``lateral_m`` outwards,
``forward_m`` forward and ``up_m`` up from their home positions:

* ``reproduce``: G1 on a fixed base; ``floating``: G1 standing on its feet; ``transfer``:
  Talos on a fixed base with G1's model (no new demonstration).

The errors are measured from ``settled_s`` on (the scenario's 5 s: the hands have converged).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..skills.priorities import learn as learn_priorities
from . import priorities as pr
from .sweepable import Metric, Parameter, at, defaults_of, learning_values

SCENARIO = "priorities"
#: experiment -> (robot, base) of its reproduction.
RUNS = {"reproduce": ("g1", "fixed"), "floating": ("g1", "floating"), "transfer": ("talos", "fixed")}
EXPERIMENTS = tuple(RUNS)

PARAMETERS = (
    Parameter(
        "lateral_m",
        "m",
        pr.UNREACHABLE,
        0.0,
        0.8,
        False,
        f"each hand's target outwards from its home (the scenario's: {pr.REACHABLE} reachable by both, "
        f"{pr.UNREACHABLE} not)",
    ),
    Parameter("forward_m", "m", pr.FORWARD, -0.3, 0.5, False, "and forward"),
    Parameter("up_m", "m", pr.UP, -0.3, 0.6, False, "and up"),
    Parameter("duration_s", "s", pr.RUN_DURATION, 0.1, 30.0, False, "the reproduction's length"),
    Parameter("settled_s", "s", pr.SETTLED, 0.0, 30.0, False, "the errors are measured from then on"),
    Parameter(
        "right_first",
        "",
        0,
        0,
        1,
        True,
        "the demonstrated priority: 0 the left hand first, 1 the right hand first",
        integer=True,
    ),
    Parameter(
        "demonstration_s",
        "s",
        pr.DEMO_RAMP + pr.DEMO_HOLD,
        0.5,
        30.0,
        True,
        "length of the demonstration (its references move out over 10 s; shorter ones for quick sweeps)",
    ),
)
LEARNING = tuple(p.name for p in PARAMETERS if p.learning)

_METRICS = (
    Metric(
        "primary_error_max_m",
        "m",
        "the demonstrated first hand's largest distance to its target once settled",
        at("primary_error_max_m"),
    ),
    Metric(
        "secondary_error_max_m",
        "m",
        "the other hand's largest distance to its target once settled",
        at("secondary_error_max_m"),
    ),
    Metric("secondary_error_mean_m", "m", "and its mean", at("secondary_error_mean_m")),
    Metric(
        "joint_speed_max_rad_s", "rad/s", "the largest measured joint speed once settled", at("joint_speed_max_rad_s")
    ),
    Metric(
        "foot_drift_max_m",
        "m",
        "the feet's largest distance from where they started (0 on a fixed base)",
        at("foot_drift_max_m"),
    ),
    Metric("fell", "", "1 if the base dropped below half its home height", at("fell")),
    Metric("qp_not_ok_ticks", "", "control ticks whose QP status was not ok", at("qp_not_ok_ticks")),
)
METRICS = {name: _METRICS for name in EXPERIMENTS}


def defaults() -> dict[str, int | float]:
    """Every parameter at its default."""
    return defaults_of(PARAMETERS)


def learning_key(params: Mapping[str, float]) -> tuple:
    return tuple(learning_values(PARAMETERS, params).values())


def learn(params: Mapping[str, float], folder: Path) -> Path:
    """The demonstration of ``right_first``'s priority and its model, saved as ``model.npz``."""
    order = int(params["right_first"])
    demo = pr.demonstrate(order, duration=float(params["demonstration_s"]))
    model = learn_priorities([demo], pr.ORDERS)
    extra = {"scenario": SCENARIO, "candidates": list(pr.CANDIDATES), "demonstrated": pr.CANDIDATES[order]}
    return model.save(Path(folder) / "model.npz", demo.sizes, extra)


def run_cell(params: Mapping[str, float], model_path: Path, folder: Path, experiment: str = "reproduce") -> dict:
    """One reproduction of ``experiment`` with ``params``; the metrics and, under ``details``,
    the targets, the tick statuses and the errors' time window."""
    if experiment not in RUNS:
        raise InputError("experiment", f"one of {', '.join(EXPERIMENTS)}", repr(experiment))
    robot, base = RUNS[experiment]
    duration, settled = float(params["duration_s"]), float(params["settled_s"])
    if settled >= duration:
        raise InputError("settled_s", f"less than duration_s = {duration} s", repr(settled))
    run = pr.reproduce(
        robot,
        Path(model_path),
        float(params["lateral_m"]),
        duration=duration,
        base=base,
        forward=float(params["forward_m"]),
        up=float(params["up_m"]),
    )
    primary = "right" if int(params["right_first"]) else "left"
    secondary = "left" if primary == "right" else "right"
    window = run["time"] >= settled
    values = {
        "primary_error_max_m": float(run[f"{primary}_error"][window].max()),
        "secondary_error_max_m": float(run[f"{secondary}_error"][window].max()),
        "secondary_error_mean_m": float(run[f"{secondary}_error"][window].mean()),
        "joint_speed_max_rad_s": float(run["joint_speed"][window].max()),
        "foot_drift_max_m": float(run["foot_drift"].max()),
        "fell": float(bool(run["fell"])),
        "qp_not_ok_ticks": float(sum(n for status, n in run["statuses"].items() if status != "ok")),
    }
    details = {
        "robot": robot,
        "base": base,
        "primary": primary,
        "statuses": run["statuses"],
        "targets": {side: np.asarray(t).tolist() for side, t in run["targets"].items()},
        "window_s": [settled, duration],
    }
    return {"metrics": {m.name: m.read(values) for m in METRICS[experiment]}, "details": details}


__all__ = [
    "EXPERIMENTS",
    "LEARNING",
    "METRICS",
    "PARAMETERS",
    "SCENARIO",
    "defaults",
    "learn",
    "learning_key",
    "run_cell",
]
