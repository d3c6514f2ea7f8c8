"""The shaking scenario (thesis ch. 5, §5.3) as a sweep: the bottle's pose, and where the
learned grasp-and-shake holds.

A :class:`~tpgmm_wbc.scenarios.sweepable.ScenarioSweep` (``tpgmm-wbc sweep``,
``docs/sweeps.md``). Learning (:func:`learn`) is the scenario's own: ``n_demonstrations``
scripted demonstrations (:func:`.teacher.demonstrations`, each for its own bottle pose of
:func:`.teacher.bottle_poses`), their DTW alignment (:func:`.learning.align_runs`) and the
configuration-space models (:func:`.learning.learn_models`): ``P2`` and the two P = 1
ablations. Everything a cell needs is written into the learned folder: the three model files
and the aligned demonstrations (:meth:`.learning.AlignedDemonstrations.save`: the phases, the
shake's frequency and amplitude the metrics compare with, the DTW result), so that a cell in
another process (a worker, a Ray node) reads them only from there.

A cell (:func:`run_cell`) is one reproduction (:func:`.reproduction.reproduce`) for the
bottle (and its tray) at the nominal pose shifted by ``(shift_x_m, shift_y_m)`` along the
base's axes and turned by ``yaw_deg`` (:func:`bottle`), with the experiment's model:

* ``reproduce``: ``P2`` (the bottle frame and the joint frame, the thesis's model);
* ``joint_frame_only`` / ``bottle_frame_only``: the P = 1 ablations.

The bottle pose is the only task parameter of the skill's reproduction: the carry pose in
front of the chest (the shake's target) is the same in every demonstration, learned in the
joint frame, and the cells measure how far the bottle is from it (``carry_position_error_m``).

``seed`` seeds the demonstrations' bottle poses (``seed``) and their variations
(``seed + 1``): the default 0 is the scenario's run (``tpgmm-wbc run shaking``).
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import lru_cache
from pathlib import Path

import numpy as np

from ...control.model import ControlModel
from ...errors import InputError
from ..sweepable import Metric, Parameter, at, defaults_of, learning_values
from . import learning
from .metrics import run_metrics
from .motion import CARRY_POSITION, ShakeMotion
from .reproduction import EXTRA, RunLog, reproduce
from .scene import NOMINAL_BOTTLE, BottlePose, ShakeScene, build_scene
from .teacher import bottle_poses, demonstrations

SCENARIO = "shaking"
#: Experiment -> the model (file ``<name>.npz`` of the learned folder) it reproduces.
MODELS = {"reproduce": "P2", "joint_frame_only": "joint_frame_only", "bottle_frame_only": "bottle_frame_only"}
EXPERIMENTS = tuple(MODELS)
#: The aligned demonstrations' file in the learned folder.
ALIGNED = "aligned.npz"
#: s, the shortest reproduction a cell runs (its metrics need samples at 100 Hz).
MIN_DURATION = 0.1
#: Keys of the scenario's metrics left out of a cell's details (wall-clock times: not the same twice).
_TIMINGS = ("tick_median_ms", "tick_with_physics_median_ms")

PARAMETERS = (
    Parameter(
        "shift_x_m",
        "m",
        0.0,
        -0.2,
        0.3,
        False,
        f"the bottle and its tray shifted from the nominal pose ({NOMINAL_BOTTLE.center[0]}, "
        f"{NOMINAL_BOTTLE.center[1]}) m along the base's x (away from the robot)",
    ),
    Parameter("shift_y_m", "m", 0.0, -0.3, 0.3, False, "and along the base's y (to the robot's left)"),
    Parameter("yaw_deg", "deg", 0.0, -90.0, 90.0, False, "the bottle and its tray turned about the vertical"),
    Parameter(
        "duration_s",
        "s",
        0.0,
        0.0,
        60.0,
        False,
        f"skill time of the reproduction (0, or at least {MIN_DURATION}); 0: the demonstrations' duration "
        f"plus {EXTRA} s (the scenario's)",
    ),
    Parameter("n_components", "", learning.N_COMPONENTS, 1, 40, True, "K, the models' components", integer=True),
    Parameter(
        "n_demonstrations", "", 10, 2, 20, True, "scripted demonstrations, each for its own bottle pose", integer=True
    ),
    Parameter(
        "seed",
        "",
        0,
        0,
        2**31 - 1,
        True,
        "the demonstrations' bottle poses (seed) and variations (seed + 1)",
        integer=True,
    ),
    Parameter(
        "shake_s",
        "s",
        ShakeMotion().shake,
        1.0,
        12.0,
        True,
        "the teacher's shake phase (shorter ones for quick sweeps; the reach, grasp and bring phases stay)",
    ),
)
LEARNING = tuple(p.name for p in PARAMETERS if p.learning)


_METRICS = (
    Metric(
        "grasp_position_error_m",
        "m",
        "the worse palm's distance to its grasp pose on the bottle when the grasp engaged, or at its closest "
        "approach if it never did (grasp_position_error_m)",
        at("grasp_position_error_m"),
    ),
    Metric(
        "grasp_orientation_error_deg",
        "deg",
        "the same for the palms' angle (grasp_orientation_error_deg)",
        at("grasp_orientation_error_deg"),
    ),
    Metric(
        "grasped",
        "",
        "1 if the grasp engaged, the bottle left the tray and moved with the palms while shaking (bottle_grasped)",
        at("bottle_grasped"),
    ),
    Metric(
        "carry_position_error_m",
        "m",
        "the bottle's distance to the teacher's carry position in front of the chest when the shake starts "
        "(the aligned demonstrations' phase; NaN for a run that ends before)",
        at("carry_position_error_m"),
    ),
    Metric(
        "shoulder_amplitude_ratio",
        "",
        "the shoulder pitch joints' shake amplitude over the demonstrations' (NaN for a run that ends before "
        "the shake)",
        at("shoulder_amplitude_ratio"),
    ),
    Metric(
        "shoulder_frequency_ratio",
        "",
        "their shake frequency over the demonstrations' (NaN likewise)",
        at("shoulder_frequency_ratio"),
    ),
    Metric(
        "joint_margin_min_rad",
        "rad",
        "the skill's measured joints' smallest margin to a limit (negative: beyond it)",
        at("joint_margin_min_rad"),
    ),
    Metric(
        "torque_saturated_steps", "", "physics steps with a joint torque at its limit", at("torque_saturated_steps")
    ),
    Metric("qp_not_ok_ticks", "", "control ticks whose QP status was not ok (ticks)", at("qp_not_ok_ticks")),
)
METRICS = {name: _METRICS for name in EXPERIMENTS}


def defaults() -> dict[str, int | float]:
    """Every parameter at its default."""
    return defaults_of(PARAMETERS)


def learning_key(params: Mapping[str, float]) -> tuple:
    return tuple(learning_values(PARAMETERS, params).values())


@lru_cache(maxsize=1)
def _scene() -> ShakeScene:
    """The compiled scene, once per process (every bottle pose uses it: :func:`.scene.place`)."""
    return build_scene()


@lru_cache(maxsize=1)
def _limits() -> tuple[list[str], np.ndarray, np.ndarray]:
    """The robot's joint names and limits (rad), once per process."""
    robot = _scene().robot
    limits = ControlModel(robot).limits
    return list(robot.joint_names), np.asarray(limits.lower), np.asarray(limits.upper)


