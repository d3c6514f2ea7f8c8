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
    mink_tasks = [mink.FrameTask("left_tool", "site", 1.0, 1.0), mink.FrameTask("right_tool", "site", 1.0, 1.0),
                  mink.PostureTask(mj, 1e-3)]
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
