"""External pushes and the joint layer: a 20 N push on a hand moves it and it comes back; a
steady force deflects an arm to the equilibrium of its joint impedance ``omega^2 M(q)``; a
step of the joint targets is followed as the critically damped closed form."""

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
    assert peak > 1e-3  # measurable: a millimetre or more
    # mostly along the push (the compliance J (omega^2 M)^-1 J^T is not isotropic; a
    # standing robot's sway through its legs adds to it)
    assert along > (0.7 if case[1] == "fixed" else 0.5) * peak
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


def _inertia(sim: Simulator) -> np.ndarray:
    """MuJoCo's joint-space inertia (nv, nv) at the simulator's state."""
    import mujoco

    mujoco.mj_forward(sim.model, sim.data)
    full = np.zeros((sim.model.nv, sim.model.nv))
    mujoco.mj_fullM(sim.model, sim.data, full)
    return full


def test_steady_force_reaches_the_joint_impedance_equilibrium():
    """At rest under a force F on the tool, ``omega^2 M(q) (q_home - q) + J(q)^T F = 0``
    (gravity compensated exactly): the residual with Pinocchio's Jacobian and MuJoCo's
    inertia at the simulated rest pose."""
    robot = load_robot("planar_3link")
    sim = Simulator(robot)
    force = np.array([6.0, 0.0, -8.0])
    sim.push("tool", force=force, duration=6.0)
    sim.run(3.0)
    q_sim, v_sim = sim.robot_state()
    assert np.abs(v_sim).max() < 1e-6
    kin = robot.kinematics("pinocchio")
    kin.update(q_sim)
    generalized = kin.frame_jacobian("tool")[:3].T @ force
    restoring = robot.definition.default_gains.stiffness * _inertia(sim) @ (robot.home - q_sim)
    assert np.abs(q_sim - robot.home).max() > 0.01  # a real deflection
    assert np.abs(restoring + generalized).max() < 1e-6 * np.abs(generalized).max()


def test_a_hand_under_a_steady_force_moves_by_the_joint_compliance():
    """Talos mounted: the hand's steady displacement under 20 N is ``J (omega^2 M)^-1 J^T F``
    to first order (within 5 %)."""
    robot = load_robot("talos", base="fixed")
    sim = Simulator(robot)
    rest = sim.frame_pose("left_hand").position
    jm = robot.joint_map
    dofs = jm.mj_dof_index[jm.n_base_v :]
    inertia = _inertia(sim)[np.ix_(dofs, dofs)]
    stiffness = np.array([robot.definition.gains_of(n).stiffness for n in robot.joint_names])
    kin = robot.kinematics("pinocchio")
    kin.update(robot.home)
    jacobian = kin.frame_jacobian("left_hand")[:3]
    expected = jacobian @ np.linalg.solve(stiffness[:, None] * inertia, jacobian.T @ PUSH)
    sim.push("left_hand", force=PUSH, duration=2.0)
    sim.run(1.5)
    moved = sim.frame_pose("left_hand").position - rest
    assert np.linalg.norm(expected) > 1e-3
    assert np.linalg.norm(moved - expected) < 0.05 * np.linalg.norm(expected)


@pytest.mark.parametrize("ratio", [1.0, 0.3])
def test_a_target_step_is_followed_as_a_second_order_system(ratio):
    """Every joint's error obeys ``e'' + 2 zeta omega e' + omega^2 e = 0`` whatever the
    links' inertia: after a step of the targets, the planar arm's error against the closed
    form (zeta = 1: ``e0 (1 + omega t) exp(-omega t)``; zeta < 1: the damped oscillation)."""
    import dataclasses

    robot = load_robot("planar_3link")
    gains = dataclasses.replace(robot.definition.default_gains, damping_ratio=ratio)
    sim = Simulator(robot)
    controller = sim.controller
    omega = 2 * np.pi * gains.frequency
    controller.stiffness[:] = gains.stiffness
    controller.damping[:] = gains.damping_gain
    step = np.array([0.05, -0.08, 0.1])
    controller.set_targets(q=robot.home + step, v=np.zeros(3))
    times, errors = [], []
    for _ in range(300):
        sim.step()
        times.append(sim.time)
        errors.append(controller.q_target - sim.robot_state()[0])
    t, e = np.array(times)[:, None], np.array(errors)
    if ratio == 1.0:
        closed = step * (1 + omega * t) * np.exp(-omega * t)
    else:
        wd = omega * np.sqrt(1 - ratio**2)
        closed = step * np.exp(-ratio * omega * t) * (np.cos(wd * t) + ratio * omega / wd * np.sin(wd * t))
    # the explicit 1 kHz torque loop against the continuous closed form: 2 % of the step
    assert np.abs(e - closed).max() < 0.02 * np.abs(step).max()
    assert np.abs(e[-1]).max() < (0.01 if ratio == 1.0 else 0.2) * np.abs(step).max()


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


def test_torques_beyond_the_motor_limits_are_scaled_as_a_whole():
    """A large step of the targets asks for more than the motors give: every step's torque
    stays within the effort limits, and the commanded part keeps its direction (the torque
    minus the bias is a non-negative multiple of the unscaled one)."""
    import mujoco

    robot = load_robot("talos", base="fixed")
    sim = Simulator(robot)
    c = sim.controller
    q = c.q_target.copy()
    q[robot.joint_names.index("arm_left_4_joint")] += 0.5
    q[robot.joint_names.index("arm_left_1_joint")] -= 0.4
    c.set_targets(q=q)
    mujoco.mj_step1(sim.model, sim.data)
    dofs = robot.joint_map.mj_dof_index[robot.joint_map.n_base_v :]
    acceleration = np.zeros(sim.model.nv)
    acceleration[dofs] = c.joint_acceleration()
    unscaled = np.zeros(sim.model.nv)
    mujoco.mj_mulM(sim.model, sim.data, unscaled, acceleration)
    unscaled = unscaled[dofs]
    bias = c.gravity_torques()
    c.apply()
    assert (np.abs(unscaled + bias) > c.effort).any()  # the step does ask too much
    assert c.saturated_steps == 1
    assert (np.abs(c.torque) <= c.effort + 1e-9).all()
    scale = (c.torque - bias) @ unscaled / (unscaled @ unscaled)
    assert 0.0 < scale < 1.0
    assert np.allclose(c.torque - bias, scale * unscaled)
    assert np.isclose(np.abs(c.torque) / c.effort, 1.0).any()  # the largest scale that fits
