"""Cartesian impedance on the simulated robot: the wrench is the thesis's spring–damper (4.6,
4.8) on the measured state, and under a steady force a hand settles at ``F / K``."""

import numpy as np
import pytest

from tpgmm_wbc.errors import InputError
from tpgmm_wbc.geometry import quaternion as quat
from tpgmm_wbc.learning.attractor import orientation_acceleration, position_acceleration
from tpgmm_wbc.robots import load_robot
from tpgmm_wbc.simulation import Simulator
from tpgmm_wbc.simulation.cartesian_impedance import CartesianImpedance
from tpgmm_wbc.skills.bimanual.layout import Gains

GAINS = Gains()  # the thesis's (§4.3.1): left 500 / 45, right 250 / 35, orientation 250 / 35
HANDS = {
    "left_tool": (GAINS.left_kp, GAINS.left_kv, GAINS.ko, GAINS.kw),
    "right_tool": (GAINS.right_kp, GAINS.right_kv, GAINS.ko, GAINS.kw),
}


def _impedances(sim):
    out = []
    for frame, gains in HANDS.items():
        impedance = CartesianImpedance(frame, *gains)
        pose = sim.frame_pose(frame)
        impedance.set_target(pose.position, pose.quaternion)
        out.append(impedance)
    return out


@pytest.fixture(scope="module")
def robot():
    return load_robot("talos", base="fixed")


def test_the_wrench_is_the_unit_mass_spring_damper_of_the_thesis(robot):
    """f and m equal (4.6) and (4.8)'s accelerations (learning.attractor) at a moving state."""
    sim = Simulator(robot)
    sim.controller.set_targets(v=0.3 * np.sin(np.arange(len(robot.joint_names))))
    sim.run(0.05)
    impedance = CartesianImpedance("left_tool", *HANDS["left_tool"])
    impedance.set_target([0.5, 0.2, 0.8], quat.exp(np.array([0.1, -0.2, 0.3])))
    wrench = impedance.wrench(sim.model, sim.data)
    pose = sim.frame_pose("left_tool")
    twist = impedance.jacobian(sim.model, sim.data) @ sim.data.qvel
    assert np.linalg.norm(twist) > 0.05  # the hand moves: the damping terms count
    kp, kv, ko, kw = HANDS["left_tool"]
    expected_force = position_acceleration(pose.position, twist[:3], impedance.position, kp, kv)
    expected_torque = orientation_acceleration(pose.quaternion, twist[3:], impedance.orientation, ko, kw)
    assert np.allclose(wrench[:3], expected_force, atol=1e-9)
    assert np.allclose(wrench[3:], expected_torque, atol=1e-9)


@pytest.mark.parametrize("direction", [(0.0, -1.0, 0.0), (0.6, 0.0, 0.8)])
def test_a_steady_force_displaces_each_hand_by_force_over_stiffness(robot, direction):
    """The issue's check: displacement F / Kp of the thesis's gains within 20 % (the law
    gives it exactly up to the torso's and the joints' null-space motion: 5 % here)."""
    force = 20.0 * np.array(direction)
    for frame, (kp, *_) in HANDS.items():
        sim = Simulator(robot)
        sim.controller.impedances = _impedances(sim)
        rest = sim.frame_pose(frame).position
        sim.push(frame, force=force, duration=4.0)
        sim.run(3.0)
        moved = sim.frame_pose(frame).position - rest
        assert np.linalg.norm(sim.robot_state()[1]) < 1e-3  # at rest
        assert np.linalg.norm(moved - force / kp) < 0.05 * np.linalg.norm(force / kp), (frame, moved, force / kp)


def test_the_joint_impedance_acts_only_in_the_null_space(robot):
    """With the hands' impedances at their current poses, a joint target elsewhere moves the
    joints (the elbow's self-motion) but not the hands."""
    sim = Simulator(robot)
    sim.controller.impedances = _impedances(sim)
    start = {f: sim.frame_pose(f).position for f in HANDS}
    q = robot.home[robot.joint_map.n_base_q :].copy()
    q[[robot.joint_names.index("arm_left_3_joint"), robot.joint_names.index("arm_right_3_joint")]] += 0.3
    sim.controller.set_targets(q=q)
    sim.run(2.0)
    joints = sim.robot_state()[0][robot.joint_map.n_base_q :]
    assert np.abs(joints - robot.home[robot.joint_map.n_base_q :]).max() > 0.03  # self-motion
    for frame, position in start.items():
        assert np.linalg.norm(sim.frame_pose(frame).position - position) < 1e-4


def test_bad_impedances():
    with pytest.raises(InputError, match="stiffness"):
        CartesianImpedance("left_tool", -np.eye(3), 1.0, 1.0, 1.0)
    with pytest.raises(InputError, match="damping"):
        CartesianImpedance("left_tool", 1.0, [[0.0, 1.0], [1.0, 0.0]], 1.0, 1.0)
    impedance = CartesianImpedance("no_such_site", 1.0, 1.0, 1.0, 1.0)
    sim = Simulator(load_robot("planar_3link"))
    with pytest.raises(InputError, match="site"):
        impedance.jacobian(sim.model, sim.data)
    with pytest.raises(InputError, match="target"):
        CartesianImpedance("tool", 1.0, 1.0, 1.0, 1.0).wrench(sim.model, sim.data)


def test_apparent_inertia_is_the_hand_response_to_a_force(robot):
    """Two ways to ``Lambda^-1``: ``J M^-1 J^T`` against MuJoCo's acceleration of the hand
    under a force at rest, the motors off and gravity cancelled by an applied force."""
    import mujoco

    from tpgmm_wbc.simulation.cartesian_impedance import apparent_inertia

    sim = Simulator(robot)
    mujoco.mj_forward(sim.model, sim.data)
    dofs = np.arange(sim.model.nv)
    inertia = apparent_inertia(sim.model, sim.data, "right_tool", dofs)
    assert np.allclose(inertia, inertia.T, atol=1e-9) and np.linalg.eigvalsh(inertia).min() > 0
    # qdd = M^-1 (J^T F) with gravity cancelled by qfrc_applied and no motor torque
    force = np.array([0.0, -5.0, 0.0, 0.0, 0.0, 0.0])
    data = mujoco.MjData(sim.model)
    data.qpos[:], data.qvel[:] = sim.data.qpos, 0.0
    mujoco.mj_forward(sim.model, data)
    jacobian = np.zeros((6, sim.model.nv))
    mujoco.mj_jacSite(sim.model, data, jacobian[:3], jacobian[3:], sim.model.site("right_tool").id)
    data.qfrc_applied[:] = data.qfrc_bias + jacobian.T @ force
    data.ctrl[:] = 0.0
    mujoco.mj_forward(sim.model, data)
    constrained = data.nefc > 0  # the broom-less robot: only joint limits could act
    acceleration = jacobian @ data.qacc
    assert not constrained
    assert np.allclose(acceleration, np.linalg.solve(inertia, force), rtol=1e-6, atol=1e-9)
