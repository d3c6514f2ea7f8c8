"""What a shaking run achieved, from its :class:`~.reproduction.RunLog` (thesis §5.3).

* the grasp: each palm's distance and angle to its grasp pose on the bottle when the grasp
  engaged (or, if it never did, at the closest approach of the worse palm);
* whether the bottle was grasped: the grasp engaged, the bottle left the tray and, while
  shaking, moved with the palms;
* the shake: the shoulder pitch joints' amplitude and frequency over the shaking phase (after
  the demonstrations' amplitude ramp) against the aligned demonstrations', both by one
  least-squares sine (:func:`.amplitude.shake_amplitude`, :func:`.amplitude.dominant_frequency`);
* which frame rules the shoulders (:func:`frame_dominance`): per phase, the share of time each
  frame's candidate has the smallest variance on the shoulder pitch joints — the frame the
  Gaussian product follows there (Fig. 5.7).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ...geometry import quaternion as quat
from .amplitude import dominant_frequency, shake_amplitude
from .grasp import grasp_targets
from .learning import AlignedDemonstrations
from .motion import SHAKE_JOINTS
from .reproduction import RunLog
from .scene import TRAY_TOP, BottlePose

LIFT = 0.05  # m: the bottle's base this far above the tray top counts as lifted
HELD_SPREAD = 0.005  # m: while shaking, the bottle's position in the palm's frame varies less
MIN_SAMPLES = 50  # samples (0.5 s) of shaking at least, for its amplitude and frequency
PHASES = {"reach_grasp": ("reach", "bring"), "shaking": ("shake", "end")}


def grasp_errors(log: RunLog, pose: BottlePose) -> tuple[float, float]:
    """The worse palm's distance (m) and angle (deg) to its grasp pose at engagement, or at
    the closest approach when the grasp never engaged."""
    if log.grasp_errors:
        distance = max(d for d, _ in log.grasp_errors.values())
        angle = max(a for _, a in log.grasp_errors.values())
        return float(distance), float(np.rad2deg(angle))
    rows = log.arrays()
    targets = grasp_targets(pose)
    distance = np.max(
        [np.linalg.norm(rows[f"{s}_position"] - targets[f"{s}_position"], axis=1) for s in ("left", "right")], axis=0
    )
    angle = np.max(
        [quat.angle_between(rows[f"{s}_orientation"], targets[f"{s}_orientation"]) for s in ("left", "right")], axis=0
    )
    k = int(np.argmin(distance))
    return float(distance[k]), float(np.rad2deg(angle[k]))


def bottle_held(log: RunLog, aligned: AlignedDemonstrations) -> dict[str, float | bool]:
    """Lift (m above the tray), the spread (m) of the bottle's position in the left palm's
    frame while shaking (0 for a bottle that moves rigidly with the palm), and whether the
    bottle counts as grasped: the grasp engaged, the bottle left the tray by :data:`LIFT` and
    moved with the palm within :data:`HELD_SPREAD`."""
    rows = log.arrays()
    lift = float(rows["bottle_position"][:, 2].max() - TRAY_TOP)
    shaking = _window(rows["time"], aligned, "shaking")
    if shaking.sum() < MIN_SAMPLES:
        return {"bottle_lift_m": lift, "bottle_in_palm_spread_m": float("nan"), "bottle_grasped": False}
    rotations = quat.to_matrix(rows["left_orientation"][shaking])  # (N, 3, 3)
    offset = rows["bottle_position"][shaking] - rows["left_position"][shaking]
    in_palm = np.einsum("nji,nj->ni", rotations, offset)
    spread = float(np.linalg.norm(in_palm - in_palm.mean(axis=0), axis=1).max())
    grasped = bool(log.grasp_time is not None and lift > LIFT and spread < HELD_SPREAD)
    return {"bottle_lift_m": lift, "bottle_in_palm_spread_m": spread, "bottle_grasped": grasped}


def _window(time: np.ndarray, aligned: AlignedDemonstrations, phase: str, after_ramp: bool = False) -> np.ndarray:
    start, end = (aligned.phases[p] for p in PHASES[phase])
    if after_ramp and phase == "shaking":
        start += aligned.ramp
    return (time >= start) & (time < end)


def shoulder_indices(joints: Sequence[str]) -> list[int]:
    return [list(joints).index(j) for j in SHAKE_JOINTS]


def shake_ratios(log: RunLog, aligned: AlignedDemonstrations) -> dict[str, float]:
    """Amplitude and frequency of the shoulder pitch joints while shaking, over the
    demonstrations' (aligned timeline; after the amplitude ramp)."""
    rows = log.arrays()
    shoulders = shoulder_indices(log.joints)
    window = _window(rows["time"], aligned, "shaking", after_ramp=True)
    if window.sum() < MIN_SAMPLES:  # a run shorter than the shake (tests)
        return {
            "shoulder_amplitude_rad": None,
            "demonstrated_amplitude_rad": None,
            "shoulder_amplitude_ratio": float("nan"),
            "shoulder_frequency_hz": float("nan"),
            "shoulder_frequency_ratio": float("nan"),
        }
    t = rows["time"][window]
    executed = rows["q"][window][:, shoulders]
    demo_window = _window(aligned.time, aligned, "shaking", after_ramp=True)
    demo_t = aligned.time[demo_window]
    columns = [aligned.joint_columns(j) for j in SHAKE_JOINTS]
    demonstrated = np.mean(
        [shake_amplitude(demo_t, d.q[demo_window][:, columns], aligned.frequency) for d in aligned.demos], axis=0
    )
    amplitude = shake_amplitude(t, executed, aligned.frequency)
    frequency = dominant_frequency(t, executed, aligned.frequency)
    return {
        "shoulder_amplitude_rad": amplitude.tolist(),
        "demonstrated_amplitude_rad": demonstrated.tolist(),
        "shoulder_amplitude_ratio": float(np.mean(amplitude / demonstrated)),
        "shoulder_frequency_hz": frequency,
        "shoulder_frequency_ratio": float(frequency / aligned.frequency),
    }


