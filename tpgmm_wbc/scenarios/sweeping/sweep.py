"""The sweeping scenario as a sweep: its parameters, its metrics, learning and one cell.

A :class:`~tpgmm_wbc.scenarios.sweepable.ScenarioSweep` (``tpgmm-wbc sweep``,
:mod:`tpgmm_wbc.sweeps`; ``docs/sweeps.md``). Learning (:func:`learn`) is the scenario's
own: the scripted demonstrations (:func:`.teacher.demonstrations` for the areas of
:func:`.teacher.demonstration_areas`) and the P = 2 TP-GMM (:func:`.learning.learn`); a cell
(:func:`run_cell`) is one of the scenario's experiments with the cell's values:

* ``extrapolate``: :func:`.experiments.extrapolate` of the nominal area turned by
  ``turn_deg`` about the torso axis (the default -45 deg is the scenario's own
  extrapolation), then shifted by ``(shift_x_m, shift_y_m)`` along the base's axes
  (:func:`area`);
* ``perturb`` / ``perturb_impedance``: :func:`.experiments.perturb` of the P = 2 model with
  the cell's :class:`.reproduction.Push` (stiff tracking / the thesis's impedance loop).

``seed`` seeds everything random in the learning: the demonstrations' area poses
(``seed``), their motion variations (``seed + 1``) and EM's initialisation (``seed``); the
default 0 is the scenario's run (``tpgmm-wbc run sweeping``).

Each worker process keeps the compiled scene and the last models it loaded, so that only
the first cell of a process pays for them.
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import lru_cache
from pathlib import Path

import numpy as np

from ...errors import InputError
from ...learning.storage import read_model, save_model
from ...skills.bimanual.recording import BimanualRecording
from ..sweepable import Metric, Parameter, at, defaults_of, learning_values
from . import experiments as ex
from . import learning
from .motion import AreaPose, SweepMotion
from .reproduction import Push
from .scene import NOMINAL_AREA, TORSO_AXIS, SweepScene, build_scene
from .teacher import demonstration_areas, demonstrations

SCENARIO = "sweeping"
EXPERIMENTS = ("extrapolate", "perturb", "perturb_impedance")
_PUSHED = ("perturb", "perturb_impedance")
_DEFAULT_PUSH = Push()

PARAMETERS = (
    # The area (extrapolate).
    Parameter(
        "turn_deg",
        "deg",
        float(np.rad2deg(ex.EXTRAPOLATION_TURN)),
        -180.0,
        180.0,
        False,
        "the nominal area turned about the torso axis (negative: clockwise seen from above)",
        experiments=("extrapolate",),
    ),
    Parameter(
        "shift_x_m",
        "m",
        0.0,
        -1.0,
        1.0,
        False,
        "then the area shifted along the base's x",
        experiments=("extrapolate",),
    ),
    Parameter(
        "shift_y_m",
        "m",
        0.0,
        -1.0,
        1.0,
        False,
        "and along the base's y",
        experiments=("extrapolate",),
    ),
    # The push on the right hand (perturb, perturb_impedance), world axes, skill time.
    *(
        Parameter(
            f"push_force_{axis}_N",
            "N",
            _DEFAULT_PUSH.force[i],
            -200.0,
            200.0,
            False,
            f"the push's force along {axis}",
            experiments=_PUSHED,
        )
        for i, axis in enumerate("xyz")
    ),
    *(
        Parameter(
            f"push_torque_{axis}_Nm",
            "N m",
            _DEFAULT_PUSH.torque[i],
            -20.0,
            20.0,
            False,
            f"the push's torque about {axis}",
            experiments=_PUSHED,
        )
        for i, axis in enumerate("xyz")
    ),
    Parameter("push_start_s", "s", _DEFAULT_PUSH.start, 0.0, 30.0, False, "when the push starts", experiments=_PUSHED),
    Parameter(
        "push_duration_s", "s", _DEFAULT_PUSH.duration, 0.01, 30.0, False, "how long it lasts", experiments=_PUSHED
    ),
    # Every experiment.
    Parameter("duration_s", "s", 8.0, 0.1, 30.0, False, "skill time of the reproduction (the demonstrations last 8 s)"),
    # The learning.
    Parameter("n_components", "", learning.N_COMPONENTS, 1, 40, True, "K, the TP-GMM's components", integer=True),
    Parameter(
        "regulariser_m2",
        "m^2",
        learning.REGULARISATION,
        1e-9,
        1e-2,
        True,
        "EM's regulariser (learning.REGULARISATION)",
    ),
    Parameter("n_demonstrations", "", 4, 1, 20, True, "scripted demonstrations, each for its own area", integer=True),
    Parameter(
        "seed", "", 0, 0, 2**31 - 1, True, "the demonstrations' areas and variations, EM's initialisation", integer=True
    ),
    Parameter(
        "demonstration_s",
        "s",
        SweepMotion().duration,
        2.0,
        30.0,
        True,
        "length of each demonstration (the scripted motion's duration; shorter ones for quick sweeps)",
    ),
)

LEARNING = tuple(p.name for p in PARAMETERS if p.learning)


def _hands_mean(key: str):
    """The mean over both hands of ``area_frame_match[side][key]``."""

    def read(m: Mapping) -> float:
        return float(np.mean([m["area_frame_match"][side][key] for side in ("left", "right")]))

    return read


def _not_ok(m: Mapping) -> float:
    return float(sum(n for status, n in m["statuses"].items() if status != "ok"))


_PUSH_METRICS = (
    Metric(
        "relative_position_error_m",
        "m",
        "the hands' relative position error against the unpushed run, mean during the push "
        "(P2.relative_position_error_mean_m)",
        at("P2", "relative_position_error_mean_m"),
    ),
    Metric(
        "relative_angle_error_deg",
        "deg",
        "the same for the relative orientation (P2.relative_angle_error_mean_deg)",
        at("P2", "relative_angle_error_mean_deg"),
    ),
    Metric(
        "right_hand_displacement_m",
        "m",
        "the right hand's largest displacement from the unpushed run during the push "
        "(P2.right_hand_displacement_max_m)",
        at("P2", "right_hand_displacement_max_m"),
    ),
    Metric(
        "recovery_time_s",
        "s",
        "after the release, until both hands stay within 1 cm of the unpushed run (P2.recovery_time_s)",
        at("P2", "recovery_time_s"),
    ),
)

METRICS: dict[str, tuple[Metric, ...]] = {
    "extrapolate": (
        Metric(
            "area_position_rmse_m",
            "m",
            "the hands' positions in the area frame against the demonstrations' (time-aligned RMSE, mean over "
            "the demonstrations and the hands; area_frame_match)",
            _hands_mean("position_rmse_m_mean_over_demos"),
        ),
        Metric(
            "area_orientation_rmse_deg",
            "deg",
            "the same for the orientations (area_frame_match)",
            _hands_mean("orientation_rmse_deg_mean_over_demos"),
        ),
        Metric(
            "head_to_sweep_point_m",
            "m",
            "the broom head's closest horizontal distance to the area's sweep point (head_to_sweep_point_min_m)",
            at("head_to_sweep_point_min_m"),
        ),
        Metric(
            "joint_margin_min_rad",
            "rad",
            "the measured joints' smallest margin to a limit (joint_limits.measured_margin_min_rad)",
            at("joint_limits", "measured_margin_min_rad"),
        ),
        Metric("qp_not_ok_ticks", "", "control ticks whose QP status was not ok (statuses)", _not_ok),
    ),
    "perturb": _PUSH_METRICS,
    "perturb_impedance": _PUSH_METRICS,
}


def defaults() -> dict[str, int | float]:
    """Every parameter at its default."""
    return defaults_of(PARAMETERS)


def learning_key(params: Mapping[str, float]) -> tuple:
    """The learning parameters' values, in :data:`LEARNING`'s order."""
    return tuple(learning_values(PARAMETERS, params).values())


@lru_cache(maxsize=2)
def _scene(demonstration_s: float) -> SweepScene:
    """The compiled scene of demonstrations of ``demonstration_s`` s (kept per process)."""
    return build_scene(SweepMotion(duration=demonstration_s))


def learn(params: Mapping[str, float], folder: Path) -> Path:
    """The demonstrations and the P = 2 model of ``params``'s learning parameters, saved in
    ``folder`` (``demonstration_<i>.npz``, then ``model.npz``, atomic and versioned); returns
    the model file."""
    folder = Path(folder)
    seed = int(params["seed"])
    scene = _scene(float(params["demonstration_s"]))
    areas = demonstration_areas(int(params["n_demonstrations"]), NOMINAL_AREA, seed=seed)
    recordings = [run.recording for run in demonstrations(scene, areas, seed=seed + 1)]
    skill = learning.learn(
        recordings, int(params["n_components"]), with_other_hand=True, seed=seed, reg=float(params["regulariser_m2"])
    )
    names = []
    for i, recording in enumerate(recordings):
        names.append(f"demonstration_{i}.npz")
        recording.save(folder / names[-1])
    return save_model(
        folder / "model.npz",
        skill.model,
        metadata={
            "skill": "sweeping",
            "frames": skill.dataset.metadata["frames"],
            "learning": learning_values(PARAMETERS, params),
            "demonstrations": names,
            "em_converged": bool(skill.model.fit_result.converged),
        },
    )


def shifted_base(params: Mapping[str, float]) -> AreaPose:
    """The area that :func:`.experiments.extrapolate` turns by ``turn_deg`` into the nominal
    area turned, then shifted by ``(shift_x_m, shift_y_m)`` along the base's axes: the nominal
    area shifted by the shift turned back."""
    turn = float(np.deg2rad(params["turn_deg"]))
    c, s = np.cos(-turn), np.sin(-turn)
    dx, dy = float(params["shift_x_m"]), float(params["shift_y_m"])
    x, y = NOMINAL_AREA.center
    return AreaPose((x + c * dx - s * dy, y + s * dx + c * dy), NOMINAL_AREA.yaw)


def area(params: Mapping[str, float]) -> AreaPose:
    """The area of an ``extrapolate`` cell: the nominal one turned by ``turn_deg`` about the
    torso axis, then shifted by ``(shift_x_m, shift_y_m)`` along the base's x and y."""
    return shifted_base(params).rotated_about(TORSO_AXIS, float(np.deg2rad(params["turn_deg"])))


