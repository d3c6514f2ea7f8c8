"""The shaking experiments' run files: what each closed-loop run executed, at 100 Hz.

:func:`run_file` turns a :class:`.reproduction.RunLog` into a run file of
:mod:`tpgmm_wbc.scenarios.run_files` (``reproduce_0`` .. ``reproduce_2``,
``ablation_joint_frame_only``, ``ablation_bottle_frame_only``, ``null_space``). :data:`KEYS`
documents the arrays; G1's base is fixed, so the world frame is the base frame.
"""

from __future__ import annotations

import numpy as np

from ..run_files import QUATERNION, SAMPLES, TIME, key
from .reproduction import RunLog
from .scene import HAND_FRAMES, ROBOT, BottlePose

WORLD = "world (G1's fixed base)"

KEYS: dict[str, dict] = {
    "time": {**TIME, "description": "skill time of the sample, s (the aligned demonstrations' timeline)"},
    "q": key((SAMPLES, "k"), "rad", "", "measured joint positions of the skill's joints (metadata joints)"),
    "reference": key((SAMPLES, "k"), "rad", "", "the product of the frames' candidates: the joint task's target"),
    "candidates": key((SAMPLES, "P", "k"), "rad", "", "each frame's candidate configuration (metadata frames)"),
    "variances": key((SAMPLES, "P", "k"), "rad^2", "", "the diagonal of each candidate's covariance"),
    "product_variance": key((SAMPLES, "k"), "rad^2", "", "the diagonal of the product's covariance"),
    "engaged": key((SAMPLES,), "", "", "1 once the grasp (the welds) engaged"),
    "bottle_position": key((SAMPLES, 3), "m", WORLD, "measured position of the bottle's base centre"),
    "bottle_orientation": key((SAMPLES, 4), QUATERNION, WORLD, "measured orientation of the bottle"),
}
for _side, _frame in HAND_FRAMES.items():
    KEYS |= {
        f"{_side}_position": key((SAMPLES, 3), "m", WORLD, f"measured position of the {_side} palm ({_frame})"),
        f"{_side}_orientation": key((SAMPLES, 4), QUATERNION, WORLD, f"measured orientation of the {_side} palm"),
    }


def run_file(name: str, log: RunLog, pose: BottlePose, model: str, dt: float) -> tuple[dict[str, np.ndarray], dict]:
    """``(arrays, metadata)`` of one run for :func:`tpgmm_wbc.scenarios.run_files.write_runs`."""
    arrays = log.arrays()
    metadata = {
        "scenario": "shaking",
        "experiment": name,
        "robot": ROBOT,
        "base": "fixed",
        "dt_s": dt,
        "model": model,
        "joints": log.joints,
        "frames": log.frames,
        # the bottle frame as a pose (the demonstrations' object frame; tpgmm-wbc view draws them in it)
        "bottle": {
            "center_m": list(pose.center),
            "yaw_rad": pose.yaw,
            "position_m": pose.position.tolist(),
            "quaternion_wxyz": pose.quaternion.tolist(),
        },
        "grasp_time_s": log.grasp_time,
        "keys": {k: KEYS[k] for k in arrays},
    }
    return arrays, metadata
