"""Strict (lexicographic) priorities: sequential QPs equal the null-space closed form when no
inequality is active; with active bounds the higher level still wins; failures fall back."""

import numpy as np
import pytest

from tpgmm_wbc.control import (
    ConfigurationLimit,
    Controller,
    EqualityConstraint,
    LinearTask,
    PositionTask,
    SolveStatus,
    StrictPriority,
    VelocityLimit,
    nullspace_solution,
)
from tpgmm_wbc.robots import load_robot

DT = 0.002


@pytest.fixture(scope="module")
def talos():
    return load_robot("talos", base="fixed")


def _hand_tasks(controller, offsets, gain=20.0):
    tasks = []
    for task, offset in zip(controller.tasks, offsets):
        task.set_target_from_configuration(controller.model)
        task.set_target(task.target + offset)
        tasks.append(task)
    return tasks


def _closed_form(J1, v1, J2, v2):
    """J1^+ v1 + N1 (J2 N1)^+ (v2 - J2 J1^+ v1) (the thesis's strict hierarchy, 6.1)."""
    J1p = np.linalg.pinv(J1)
    N1 = np.eye(J1.shape[1]) - J1p @ J1
    return J1p @ v1 + N1 @ np.linalg.pinv(J2 @ N1) @ (v2 - J2 @ J1p @ v1)


@pytest.mark.parametrize("solver", ["daqp", "proxqp"])
def test_two_levels_equal_the_nullspace_closed_form(talos, solver):
    left, right = PositionTask("left_tool", gain=20.0), PositionTask("right_tool", gain=20.0)
    # Loose velocity bounds: present (so the QP path runs), inactive at the optimum.
    options = {"eps_abs": 1e-12} if solver == "proxqp" else {}
    controller = Controller(
        talos, StrictPriority([[left], [right]]), [VelocityLimit(50.0)], dt=DT, solver=solver, solver_options=options
    )
    _hand_tasks(controller, [np.array([0.05, 0.1, 0.05]), np.array([0.05, -0.1, -0.05])])
    result = controller.solve(talos.home)
    assert result.ok and result.levels_solved == 2, result.message
    J1, v1 = left.compute(controller.model, DT)
    J2, v2 = right.compute(controller.model, DT)
    expected = _closed_form(J1, v1, J2, v2)
    assert np.abs(result.velocity - expected).max() < 1e-8
    assert np.abs(J1 @ result.velocity - v1).max() < 1e-8  # level 1 exactly achieved
    # and the analytic null-space method of the same stack
    assert np.abs(nullspace_solution([J1, J2], [v1, v2]) - expected).max() < 1e-10


def test_nullspace_method_without_limits_equals_closed_form(talos):
    left, right = PositionTask("left_tool", gain=20.0), PositionTask("right_tool", gain=20.0)
    controller = Controller(talos, StrictPriority([left, right], method="auto"), dt=DT)
    _hand_tasks(controller, [np.array([0.05, 0.1, 0.05]), np.array([0.05, -0.1, -0.05])])
    result = controller.solve(talos.home)
    J1, v1 = left.compute(controller.model, DT)
    J2, v2 = right.compute(controller.model, DT)
    assert result.ok
    assert np.abs(result.velocity - _closed_form(J1, v1, J2, v2)).max() < 1e-10


def test_strict_levels_override_weights_where_soft_ones_compromise(talos):
    """Conflicting 1-D tasks on the same joint: strict keeps level 1 exactly, soft averages."""
    nv = len(talos.joint_names)
    a, b = np.zeros((1, nv)), np.zeros((1, nv))
    a[0, 0] = b[0, 0] = 1.0
    first, second = LinearTask(1, a, weight=1.0), LinearTask(1, b, weight=100.0)
    first.set(velocity=[0.5])
    second.set(velocity=[-0.5])
    strict = Controller(talos, StrictPriority([first, second]), [ConfigurationLimit()], dt=DT).solve(talos.home)
    assert abs(strict.velocity[0] - 0.5) < 1e-9
    soft = Controller(talos, [first, second], [ConfigurationLimit()], dt=DT).solve(talos.home)
    assert abs(soft.velocity[0] - (0.5 - 50.0) / 101.0) < 1e-9


def test_active_bounds_keep_the_higher_level_and_the_limits(talos):
    """A joint-space level pushes joints into their limits; the bounds hold, and the
    optimum of level 1 under the bounds is kept by level 2."""
    nv = len(talos.joint_names)
    controller_model_q = talos.home.copy()
    first = LinearTask(nv, np.eye(nv), weight=1.0)
    first.set(velocity=np.full(nv, 10.0))  # far beyond what one tick may do near the limits
    second = LinearTask(nv, np.eye(nv), weight=1.0)
    second.set(velocity=np.full(nv, -10.0))
    limit = ConfigurationLimit()
    controller = Controller(talos, StrictPriority([first, second]), [limit], dt=DT)
    result = controller.solve(controller_model_q)
    assert result.ok
    lower, upper = controller._lower, controller._upper
    assert (result.velocity <= upper + 1e-9).all() and (result.velocity >= lower - 1e-9).all()
    expected = np.minimum(np.full(nv, 10.0), upper)  # level 1's constrained optimum, per joint
    assert np.abs(result.velocity - expected).max() < 1e-8


def test_hard_equalities_hold_at_every_level(talos):
    left, right = PositionTask("left_tool", gain=20.0), PositionTask("right_tool", gain=20.0)
    hold = PositionTask("left_hand", gain=20.0)
    controller = Controller(
        talos, StrictPriority([[left], [right]]), [ConfigurationLimit(), EqualityConstraint(hold)], dt=DT
    )
    hold.set_target_from_configuration(controller.model)
    _hand_tasks(controller, [np.array([0.0, 0.05, 0.05]), np.array([0.05, -0.1, -0.05])])
    result = controller.solve(talos.home)
    assert result.ok
    J, b = hold.compute(controller.model, DT)
    assert np.abs(J @ result.velocity - b).max() < 1e-8


def test_failed_lower_level_returns_the_levels_above(talos):
    """A NaN target on level 2 (e.g. a broken learned model): level 1's solution, PARTIAL."""
    left, right = PositionTask("left_tool", gain=20.0), PositionTask("right_tool", gain=20.0)
    controller = Controller(talos, StrictPriority([[left], [right]]), [ConfigurationLimit()], dt=DT)
    _hand_tasks(controller, [np.array([0.02, 0.0, 0.0]), np.zeros(3)])
    right.target = np.array([np.nan, 0.0, 0.0])  # bypasses set_target's validation on purpose
    result = controller.solve(talos.home)
    assert result.status is SolveStatus.PARTIAL and result.levels_solved == 1, result
    assert np.isfinite(result.velocity).all()
    J1, v1 = left.compute(controller.model, DT)
    assert np.abs(J1 @ result.velocity - v1).max() < 1e-8
