"""Stack-file keys that no shipped file uses, each checked for its effect on the QP: the
kinematics backend, per-joint velocity limits, limited joints, Levenberg–Marquardt damping,
relative-pose and linear tasks."""

import numpy as np
import pytest

from tpgmm_wbc.robots import load_robot
from tpgmm_wbc.runtime import load_stack


@pytest.fixture(scope="module")
def talos():
    return load_robot("talos", base="fixed")


HAND = {"name": "hand", "type": "position", "frame": "left_tool", "gain": 100.0, "weight": 1.0}
POSTURE = {"name": "posture", "type": "posture", "gain": 1.0, "weight": 1e-4}


def _stack(talos, tasks, **top):
    return load_stack({"robot": "talos", "base": "fixed", "tick": 0.002, "tasks": tasks, **top}, robot=talos)


def _solve(stack, q, target=None):
    model = stack.controller.model
    model.update(q)
    stack.set_current_targets()
    if target is not None:
        stack.task("hand").set_target(target)
    result = stack.controller.solve(q)
    assert result.ok, result.message
    return result.velocity


def test_kinematics_mujoco_gives_the_pinocchio_solution(talos):
    """`kinematics: mujoco`: the same QP from MuJoCo's kinematics of the same robot."""
    target = np.array([0.45, 0.35, 0.95])
    velocities = [
        _solve(_stack(talos, [HAND, POSTURE], kinematics=backend), talos.home, target)
        for backend in ("pinocchio", "mujoco")
    ]
    assert np.abs(velocities[0]).max() > 0.05
    np.testing.assert_allclose(velocities[1], velocities[0], atol=1e-6)


def test_per_joint_velocity_limits_bound_those_joints(talos):
    joint = "arm_left_1_joint"
    free = _stack(talos, [HAND, POSTURE])
    bounded = _stack(talos, [HAND, POSTURE], limits={"velocity": {"velocities": {joint: 0.05}}})
    index = talos.joint_names.index(joint)
    target = np.array([0.2, 0.6, 1.2])  # far: the hand asks for fast joints
    v_free, v_bounded = _solve(free, talos.home, target), _solve(bounded, talos.home, target)
    assert abs(v_free[index]) > 0.05  # the joint would go faster without the limit
    assert abs(v_bounded[index]) <= 0.05 + 1e-7


def test_configuration_limits_on_listed_joints_only(talos):
    """`limits.configuration.joints`: a joint at its upper limit may not go further, the
    others are free of that limit."""
    joint = "arm_left_4_joint"
    index = talos.joint_names.index(joint)
    q = talos.home.copy()
    q[index] = talos.kinematics("pinocchio").joint_limits().upper[index]
    for listed, blocked in (([joint], True), (["arm_left_1_joint"], False)):
        stack = _stack(
            talos,
            [{"name": "bend", "type": "posture", "joints": [joint], "gain": 10.0, "weight": 1.0}],
            limits={"configuration": {"joints": listed}},
        )
        stack.controller.model.update(q)
        stack.task("bend").set_target([q[index] + 0.5])
        v = stack.controller.solve(q).velocity
        assert (v[index] <= 1e-9) if blocked else (v[index] > 0.1), (listed, v[index])


def test_lm_damping_shortens_the_step_towards_a_far_target(talos):
    target = np.array([0.2, 0.6, 1.2])
    plain = np.linalg.norm(_solve(_stack(talos, [HAND, POSTURE]), talos.home, target))
    damped = np.linalg.norm(_solve(_stack(talos, [{**HAND, "lm_damping": 10.0}, POSTURE]), talos.home, target))
    assert 0.0 < damped < 0.9 * plain


def test_relative_pose_task_moves_one_hand_relative_to_the_other(talos):
    """`type: relative_pose`: the right tool's pose in the left tool's frame goes to its target."""
    task = {"name": "between", "type": "relative_pose", "frame": "right_tool", "root": "left_tool", "gain": 20.0}
    stack = _stack(talos, [task, POSTURE])
    relative = stack.task("between")
    stack.controller.model.update(talos.home)
    stack.set_current_targets()
    start = relative.target.copy()  # wxyz_xyz: the current relative pose
    relative.set_target(start[4:] + [0.0, 0.05, 0.0], start[:4])
    relative.compute(stack.controller.model, stack.dt)
    assert abs(np.linalg.norm(relative.error) - 0.05) < 1e-9
    q = talos.home.copy()
    for _ in range(200):
        q = stack.controller.integrate(q, stack.controller.solve(q).velocity)
    stack.controller.model.update(q)
    relative.compute(stack.controller.model, stack.dt)
    assert np.linalg.norm(relative.error) < 5e-3  # within 5 mm (and rad) of a 5 cm shift


def test_linear_task_with_a_matrix_and_a_velocity(talos):
    """`type: linear`: rows of joint velocities with a target velocity (here joint 3 at 0.3 rad/s)."""
    nv = talos.joint_map.nv
    matrix = np.zeros((1, nv))
    matrix[0, 3] = 1.0
    task = {"name": "spin", "type": "linear", "dim": 1, "matrix": matrix.tolist(), "velocity": [0.3], "weight": 1.0}
    stack = _stack(talos, [task, POSTURE])
    v = _solve(stack, talos.home)
    assert abs(v[3] - 0.3) < 1e-3