@lru_cache(maxsize=4)
def _learned(model_path: str, stamp: int) -> tuple[learning.LearnedSkill, list[BimanualRecording]]:
    """The model of ``model_path`` and its demonstrations (kept per process; ``stamp``: the
    file's modification time, so that a relearned file is read again)."""
    model, metadata = read_model(model_path)
    folder = Path(model_path).parent
    recordings = [BimanualRecording.load(folder / name) for name in metadata["demonstrations"]]
    return learning.LearnedSkill(model, learning.dataset(recordings), 2, {}), recordings


def run_cell(params: Mapping[str, float], model_path: Path, folder: Path, experiment: str = "extrapolate") -> dict:
    """One reproduction of ``experiment`` with ``params``; returns :data:`METRICS`'s values
    and, under ``details``, the experiment's own metrics (less its tick timings).

    Raises:
        UnreachableStartError: the area's start pose is out of the robot's reach; anything
            else the experiment raises (the sweep records it as the cell's error).
    """
    model_path = Path(model_path)
    skill, recordings = _learned(str(model_path.resolve()), model_path.stat().st_mtime_ns)
    scene = _scene(float(params["demonstration_s"]))
    duration = float(params["duration_s"])
    if experiment == "extrapolate":
        turn = float(np.deg2rad(params["turn_deg"]))
        result = ex.extrapolate(scene, skill, recordings, shifted_base(params), turn=turn, duration=duration)
    elif experiment in _PUSHED:
        push = Push(
            force=tuple(float(params[f"push_force_{a}_N"]) for a in "xyz"),
            torque=tuple(float(params[f"push_torque_{a}_Nm"]) for a in "xyz"),
            start=float(params["push_start_s"]),
            duration=float(params["push_duration_s"]),
        )
        if push.start + push.duration > duration:
            raise InputError(
                "push_start_s, push_duration_s",
                f"a push that ends by duration_s = {duration} s",
                f"{push.start} + {push.duration} s",
            )
        result = ex.perturb(
            scene,
            {"P2": skill},
            recordings,
            push=push,
            duration=duration,
            execution="impedance" if experiment == "perturb_impedance" else "tracking",
        )
    else:
        raise InputError("experiment", f"one of {', '.join(EXPERIMENTS)}", repr(experiment))
    details = {key: value for key, value in result.metrics.items() if key != "tick_time_ms"}
    return {"metrics": {m.name: m.read(result.metrics) for m in METRICS[experiment]}, "details": details}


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
