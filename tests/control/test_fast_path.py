"""The fast path of the QP solvers. The unconstrained shortcut answers whenever the
unconstrained optimum is within the bounds, including with a joint resting on its limit
(Talos's grippers at home), and it is tried again after a solve that needed the backend (these
tests switch the box active set off). The compiled box active set answers box QPs with a few
active bounds with the backend's optimum."""

import numpy as np
import pytest

from tpgmm_wbc.control import ConfigurationLimit, Controller, FramePoseTask, PostureTask, make_solver
from tpgmm_wbc.control.solvers.fast_path_kernels import box_optimum
from tpgmm_wbc.robots import load_robot
from tpgmm_wbc.runtime import load_stack


@pytest.fixture(scope="module")
def talos():
    return load_robot("talos", base="fixed")


def _controller(robot, fast_path):
    hands = [FramePoseTask(name) for name in ("left_hand", "right_hand")]
    posture = PostureTask(weight=1e-6)
    controller = Controller(
        robot,
        hands + [posture],
        [ConfigurationLimit()],
        solver=make_solver("daqp", unconstrained_first=fast_path, box_active_set=False),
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
    solver = make_solver("daqp", box_active_set=False)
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


def _box_qp(rng, n, active):
    """A strictly convex box QP whose unconstrained optimum violates ``active`` bounds."""
    basis = rng.normal(size=(n, n))
    H = basis @ basis.T / n + np.diag(rng.uniform(0.1, 2.0, n))
    free = rng.uniform(-1.0, 1.0, n)
    c = -H @ free
    lower, upper = np.full(n, -1.5), np.full(n, 1.5)
    for i in rng.choice(n, active, replace=False):
        if rng.random() < 0.5:
            upper[i] = free[i] - rng.uniform(0.05, 0.5)
        else:
            lower[i] = free[i] + rng.uniform(0.05, 0.5)
    return H, c, lower, upper


def _kkt_violation(H, c, lower, upper, x):
    """Largest violation of the box QP's optimality conditions at x."""
    g = H @ x + c
    at_lower, at_upper = np.isclose(x, lower, atol=1e-12), np.isclose(x, upper, atol=1e-12)
    free = ~(at_lower | at_upper)
    return max(
        np.abs(g[free]).max(initial=0.0),
        (-g[at_lower]).max(initial=0.0),
        g[at_upper].max(initial=0.0),
        (lower - x).max(),
        (x - upper).max(),
    )


@pytest.mark.parametrize("n", [6, 20, 32])
def test_the_box_active_set_finds_the_backends_optimum(n):
    rng = np.random.default_rng(n)
    backend = make_solver("daqp", unconstrained_first=False)
    scratch = (np.zeros((n, n)), np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64))
    accepted = 0
    for trial in range(60):
        H, c, lower, upper = _box_qp(rng, n, 1 + trial % 5)
        reference = backend.solve(H, c, lower, upper)
        assert reference.found
        x = np.empty(n)
        if box_optimum(H, c, lower, upper, 1e-9, 8, x, *scratch):
            accepted += 1
            assert np.abs(x - reference.x).max() < 1e-9 * max(1.0, np.abs(reference.x).max())
            assert _kkt_violation(H, c, lower, upper, x) < 1e-9
    assert accepted >= 54  # a few active bounds take a few iterations


def test_the_box_active_set_leaves_what_it_cannot_decide_to_the_backend():
    rng = np.random.default_rng(1)
    H, c, lower, upper = _box_qp(rng, 6, 2)
    scratch = (np.zeros((6, 6)), np.zeros(6, dtype=np.int64), np.zeros(6, dtype=np.int64))
    x = np.empty(6)
    indefinite = H - 10.0 * np.eye(6)
    assert not box_optimum(indefinite, c, lower, upper, 1e-9, 8, x, *scratch)
    assert not box_optimum(H, c, lower, upper, 1e-9, 0, x, *scratch)  # no iteration allowed
    nan = c.copy()
    nan[0] = np.nan
    assert not box_optimum(H, nan, lower, upper, 1e-9, 8, x, *scratch)


def test_the_sweeping_stack_is_answered_by_the_box_active_set_with_the_backends_velocity():
    """Talos's grippers sit in their limit's margin (home at the limit, margin 0.02 rad), so
    every tick of the sweeping stack has an active bound: the box active set answers with
    the backend's (DAQP's) velocities."""
    runs = []
    for box in (True, False):
        stack = load_stack("talos_sweeping")
        controller = stack.controller
        controller._ctx.solvers[0].box_active_set = box
        q = stack.robot.home.copy()
        controller.model.update(q)
        stack.set_current_targets()
        start = {n: stack.task(n).target.copy() for n in ("left_position", "right_position")}
        velocities = []
        for k in range(40):
            for name, target in start.items():
                stack.task(name).set_target(target + 0.05 * np.array([0.0, np.sin(0.1 * k), 1.0 - np.cos(0.1 * k)]))
            result = controller.solve(q)
            assert result.ok, result.message
            velocities.append(result.velocity)
            q = controller.integrate(q, result.velocity)
        runs.append((np.array(velocities), controller._ctx.solvers[0]))
    (fast, fast_solver), (backend, backend_solver) = runs
    assert backend_solver.fast_solves == 0  # every tick had an active bound
    assert fast_solver.fast_solves >= 38
    np.testing.assert_allclose(fast, backend, rtol=0, atol=1e-8)
