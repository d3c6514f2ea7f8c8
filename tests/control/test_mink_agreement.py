"""The controller reproduces mink's IK (same QP, same trajectory) on Talos, fixed base."""

import mink
import numpy as np
import pytest

from tpgmm_wbc.control import ConfigurationLimit, Controller, FramePoseTask, PostureTask
from tpgmm_wbc.robots import load_robot

DT = 0.002
TICKS = 300


def _circle(t, sign):
    return 0.05 * np.array([0.0, sign * (np.cos(np.pi * t) - 1.0), np.sin(np.pi * t)])  # 5 cm, 0.5 Hz


@pytest.mark.parametrize("backend", ["pinocchio", "mujoco"])
def test_trajectory_equals_mink(backend):
    robot = load_robot("talos", base="fixed")
    left, right = FramePoseTask("left_tool", weight=1.0), FramePoseTask("right_tool", weight=1.0)
    posture = PostureTask(weight=1e-6)  # mink cost 1e-3 -> weight cost^2
    controller = Controller(robot, [left, right, posture], [ConfigurationLimit()], dt=DT, backend=backend)
    model = controller.model
    for task in (left, right, posture):
        task.set_target_from_configuration(model)
    start_left, start_right = left.target.copy(), right.target.copy()

    mj = robot.mj_model
    configuration = mink.Configuration(mj)
    qpos = mj.qpos0.copy()
    robot.joint_map.to_mujoco_qpos(robot.home, qpos)
    configuration.update(qpos)
    mink_tasks = [
        mink.FrameTask("left_tool", "site", 1.0, 1.0),
        mink.FrameTask("right_tool", "site", 1.0, 1.0),
        mink.PostureTask(mj, 1e-3),
    ]
    for task in mink_tasks:
        task.set_target_from_configuration(configuration)
    limits = [mink.ConfigurationLimit(mj)]

    q = robot.home.copy()
    worst = 0.0
    for tick in range(TICKS):
        target_left, target_right = start_left.copy(), start_right.copy()
        target_left[4:] += _circle(tick * DT, 1.0)
        target_right[4:] += _circle(tick * DT, -1.0)
        left.target, right.target = target_left, target_right
        result = controller.solve(q)
        assert result.ok, result.message
        q = controller.integrate(q, result.velocity)
        mink_tasks[0].set_target(mink.SE3(target_left))
        mink_tasks[1].set_target(mink.SE3(target_right))
        configuration.integrate_inplace(mink.solve_ik(configuration, mink_tasks, DT, "daqp", limits=limits), DT)
        worst = max(worst, np.abs(q - configuration.q[robot.joint_map.mj_qpos_index]).max())
    assert worst < 1e-9
    # the hands did move along the circles (the comparison is not trivial)
    assert np.abs(q - robot.home).max() > 1e-2


def test_qp_equals_minks_qp_in_velocity_units():
    """Our direct assembly (Pinocchio kinematics + our matrices) builds mink's QP: with
    Delta q = v dt, mink's (H_m, c_m, G dq <= h) is (H_m, c_m / dt, G v <= h / dt) here."""
    robot = load_robot("talos", base="fixed")
    rng = np.random.default_rng(12)
    q = robot.random_configuration(rng)
    left, right = FramePoseTask("left_tool", weight=1.0), FramePoseTask("right_tool", weight=[1, 1, 1, 4, 4, 4])
    posture = PostureTask(weight=1e-6)
    controller = Controller(robot, [left, right, posture], [ConfigurationLimit()], dt=DT)
    model = controller.model
    model.update(q)
    for task in (left, right, posture):
        task.set_target_from_configuration(model)
    for task in (left, right):
        target = task.target.copy()
        target[4:] += rng.normal(size=3) * 0.05
        task.set_target_pose(target)
    posture.set_target(posture.target + rng.normal(size=posture.dim) * 0.1)
    H, c = controller.priority._objective.assemble(model, DT, controller.damping)
    controller._build_limits()

    mj = robot.mj_model
    configuration = mink.Configuration(mj)
    qpos = mj.qpos0.copy()
    robot.joint_map.to_mujoco_qpos(q, qpos)
    configuration.update(qpos)
    tasks = [
        mink.FrameTask("left_tool", "site", 1.0, 1.0),
        mink.FrameTask("right_tool", "site", 1.0, 2.0),
        mink.PostureTask(mj, 1e-3),
    ]
    tasks[0].set_target(mink.SE3(left.target))
    tasks[1].set_target(mink.SE3(right.target))
    target_q = qpos.copy()
    robot.joint_map.to_mujoco_qpos(posture.target, target_q)
    tasks[2].set_target(target_q)
    problem = mink.build_ik(configuration, tasks, DT, limits=[mink.ConfigurationLimit(mj)])
    assert np.abs(H - problem.P).max() < 1e-9 * np.abs(problem.P).max()
    assert np.abs(c - problem.q / DT).max() < 1e-9 * np.abs(problem.q / DT).max()
    n = robot.mj_model.nv
    upper, lower = problem.h[:n] / DT, -problem.h[n:] / DT
    assert np.abs(controller._upper - upper).max() < 1e-9 and np.abs(controller._lower - lower).max() < 1e-9
