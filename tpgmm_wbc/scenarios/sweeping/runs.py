"""The sweeping experiments' run files: what each closed-loop run executed, tick by tick.

:func:`experiment_runs` turns an experiment's logs (:attr:`.experiments.ExperimentResult.logs`,
the rows of :class:`.reproduction.RunLog`) into run files of
:mod:`tpgmm_wbc.scenarios.run_files`: ``reproduce``, ``extrapolate`` (one run each) and
``perturb_P1``, ``perturb_P2`` (pushed), ``perturb_P1_unpushed``, ``perturb_P2_unpushed``, and
the same four for ``perturb_impedance``.
:data:`KEYS` documents the arrays. Talos's base is fixed at the world origin, so the base
frame is the world frame; every row is recorded after the tick's physics, from the end of
the settling (skill time 0) on, one sample per control tick.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..run_files import QUATERNION, SAMPLES, TIME, key
from .scene import AREA, AREA_SIZE, BROOM, HAND_FRAMES, HEAD_HEIGHT, ROBOT

BASE = "base (Talos's fixed base, at the world origin)"

#: The arrays of a sweeping run file (the rows of :class:`.reproduction.RunLog`).
KEYS: dict[str, dict] = {
    "time": {**TIME, "description": "skill time of the tick, s from the end of the settling"},
    "q": key((SAMPLES, "n"), "rad", "", "measured joint positions (the robot's joint order)"),
    "q_target": key((SAMPLES, "n"), "rad", "", "joint position targets commanded to the joint controller"),
    "head": key((SAMPLES, 3), "m", BASE, f"measured position of the broom head ({BROOM}_head)"),
    "force": key((SAMPLES, 3), "N", BASE, "push force on the right tool frame (zero outside the push)"),
    "torque": key((SAMPLES, 3), "N m", BASE, "push torque on the right tool frame (zero outside the push)"),
}
for _side, _frame in HAND_FRAMES.items():
    KEYS |= {
        f"{_side}_position": key((SAMPLES, 3), "m", BASE, f"measured position of the {_side} hand ({_frame})"),
        f"{_side}_orientation": key((SAMPLES, 4), QUATERNION, BASE, f"measured orientation of the {_side} hand"),
        f"{_side}_attractor": key((SAMPLES, 3), "m", BASE, f"{_side} hand's attractor (GMR position)"),
        f"{_side}_attractor_orientation": key(
            (SAMPLES, 4), QUATERNION, BASE, f"{_side} hand's attractor orientation (GMR, normalised)"
        ),
        f"{_side}_attractor_covariance": key(
            (SAMPLES, 3, 3), "m^2", BASE, f"{_side} hand's attractor position covariance (GMR)"
        ),
        f"{_side}_velocity": key(
            (SAMPLES, 3), "m/s", BASE, f"{_side} spring-damper's velocity: the position task's feed-forward command"
        ),
    }


def _entry(name: str, array: np.ndarray) -> dict:
    """The documented entry of a row, or a plain one for a row :data:`KEYS` does not know."""
    if name in KEYS:
        return KEYS[name]
    return key((SAMPLES, *array.shape[1:]), "", "", "a row of RunLog not documented in sweeping.runs.KEYS")


def _hand(side: str, frame: str) -> dict[str, str]:
    """A hand's frame and the keys of its recorded rows (the viewer's layers)."""
    return {
        "frame": frame,
        "position": f"{side}_position",
        "orientation": f"{side}_orientation",
        "attractor": f"{side}_attractor",
        "covariance": f"{side}_attractor_covariance",
    }


def _scene(metrics: Mapping) -> dict:
    """The scene elements beyond the robot: the broom (pivot and holding frames, head key)
    and the sweep area (its pose when the experiment reports it; its size), m and rad."""
    area = {"name": AREA, "size": list(AREA_SIZE), **(dict(metrics["area"]) if "area" in metrics else {})}
    broom = {"name": BROOM, "pivot": HAND_FRAMES["right"], "held_by": HAND_FRAMES["left"], "head": "head"}
    return {"broom": {**broom, "head_height": HEAD_HEIGHT}, "area": area}


def experiment_runs(
    experiment: str, logs: Mapping[str, Mapping[str, np.ndarray]], metrics: Mapping, dt: float
) -> dict[str, tuple[dict[str, np.ndarray], dict]]:
    """The run files of one experiment: ``{file name: (arrays, metadata)}``.

    Args:
        experiment: one of :data:`tpgmm_wbc.scenarios.sweeping.EXPERIMENTS`.
        logs: the experiment's logs, ``{model or model_unpushed: rows}``; entries without a
            ``time`` row (the extrapolation's area) go to the metadata of every run.
        metrics: the experiment's metrics (their ``push`` and ``area`` go to the metadata).
        dt: the control tick, s.

    An experiment of one run writes ``<experiment>``, otherwise ``<experiment>_<log name>``.
    """
    runs = {name: log for name, log in logs.items() if "time" in log}
    extra = {
        name: {k: np.asarray(v).tolist() for k, v in value.items()} for name, value in logs.items() if name not in runs
    }
    out = {}
    for name, log in runs.items():
        file_name = experiment if len(runs) == 1 else f"{experiment}_{name}"
        pushed = "push" in metrics and not name.endswith("_unpushed")
        arrays = {k: np.asarray(v, dtype=float) for k, v in log.items()}
        metadata = {
            "scenario": "sweeping",
            "experiment": file_name,
            "robot": ROBOT,
            "base": "fixed",
            "dt_s": dt,
            "model": name.removesuffix("_unpushed"),
            # what a viewer needs to rebuild the run (tpgmm-wbc view, docs/viewer.md)
            "skill_model": f"model_{name.removesuffix('_unpushed')}.npz",
            "hands": {side: _hand(side, frame) for side, frame in HAND_FRAMES.items()},
            "scene": _scene(metrics),
            # how the robot executed the skill (reproduction.EXECUTIONS)
            "execution": metrics.get("execution", "tracking"),
            "push": dict(metrics["push"]) if pushed else None,
            **({"area": metrics["area"]} if "area" in metrics else {}),
            **extra,
            "keys": {k: _entry(k, a) for k, a in arrays.items()},
        }
        out[file_name] = (arrays, metadata)
    return out
