"""One task with a full weight: the QP optimum equals the weighted least-squares closed form
``(J^T W J + lambda I)^-1 J^T W b`` (eq. 3.61; docs/method.md §7), for every backend."""

import numpy as np
import pytest

from tpgmm_wbc.control import Controller, FramePoseTask, LinearTask, VelocityLimit
from tpgmm_wbc.robots import load_robot

# lambda; with 1e-3 H has a condition number ~1e5 and every backend (OSQP included: ADMM at
# eps 1e-9, no polishing without an active set) lands within ~1e-10 of the closed form.
DAMPING = 1e-3


@pytest.fixture(scope="module")
def talos():
    return load_robot("talos", base="fixed")


def _random_spd(rng, n):
    a = rng.normal(size=(n, n))
    return a @ a.T + 0.1 * np.eye(n)


def _closed_form(J, W, b, damping):
    return np.linalg.solve(J.T @ W @ J + damping * np.eye(J.shape[1]), J.T @ W @ b)


@pytest.mark.parametrize("solver", ["daqp", "proxqp", "osqp", "qpsolvers:daqp"])
def test_linear_task_with_full_weight_equals_closed_form(talos, solver):
    rng = np.random.default_rng(0)
    nv = len(talos.joint_names)
    J, W, b = rng.normal(size=(6, nv)), _random_spd(rng, 6), rng.normal(size=6)
    task = LinearTask(6, J, weight=W)
    task.set(velocity=b)
    # the backend itself, not the unconstrained fast path (there are no limits here)
    options = {"unconstrained_first": False}
    if solver == "proxqp":
        options["eps_abs"] = 1e-13
    controller = Controller(talos, [task], dt=0.002, solver=solver, damping=DAMPING, solver_options=options)
    result = controller.solve(talos.home)
    assert result.ok, result.message
    assert np.abs(result.velocity - _closed_form(J, W, b, DAMPING)).max() < 1e-9


@pytest.mark.parametrize("solver", ["daqp", "proxqp", "osqp"])
def test_frame_task_with_full_weight_equals_closed_form_under_inactive_bounds(talos, solver):
    """A pose task (real Jacobian, SE(3) error) with a learned-looking full weight; a velocity
    limit is present but inactive, so the backend (not the fast path) must find it."""
    rng = np.random.default_rng(1)
    task = FramePoseTask("left_tool", gain=10.0)
    options = {"unconstrained_first": False}
    if solver == "proxqp":  # its v error is about eps_abs / lambda_min(H) (here lambda = 1e-3)
        options["eps_abs"] = 1e-13
    controller = Controller(
        talos, [task], [VelocityLimit(100.0)], dt=0.002, solver=solver, damping=DAMPING, solver_options=options
    )
    controller.model.update(talos.home)
    task.set_target_from_configuration(controller.model)
    target = task.target.copy()
    target[4:] += [0.02, -0.01, 0.03]
    task.set_target_pose(target)
    covariance = np.linalg.inv(_random_spd(rng, 6))
    task.set_weight_from_covariance(covariance, scale=2.0)
    result = controller.solve(talos.home)
    assert result.ok, result.message
    J, b = task.compute(controller.model, controller.dt)
    W = 2.0 * np.linalg.inv(covariance)
    assert np.abs(task.weight - W).max() < 1e-9 * np.abs(W).max()
    assert np.abs(result.velocity - _closed_form(J, W, b, DAMPING)).max() < 1e-9
    assert np.abs(result.velocity).max() > 1e-3  # a real motion, not the zero fallback


def test_weighted_sum_of_tasks_is_the_product_of_gaussians(talos):
    """Two tasks, each a Gaussian N(b_k, W_k^-1) mapped to joint space: the optimum is
    (sum J^T W J + lambda I)^-1 sum J^T W b."""
    rng = np.random.default_rng(2)
    nv = len(talos.joint_names)
    tasks, terms = [], []
    for _ in range(2):
        J, W, b = rng.normal(size=(3, nv)), _random_spd(rng, 3), rng.normal(size=3)
        task = LinearTask(3, J, weight=W)
        task.set(velocity=b)
        tasks.append(task)
        terms.append((J, W, b))
    result = Controller(talos, tasks, dt=0.002, damping=DAMPING).solve(talos.home)
    H = sum(J.T @ W @ J for J, W, _ in terms) + DAMPING * np.eye(nv)
    g = sum(J.T @ W @ b for J, W, b in terms)
    assert np.abs(result.velocity - np.linalg.solve(H, g)).max() < 1e-9
