"""Physics at 1 kHz: fixed-base robots hold their home posture, floating-base ones stand."""

import mujoco
import numpy as np
import pytest

from tpgmm_wbc.robots import load_robot
from tpgmm_wbc.simulation import Simulator

HOLD_SECONDS = 10.0


def _hand_drift(sim, seconds):
    start = {f: sim.frame_pose(f).position for f in sim.robot.frames_with_role("hand")}
    drift = 0.0
    for _ in range(int(seconds * 10)):
        sim.run(0.1)
        drift = max(drift, *(np.linalg.norm(sim.frame_pose(f).position - p) for f, p in start.items()))
    return drift


@pytest.mark.parametrize("name", ["g1", "talos"])
def test_fixed_base_holds_home_for_10_s(name):
    robot = load_robot(name, base="fixed")
    sim = Simulator(robot)
    assert sim.timestep <= 1e-3  # >= 1 kHz
    assert _hand_drift(sim, HOLD_SECONDS) < 1e-3
    q, _ = sim.robot_state()
    assert np.abs(q - robot.home).max() < 1e-3
    # The same joint impedance without gravity compensation sags by millimetres (g / omega^2
    # through the arm): the check above measures the controller, not a robot that cannot move.
    sagging = Simulator(robot, gravity_compensation=False)
    assert _hand_drift(sagging, 1.0) > 2e-3


@pytest.mark.parametrize("name", ["g1", "talos"])
def test_floating_base_stands_for_10_s(name):
    robot = load_robot(name, base="floating")
    sim = Simulator(robot)
    assert sim.controller.support_frames == ["left_foot", "right_foot"]
    z0 = sim.robot_state()[0][2]
    heights, tilts = [], []
    for _ in range(int(HOLD_SECONDS * 10)):
        sim.run(0.1)
        q, _ = sim.robot_state()
        heights.append(q[2])
        tilts.append(2 * np.arccos(min(1.0, abs(q[3]))))  # base rotation angle from upright
    heights = np.array(heights)
    assert np.abs(heights - z0).max() < 0.02
    assert max(tilts) < 0.05
    assert not sim.is_fallen()
    for foot in robot.frames_with_role("foot"):  # the feet stay where they were put
        position = sim.frame_pose(foot).position
        assert abs(position[2]) < 5e-3


def test_floating_base_falls_without_its_controller():
    """Control check: with zero gains the same robot collapses, so the standing test can fail."""
    robot = load_robot("g1", base="floating")
    sim = Simulator(robot, gravity_compensation=False)
    sim.model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_ACTUATION  # this robot's own model
    sim.run(3.0)
    assert sim.robot_state()[0][2] < robot.base_pose[2] - 0.1
