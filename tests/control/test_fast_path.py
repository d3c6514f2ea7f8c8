"""The unconstrained shortcut of the QP solvers: it answers whenever the unconstrained optimum
is within the bounds, including with a joint resting on its limit (Talos's grippers at home),
and it is tried again after a solve that needed the backend."""

import numpy as np
import pytest

from tpgmm_wbc.control import ConfigurationLimit, Controller, FramePoseTask, PostureTask, make_solver
from tpgmm_wbc.robots import load_robot


@pytest.fixture(scope="module")
def talos():
    return load_robot("talos", base="fixed")


def _controller(robot, fast_path):
    hands = [FramePoseTask(name) for name in ("left_hand", "right_hand")]
    posture = PostureTask(weight=1e-6)
    controller = Controller(
        robot, hands + [posture], [ConfigurationLimit()], solver=make_solver("daqp", unconstrained_first=fast_path)
    )
    controller.model.update(robot.home)
    for task in hands + [posture]:
        task.set_target_from_configuration(controller.model)
    return controller, hands, [task.target.copy() for task in hands]


def _move(hands, start, offset):
    for task, pose in zip(hands, start):
        pose = pose.copy()
        pose[4:] += offset
        task.set_target_pose(pose)


def test_grippers_resting_on_their_limits_do_not_switch_the_shortcut_off(talos):
    limits = talos.kinematics("pinocchio").joint_limits()
    assert np.isclose(talos.home, limits.upper, atol=1e-9).any()  # the premise: joints on a limit
    fast, fast_hands, fast_start = _controller(talos, True)
    reference, ref_hands, ref_start = _controller(talos, False)
    q_fast = q_ref = talos.home.copy()
    for tick in range(11):
        # the first target is out of reach in one tick (a bound is active), then 1 cm away
        offset = np.array([0.0, 0.0, 0.3 if tick == 0 else 0.01])
        _move(fast_hands, fast_start, offset)
        _move(ref_hands, ref_start, offset)
        fast_result, ref_result = fast.solve(q_fast), reference.solve(q_ref)
        assert fast_result.ok and ref_result.ok
        np.testing.assert_allclose(fast_result.velocity, ref_result.velocity, atol=1e-7)
        q_fast, q_ref = fast.integrate(q_fast, fast_result.velocity), reference.integrate(q_ref, ref_result.velocity)
        if tick == 0:
            answered = fast._ctx.solvers[0].fast_solves
            assert answered == 0  # the backend solved it
    # the next 10 solves, but for at most one skipped right after the backend's solve
    assert fast._ctx.solvers[0].fast_solves - answered >= 9
    np.testing.assert_allclose(q_fast, q_ref, atol=1e-9)


def test_the_shortcut_is_tried_again_after_a_bound_was_active():
    solver = make_solver("daqp")
    rng = np.random.default_rng(0)
    basis = rng.normal(size=(6, 6))
    H = basis @ basis.T + np.eye(6)
    optimum = rng.uniform(-1.0, 1.0, 6)
    c = -H @ optimum
    lower, upper = np.full(6, -2.0), np.full(6, 2.0)
    upper[1] = optimum[1]  # the optimum rests on a bound (a joint resting on its limit)
    clipped = upper.copy()
    clipped[0] = optimum[0] - 0.5  # the first solve has an active bound
    first = solver.solve(H, c, lower, clipped)
    assert first.found and first.x[0] == pytest.approx(clipped[0])
    answers = [solver.solve(H, c, lower, upper) for _ in range(10)]
    assert all(a.found and np.allclose(a.x, optimum, atol=1e-9) for a in answers)
    assert solver.fast_solves >= 9  # at most one solve skipped before the shortcut is retried