def learn(params: Mapping[str, float], folder: Path) -> Path:
    """The demonstrations, their alignment and the models of :data:`MODELS` into ``folder``
    (``<model>.npz`` and :data:`ALIGNED`); returns the ``P2`` model file.

    Raises:
        GraspFailedError: a demonstration whose grasp did not engage (the teacher's).
    """
    folder = Path(folder)
    scene = _scene()
    seed = int(params["seed"])
    poses = bottle_poses(int(params["n_demonstrations"]), NOMINAL_BOTTLE, seed=seed)
    runs = demonstrations(scene, poses, seed=seed + 1, motion=ShakeMotion(shake=float(params["shake_s"])))
    aligned = learning.align_runs(scene.robot, runs)
    names = tuple(dict.fromkeys(MODELS.values()))
    models, _ = learning.learn_models(scene.robot, aligned, names, n_components=int(params["n_components"]))
    about = learning_values(PARAMETERS, params)
    for name, model in models.items():
        model.save(
            folder / f"{name}.npz",
            robot=scene.robot.name,
            extra={"scenario": SCENARIO, "model": name, "learning": about},
        )
    aligned.save(folder / ALIGNED)
    return folder / f"{MODELS['reproduce']}.npz"


def bottle(params: Mapping[str, float]) -> BottlePose:
    """The bottle pose of a cell: the nominal one shifted by ``(shift_x_m, shift_y_m)`` along
    the base's axes and turned by ``yaw_deg``."""
    x, y = NOMINAL_BOTTLE.center
    return BottlePose(
        (x + float(params["shift_x_m"]), y + float(params["shift_y_m"])),
        NOMINAL_BOTTLE.yaw + float(np.deg2rad(params["yaw_deg"])),
    )


