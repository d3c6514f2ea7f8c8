"""QP backends agree on the same problems, report infeasibility without raising, and the
controller falls back to a defined, finite velocity with a status on every failure."""

import numpy as np
import pytest

from tpgmm_wbc.control import (
    ConfigurationLimit,
    Controller,
    EqualityConstraint,
    LinearTask,
    PositionTask,
    PostureTask,
    SolverError,
    SolveStatus,
    available_solvers,
    make_solver,
)
from tpgmm_wbc.robots import load_robot

BACKENDS = ["daqp", "proxqp", "osqp", "qpsolvers:daqp", "qpsolvers:proxqp"]


def _problem(rng, n=12):
    a = rng.normal(size=(n + 4, n))
    H = a.T @ a + 0.1 * np.eye(n)
    c = 3.0 * rng.normal(size=n)
    lower, upper = -np.full(n, 0.5), np.full(n, 0.5)
    lower[0] = -np.inf  # an unbounded coordinate
    G, h = rng.normal(size=(4, n)), np.full(4, 0.3)
    A, b = rng.normal(size=(2, n)), 0.1 * rng.normal(size=2)
    return H, c, lower, upper, G, h, A, b


def _kkt_ok(x, H, c, lower, upper, G, h, A, b, tol):
    feasible = (x >= lower - tol).all() and (x <= upper + tol).all() and (G @ x <= h + tol).all()
    return feasible and np.abs(A @ x - b).max() < tol


@pytest.mark.parametrize("backend", BACKENDS)
def test_backends_agree_on_a_qp_with_every_kind_of_constraint(backend):
    rng = np.random.default_rng(11)
    problem = _problem(rng)
    reference = make_solver("daqp").solve(*problem)
    assert reference.found
    # qpsolvers' ProxQP default tolerance is 1e-5: ask for the same as the others
    solver = make_solver(backend, **({"eps_abs": 1e-10} if backend == "qpsolvers:proxqp" else {}))
    for _ in range(3):  # repeated solves reuse the workspace (warm start) and stay right
        solution = solver.solve(*problem)
        assert solution.found, solution.status
        assert _kkt_ok(solution.x, *problem, tol=1e-6)
        assert np.abs(solution.x - reference.x).max() < (1e-6 if "osqp" in backend else 1e-8)
    # the active set is not trivial: some bound or inequality binds
    H, c, lower, upper, G, h, A, b = problem
    assert (np.abs(reference.x - upper) < 1e-9).any() or (np.abs(G @ reference.x - h) < 1e-9).any()


@pytest.mark.parametrize("backend", BACKENDS)
def test_an_infeasible_qp_is_reported_not_raised(backend):
    H, c = np.eye(2), np.zeros(2)
    lower, upper = np.array([1.0, -1.0]), np.array([2.0, 1.0])
    A, b = np.array([[1.0, 0.0]]), np.array([0.0])  # x0 = 0 contradicts x0 >= 1
    options = {"max_iter": 1000} if backend == "qpsolvers:proxqp" else {}  # its default takes seconds
    solution = make_solver(backend, **options).solve(H, c, lower, upper, None, None, A, b)
    assert not solution.found
    assert np.array_equal(solution.x, np.zeros(2)) and solution.status


def test_unknown_solver_lists_the_available_ones():
    with pytest.raises(SolverError) as info:
        make_solver("cplex")
    assert "daqp" in str(info.value) and "daqp" in available_solvers()


@pytest.fixture(scope="module")
def talos():
    return load_robot("talos", base="fixed")


def test_infeasible_hard_constraints_fall_back_to_zero_velocity(talos):
    nv = len(talos.joint_names)
    a = np.zeros((1, nv))
    a[0, 0] = 1.0
    impossible = LinearTask(1, a)
    impossible.set(velocity=[1e6])  # beyond the one-tick position bound of joint 0
    posture = PostureTask(weight=1e-3)
    controller = Controller(talos, [posture], [ConfigurationLimit(), EqualityConstraint(impossible)])
    posture.set_target_from_configuration(controller.model)
    result = controller.solve(talos.home)
    assert result.status is SolveStatus.FAILED and "QP failed" in result.message
    assert np.array_equal(result.velocity, np.zeros(nv))


@pytest.mark.filterwarnings("ignore:invalid value encountered")
@pytest.mark.parametrize("where", ["q", "target", "weight", "shape"])
def test_non_finite_inputs_hold_the_robot(talos, where):
    hand, posture = PositionTask("left_tool"), PostureTask(weight=1e-3)
    controller = Controller(talos, [hand, posture], [ConfigurationLimit()])
    for task in (hand, posture):
        task.set_target_from_configuration(controller.model)
    q = talos.home.copy()
    if where == "q":
        q[3] = np.nan
    elif where == "target":
        hand.target = np.array([np.nan, 0.0, 1.0])  # e.g. a learned model's output
    elif where == "weight":
        hand._factor = hand._effective = np.full((3, 3), np.inf)  # (set_weight would refuse it)
    else:
        q = q[:-1]
    result = controller.solve(q)
    assert result.status in (SolveStatus.NONFINITE, SolveStatus.FAILED), result
    assert result.status is not SolveStatus.SOLVED and result.message
    assert np.array_equal(result.velocity, np.zeros(len(talos.joint_names)))
    # and the next, valid tick works again
    hand.set_target_from_configuration(controller.model)
    hand.set_weight(1.0)
    assert controller.solve(talos.home).ok
