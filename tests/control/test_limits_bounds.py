"""Limits hold over whole runs: joint position limits (as velocity bounds over a tick),
velocity limits, hard equalities (feet fixed on a floating base), collision avoidance."""

import mujoco
import numpy as np
import pytest

from tpgmm_wbc.control import (
    CollisionAvoidanceLimit,
    ComTask,
    ConfigurationLimit,
    Controller,
    EqualityConstraint,
    FramePoseTask,
    LimitDefinitionError,
    PositionTask,
    PostureTask,
    VelocityLimit,
)
from tpgmm_wbc.robots import load_robot

DT = 0.002
TOLERANCE = 1e-9  # rad, solver tolerance


@pytest.fixture(scope="module")
def talos():
    return load_robot("talos", base="fixed")


def test_unreachable_targets_drive_joints_onto_their_limits_never_beyond(talos):
    left, right = PositionTask("left_tool", gain=50.0), PositionTask("right_tool", gain=50.0)
    posture = PostureTask(weight=1e-6)
    limit = ConfigurationLimit()
    controller = Controller(talos, [left, right, posture], [limit], dt=DT)
    posture.set_target_from_configuration(controller.model)
    left.set_target([1.5, 1.5, 2.0])  # far out of reach: the arms stretch onto limits
    right.set_target([-1.0, -1.5, 0.0])
    limits = controller.model.limits
    q = talos.home.copy()
    worst = -np.inf
    for _ in range(1500):
        result = controller.solve(q)
        assert result.ok, result.message
        q = controller.integrate(q, result.velocity)
        worst = max(worst, (q - limits.upper).max(), (limits.lower - q).max())
    assert worst < TOLERANCE
    assert worst > -1e-3  # some joint did reach its limit: the bound was active


def test_velocity_limits_hold_and_bind(talos):
    hand = PositionTask("left_tool", gain=500.0)  # asks for far more than 1 rad/s
    controller = Controller(talos, [hand, PostureTask(weight=1e-6)], [ConfigurationLimit(), VelocityLimit(1.0)], dt=DT)
    for task in controller.tasks:
        task.set_target_from_configuration(controller.model)
    hand.set_target(hand.target + [0.1, 0.1, 0.1])
    result = controller.solve(talos.home)
    assert result.ok
    assert np.abs(result.velocity).max() <= 1.0 + TOLERANCE
    assert np.abs(result.velocity).max() > 1.0 - 1e-6


def test_a_joint_outside_its_range_is_brought_back_at_the_velocity_limit(talos):
    controller = Controller(talos, [PostureTask(weight=1e-6)], [ConfigurationLimit(), VelocityLimit(2.0)], dt=DT)
    controller.tasks[0].set_target_from_configuration(controller.model)
    q = talos.home.copy()
    i = talos.joint_names.index("arm_left_4_joint")
    q[i] = controller.model.limits.upper[i] + 0.3  # e.g. after a push in simulation
    result = controller.solve(q)
    assert result.ok
    assert abs(result.velocity[i] + 2.0) < TOLERANCE


def test_feet_fixed_as_hard_constraints_on_a_floating_base():
    robot = load_robot("talos", base="floating")
    feet = [FramePoseTask(f, gain=100.0) for f in ("left_foot", "right_foot")]
    com, hand = ComTask(weight=10.0, gain=20.0), PositionTask("left_tool", gain=20.0)
    posture = PostureTask(weight=1e-4)
    controller = Controller(
        robot,
        [com, hand, posture],
        [ConfigurationLimit(), VelocityLimit()] + [EqualityConstraint(f) for f in feet],
        dt=DT,
    )
    model = controller.model
    for task in feet + [com, hand, posture]:
        task.set_target_from_configuration(model)
    start = [model.frame_pose(model.frame(f.frame)).copy() for f in feet]
    com.set_target(com.target + [0.03, 0.0, -0.05])  # shift and lower the CoM
    hand.set_target(hand.target + [0.15, 0.1, 0.1])
    q = robot.home.copy()
    for _ in range(500):
        result = controller.solve(q)
        assert result.ok, result.message
        q = controller.integrate(q, result.velocity)
    model.update(q)
    for f, pose in zip(feet, start):
        now = model.frame_pose(model.frame(f.frame))
        assert np.abs(now[4:] - pose[4:]).max() < 1e-6  # m
        assert min(np.abs(now[:4] - pose[:4]).max(), np.abs(now[:4] + pose[:4]).max()) < 1e-6
    assert np.abs(model.com() - com.target).max() < 5e-3  # 5 cm asked (soft, against the hand)
    assert np.abs(q[:3] - robot.home[:3]).max() > 0.01


def _closest_distance(limit, robot, q):
    qpos = robot.mj_model.qpos0.copy()
    robot.joint_map.to_mujoco_qpos(q, qpos)
    limit._configuration.update(qpos)
    model, data = limit._configuration.model, limit._configuration.data
    return min(mujoco.mj_geomDistance(model, data, a, b, 1.0, None) for a, b in limit._limit.geom_id_pairs)


@pytest.mark.parametrize("avoid", [False, True])
def test_collision_avoidance_keeps_the_hand_out_of_the_torso(talos, avoid):
    bodies = (
        ["arm_left_5_link", "arm_left_6_link", "arm_left_7_link", "gripper_left_base_link"],
        ["torso_2_link", "base_link"],
    )
    collision = CollisionAvoidanceLimit([bodies], minimum_distance=0.01, detection_distance=0.1)
    hand, posture = PositionTask("left_tool", gain=5.0), PostureTask(weight=1e-4)
    limits = [ConfigurationLimit()] + ([collision] if avoid else [])
    controller = Controller(talos, [hand, posture], limits, dt=DT)
    model = controller.model
    posture.set_target_from_configuration(model)
    hand.set_target(model.frame_position(model.frame("torso_2_link")))  # a target inside the torso
    collision.bind(model)  # (already bound when used; bound here for the distance probe)
    q = talos.home.copy()
    closest = np.inf
    for _ in range(1000):
        result = controller.solve(q)
        assert result.ok, result.message
        q = controller.integrate(q, result.velocity)
        closest = min(closest, _closest_distance(collision, talos, q))
    if avoid:
        assert closest > 0.005  # the 1 cm margin, minus the linearisation of one tick
    else:
        assert closest < 0.0  # without the limit the arm goes through the torso


def test_limit_definition_errors():
    with pytest.raises(LimitDefinitionError, match="gain"):
        ConfigurationLimit(gain=1.5)
    with pytest.raises(LimitDefinitionError, match="body_pairs"):
        CollisionAvoidanceLimit([(["no_such_body"], ["torso_2_link"])]).bind(
            Controller(load_robot("talos", base="fixed"), [PostureTask()]).model
        )