def frame_dominance(log: RunLog, aligned: AlignedDemonstrations) -> dict[str, dict[str, float]]:
    """Per phase, each frame's share of samples in which its candidate's variance on the
    shoulder pitch joints (their mean) is the smallest of the frames'."""
    rows = log.arrays()
    variance = rows["variances"][:, :, shoulder_indices(log.joints)].mean(axis=2)  # (N, P)
    winner = np.argmin(variance, axis=1)
    out = {}
    for phase in PHASES:
        window = _window(rows["time"], aligned, phase)
        out[phase] = {
            name: float(np.mean(winner[window] == j)) if window.any() else float("nan")
            for j, name in enumerate(log.frames)
        }
    return out


def run_metrics(log: RunLog, pose: BottlePose, aligned: AlignedDemonstrations) -> dict:
    """Every number of one reproduction (``reproduce.poses[i]`` of ``metrics.json``)."""
    distance, angle = grasp_errors(log, pose)
    metrics = {
        "bottle": {"center_m": list(pose.center), "yaw_deg": float(np.rad2deg(pose.yaw))},
        "grasp_position_error_m": distance,
        "grasp_orientation_error_deg": angle,
        "grasp_engaged": log.grasp_time is not None,
        "grasp_time_s": log.grasp_time,
        **bottle_held(log, aligned),
        **shake_ratios(log, aligned),
        "frame_dominance": frame_dominance(log, aligned),
        "ticks": dict(log.statuses),
        "torque_saturated_steps": log.saturated_steps,
        "tick_median_ms": float(np.median(log.tick_seconds) * 1e3) if log.tick_seconds else None,
        "tick_with_physics_median_ms": float(np.median(log.tick_total) * 1e3) if log.tick_total else None,
    }
    if log.reasons:
        metrics["reasons"] = log.reasons
    return metrics
