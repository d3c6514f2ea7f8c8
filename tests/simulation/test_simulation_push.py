"""External pushes: a 20 N push on a hand moves it measurably and it comes back; a steady
force deflects the planar arm to the equilibrium of its joint springs."""

import numpy as np
import pytest

from tpgmm_wbc.errors import InputError
from tpgmm_wbc.robots import UnknownFrameError, load_robot
from tpgmm_wbc.simulation import ExternalWrench, Simulator

PUSH = np.array([0.0, 0.0, 20.0])  # N, world frame: lifts the hand
CASES = [("talos", "fixed"), ("talos", "floating"), ("g1", "fixed"), ("g1", "floating")]


@pytest.mark.parametrize("case", CASES, ids=["-".join(c) for c in CASES])
def test_push_on_a_hand_displaces_it_and_it_returns(case):
    sim = Simulator(load_robot(case[0], base=case[1]))
    sim.run(0.5)  # settle on the floor
    rest = sim.frame_pose("left_hand").position
    sim.push("left_hand", force=PUSH, duration=0.5)
    peak, along = 0.0, 0.0
    for _ in range(50):
        sim.step(10)
        offset = sim.frame_pose("left_hand").position - rest
        if np.linalg.norm(offset) > peak:
            peak, along = np.linalg.norm(offset), offset @ PUSH / np.linalg.norm(PUSH)
    assert sim.time == pytest.approx(1.0)
    assert not sim.data.xfrc_applied.any()  # released on time
    assert peak > 0.01  # centimetres: the gains are soft
    assert along > 0.7 * peak  # mostly in the direction of the push
    sim.run(3.0)
    residual = np.linalg.norm(sim.frame_pose("left_hand").position - rest)
    assert residual < (1e-3 if case[1] == "fixed" else 0.2 * peak)
    assert not sim.is_fallen()


def test_push_window_is_exact():
    sim = Simulator(load_robot("planar_3link"))
    sim.push("tool", force=[0, 0, 1.0], duration=0.005, start=0.002)
    active = []
    for _ in range(10):
        sim.step()
        active.append(bool(sim.data.xfrc_applied.any()))
    # acting from t = 0.002 s (after step 2) for 5 steps, cleared at t = 0.007 s (after step 7)
    assert active == [False, True, True, True, True, True, False, False, False, False]


def test_steady_force_reaches_the_spring_equilibrium():
    """kp (q0 - q) + J(q)^T F = 0 at rest (gravity compensated exactly): solve it by fixed
    point with Pinocchio's Jacobian and compare with MuJoCo's steady state."""
    robot = load_robot("planar_3link")
    sim = Simulator(robot)
    force = np.array([1.5, 0.0, -2.0])
    sim.push("tool", force=force, duration=6.0)
    sim.run(5.0)
    q_sim, v_sim = sim.robot_state()
    assert np.abs(v_sim).max() < 1e-4
    kp = robot.definition.default_gains.kp
    kin = robot.kinematics("pinocchio")
    q = robot.home.copy()
    for _ in range(100):
        kin.update(q)
        q = robot.home + kin.frame_jacobian("tool")[:3].T @ force / kp
    assert np.abs(q - robot.home).max() > 0.02  # a real deflection
    assert np.abs(q_sim - q).max() < 1e-5


def test_wrench_at_a_point_moves_to_the_centre_of_mass():
    wrench = ExternalWrench(
        body=1, site=0, force=np.array([0.0, 0.0, 10.0]), torque=np.array([1.0, 0, 0]), start=0.0, duration=1.0
    )
    at_com = wrench.at_com(point=np.array([0.5, 0.0, 0.0]), com=np.zeros(3))
    assert np.allclose(at_com, [0, 0, 10, 1, -5, 0])  # torque + r x F, r = (0.5, 0, 0)


def test_bad_push_arguments():
    sim = Simulator(load_robot("planar_3link"))
    with pytest.raises(UnknownFrameError, match="tool"):
        sim.push("toool", force=[0, 0, 1])
    with pytest.raises(InputError, match="force"):
        sim.push("tool", force=[0, 1])
    with pytest.raises(InputError, match="duration"):
        sim.push("tool", force=[0, 0, 1], duration=0.0)
    sim.run(0.01)
    with pytest.raises(InputError, match="start"):
        sim.push("tool", force=[0, 0, 1], start=0.0)
