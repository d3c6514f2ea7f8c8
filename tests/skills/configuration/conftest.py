"""Shared fixtures: G1 (fixed base), synthetic upper-body demonstrations, a learned model."""

import numpy as np
import pytest

from tpgmm_wbc.geometry import quaternion as quat
from tpgmm_wbc.robots import load_robot
from tpgmm_wbc.skills.configuration import Demonstration, JointFrame, PointsFrame, learn

HANDS = ["left_tool", "right_tool"]


@pytest.fixture(scope="module")
def g1():
    return load_robot("g1", base="fixed")


def joints_of(robot):
    groups = robot.definition.joint_groups
    return list(groups["waist"]) + list(groups["left_arm"]) + list(groups["right_arm"])


def demos(robot, n=4, steps=60, seed=0):
    """``n`` smooth upper-body trajectories of 3 s around home, each with its object pose."""
    rng = np.random.default_rng(seed)
    joints = joints_of(robot)
    idx = [robot.joint_names.index(j) for j in joints]
    t = np.linspace(0.0, 3.0, steps)
    out = []
    for _ in range(n):
        q = np.tile(robot.home, (steps, 1))
        amplitude = 0.15 * rng.standard_normal(len(idx))
        phase = rng.uniform(0, np.pi, len(idx))
        q[:, idx] += amplitude * np.sin(2 * np.pi * t[:, None] / 3.0 + phase) + 0.2 * t[:, None] / 3.0
        yaw = rng.uniform(-0.3, 0.3)
        pose = (np.array([0.35, 0.0, 0.1]) + 0.03 * rng.standard_normal(3), quat.exp(np.array([0, 0, yaw / 2])))
        out.append(Demonstration(t, q, pose))
    return joints, out


@pytest.fixture(scope="module")
def learned(g1):
    joints, data = demos(g1)
    model = learn(g1, data, [PointsFrame(HANDS, relative=True), JointFrame()], joints, n_components=3)
    return joints, data, model


@pytest.fixture(scope="module")
def make_demos():
    """:func:`demos` (robot, n, steps, seed) -> (joints, demonstrations)."""
    return demos