@lru_cache(maxsize=4)
def _aligned(path: str, stamp: int) -> learning.AlignedDemonstrations:
    """The aligned demonstrations of ``path``, kept per process (``stamp``: the file's
    modification time, so that a relearned file is read again)."""
    return learning.AlignedDemonstrations.load(path)


def cell_metrics(log: RunLog, pose: BottlePose, aligned: learning.AlignedDemonstrations) -> dict:
    """The scenario's metrics of one run (:func:`.metrics.run_metrics`, less the tick timings)
    with the carry error, the joint-limit margin and the count of ticks not ok of :data:`METRICS`."""
    metrics = {k: v for k, v in run_metrics(log, pose, aligned).items() if k not in _TIMINGS}
    rows = log.arrays()
    start = aligned.phases["shake"]
    if rows and rows["time"][-1] >= start:
        k = int(np.argmin(np.abs(rows["time"] - start)))
        metrics["carry_position_error_m"] = float(np.linalg.norm(rows["bottle_position"][k] - CARRY_POSITION))
    else:
        metrics["carry_position_error_m"] = float("nan")
    names, lower, upper = _limits()
    columns = [names.index(j) for j in log.joints]
    q = rows["q"]
    metrics["joint_margin_min_rad"] = float(np.minimum(q - lower[columns], upper[columns] - q).min())
    metrics["qp_not_ok_ticks"] = sum(n for status, n in log.statuses.items() if status != "ok")
    return metrics


def run_cell(params: Mapping[str, float], model_path: Path, folder: Path, experiment: str = "reproduce") -> dict:
    """One reproduction of ``experiment``'s model for the bottle of ``params``; returns
    :data:`METRICS`'s values and, under ``details``, the scenario's own metrics of the run.
    The models and the aligned demonstrations are read from ``model_path``'s folder only."""
    if experiment not in MODELS:
        raise InputError("experiment", f"one of {', '.join(EXPERIMENTS)}", repr(experiment))
    learned = Path(model_path).parent
    aligned_file = learned / ALIGNED
    aligned = _aligned(str(aligned_file.resolve()), aligned_file.stat().st_mtime_ns)
    pose = bottle(params)
    duration = float(params["duration_s"]) or None
    if duration is not None and duration < MIN_DURATION:  # too few samples for any metric
        raise InputError("duration_s", f"0 (the scenario's) or at least {MIN_DURATION} s", repr(duration))
    log = reproduce(_scene(), learned / f"{MODELS[experiment]}.npz", pose, duration)
    details = cell_metrics(log, pose, aligned)
    return {"metrics": {m.name: m.read(details) for m in METRICS[experiment]}, "details": details}


__all__ = [
    "ALIGNED",
    "EXPERIMENTS",
    "LEARNING",
    "METRICS",
    "MODELS",
    "PARAMETERS",
    "SCENARIO",
    "bottle",
    "cell_metrics",
    "defaults",
    "learn",
    "learning_key",
    "run_cell",
]
