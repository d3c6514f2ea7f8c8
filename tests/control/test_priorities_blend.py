"""Soft weighting of strict hierarchies: the QP equals (6.6) with the same damping; candidate
hierarchy matrices (6.5, 6.8) have the strict task-space effect (6.2, 6.4)."""

import numpy as np
import pytest

from tpgmm_wbc.control import (
    Controller,
    HierarchyBlend,
    HierarchyTask,
    PositionTask,
    VelocityLimit,
    damped_pinv,
    hierarchy_matrix,
)
from tpgmm_wbc.robots import load_robot

DT = 0.002
# Each A_j Gamma_j A_j^T has rank 6 of 32: lambda sets the conditioning of the QP (with 1e-3
# its condition number is ~1e5, so that two exact solvers agree to ~1e-11).
DAMPING = 1e-3


@pytest.fixture(scope="module")
def setup():
    robot = load_robot("talos", base="fixed")
    left, right = PositionTask("left_tool", gain=20.0), PositionTask("right_tool", gain=20.0)
    return robot, left, right


def _targets(controller, left, right):
    for task, offset in ((left, [0.05, 0.1, 0.05]), (right, [0.05, -0.1, -0.05])):
        task.set_target_from_configuration(controller.model)
        task.set_target(task.target + np.array(offset))


def _spd(rng, n):
    a = rng.normal(size=(n, n))
    return a @ a.T + 0.5 * np.eye(n)


@pytest.mark.parametrize("form", ["thesis", "joint"])
def test_blend_equals_equation_6_6(setup, form):
    robot, left, right = setup
    rng = np.random.default_rng(3)
    gammas = [_spd(rng, 6), 0.3 * _spd(rng, 6)]  # learned-looking full precisions
    candidates = [
        HierarchyTask([left, right], precision=gammas[0], form=form),
        HierarchyTask([right, left], precision=gammas[1], form=form),
    ]
    controller = Controller(
        robot,
        HierarchyBlend(candidates),
        [VelocityLimit(50.0)],
        dt=DT,
        damping=DAMPING,
        solver_options={"unconstrained_first": False},
    )
    _targets(controller, left, right)
    result = controller.solve(robot.home)
    assert result.ok, result.message

    (JL, bL), (JR, bR) = left.compute(controller.model, DT), right.compute(controller.model, DT)
    A1 = np.hstack([np.linalg.pinv(JL), (np.eye(JL.shape[1]) - np.linalg.pinv(JL) @ JL) @ np.linalg.pinv(JR)])
    A2 = np.hstack([np.linalg.pinv(JR), (np.eye(JR.shape[1]) - np.linalg.pinv(JR) @ JR) @ np.linalg.pinv(JL)])
    mu1, mu2 = np.concatenate([bL, bR]), np.concatenate([bR, bL])  # each candidate's task order
    H = A1 @ gammas[0] @ A1.T + A2 @ gammas[1] @ A2.T + DAMPING * np.eye(JL.shape[1])
    if form == "thesis":  # (6.6) as printed, each candidate's mean projected (6.9)
        g = A1 @ gammas[0] @ np.vstack([JL, JR]) @ A1 @ mu1 + A2 @ gammas[1] @ np.vstack([JR, JL]) @ A2 @ mu2
    else:  # targets A_j mu_j with joint-space weights A_j Gamma_j A_j^T
        g = A1 @ gammas[0] @ A1.T @ A1 @ mu1 + A2 @ gammas[1] @ A2.T @ A2 @ mu2
    expected = np.linalg.solve(H, g)
    assert np.abs(result.velocity - expected).max() < 1e-8
    assert np.abs(expected).max() > 1e-2


def test_a_dominant_candidate_gives_its_strict_hierarchy(setup):
    """Weights (1, 0), joint form: the blend is the strict solution A_1 mu (left first)."""
    robot, left, right = setup
    blend = HierarchyBlend.from_orders(
        [left, right], orders=[(0, 1), (1, 0)], weights=(1.0, 0.0)
    )  # the joint form (default)
    controller = Controller(robot, blend, dt=DT, damping=1e-6)
    _targets(controller, left, right)
    result = controller.solve(robot.home)
    (JL, bL), (JR, bR) = left.compute(controller.model, DT), right.compute(controller.model, DT)
    strict = hierarchy_matrix([JL, JR]) @ np.concatenate([bL, bR])
    # the damping shrinks A_1 mu by lambda / (s^2 + lambda), s the singular values of A_1 (>~1)
    assert np.abs(result.velocity - strict).max() < 1e-5
    assert np.abs(JL @ result.velocity - bL).max() < 1e-5
    assert np.abs(JR @ result.velocity - bR).max() > 1e-3  # (6.2): the uncompensated secondary is off


@pytest.mark.parametrize("damping", [0.0, 0.05])
def test_one_row_tasks_give_the_svds_inverses_and_projectors(damping):
    """A one-row Jacobian takes the closed form (|r| and r / |r|, no LAPACK call): the same
    pseudo-inverse as numpy's (damped: V S / (S^2 + lambda^2) U^T) and the same hierarchy
    matrices as with the rows stacked into two-row tasks and split again; a zero row has a
    zero pseudo-inverse and leaves the null space whole."""
    rng = np.random.default_rng(7)
    for scale in (1e-6, 1.0, 1e3):
        r = rng.normal(size=(1, 5)) * scale
        u, s, vt = np.linalg.svd(r, full_matrices=False)
        expected = np.linalg.pinv(r) if damping == 0.0 else (vt.T * (s / (s * s + damping**2))) @ u.T
        assert np.abs(damped_pinv(r, damping) - expected).max() <= 1e-14 * np.abs(expected).max()
    J1, J2, J3 = (rng.normal(size=(1, 5)) for _ in range(3))
    for compensated in (False, True):
        A = hierarchy_matrix([J1, J2, J3], compensated=compensated, damping=damping)
        # the same, with each projector from numpy's pseudo-inverse (6.5, 6.8)
        ref = np.zeros_like(A)
        projector = np.eye(5)
        for k, jac in enumerate((J1, J2, J3)):
            if compensated:
                projected = jac @ projector
                u, s, vt = np.linalg.svd(projected, full_matrices=False)
                pinv = (vt.T * (s / (s * s + damping**2))) @ u.T
                ref[:, :k] -= pinv @ (jac @ ref[:, :k])
                ref[:, k : k + 1] = pinv
                projector = projector - np.linalg.pinv(projected) @ projected
            else:
                u, s, vt = np.linalg.svd(jac, full_matrices=False)
                ref[:, k : k + 1] = projector @ ((vt.T * (s / (s * s + damping**2))) @ u.T)
                stacked = np.vstack([J1, J2, J3][: k + 1])
                projector = np.eye(5) - np.linalg.pinv(stacked) @ stacked
        assert np.abs(A - ref).max() < 1e-12, compensated
    zero = np.zeros((1, 5))
    assert not damped_pinv(zero).any() and damped_pinv(zero).shape == (5, 1)
    A = hierarchy_matrix([zero, J2])
    assert np.abs(A[:, 1:] - np.linalg.pinv(J2)).max() < 1e-12  # N_1 = I


def test_hierarchy_matrices_have_the_strict_task_space_effect():
    """Jbar A_1 = [[I, 0], [J2 J1^+, J2 N1 J2^+]] (6.2); the compensated form solves the
    strict problem exactly: J1 v = x1 and v = J1^+ x1 + N1 (J2 N1)^+ (x2 - J2 J1^+ x1)."""
    rng = np.random.default_rng(4)
    J1, J2, J3 = rng.normal(size=(2, 7)), rng.normal(size=(3, 7)), rng.normal(size=(1, 7))
    A = hierarchy_matrix([J1, J2])
    J1p = np.linalg.pinv(J1)
    N1 = np.eye(7) - J1p @ J1
    effect = np.vstack([J1, J2]) @ A
    assert np.abs(effect[:2, :2] - np.eye(2)).max() < 1e-12 and np.abs(effect[:2, 2:]).max() < 1e-12
    assert np.abs(effect[2:, :2] - J2 @ J1p).max() < 1e-12
    assert np.abs(effect[2:, 2:] - J2 @ N1 @ np.linalg.pinv(J2)).max() < 1e-12
    x = rng.normal(size=5)
    exact = hierarchy_matrix([J1, J2], compensated=True) @ x
    assert np.abs(exact - (J1p @ x[:2] + N1 @ np.linalg.pinv(J2 @ N1) @ (x[2:] - J2 @ J1p @ x[:2]))).max() < 1e-12
    # three tasks (6.8): the third acts only in the null space of the first two
    A3 = hierarchy_matrix([J1, J2, J3])
    stacked = np.vstack([J1, J2])
    assert np.abs(stacked @ A3[:, 5:]).max() < 1e-12


def test_the_product_form_is_the_product_of_the_candidates_joint_gaussians(setup):
    """form="product" (§6.2.2): candidate j proposes N(A_j mu_j, A_j Sigma_j A_j^T); the QP's
    step is the product with pseudo-inverse precisions (rank 6 each, plus the damping)."""
    robot, left, right = setup
    rng = np.random.default_rng(5)
    sigmas = [np.linalg.inv(_spd(rng, 6)), 3.0 * np.linalg.inv(_spd(rng, 6))]
    candidates = [HierarchyTask([left, right], form="product"), HierarchyTask([right, left], form="product")]
    for candidate, sigma in zip(candidates, sigmas):
        candidate.set_covariance(sigma)
    controller = Controller(
        robot, HierarchyBlend(candidates), [], dt=DT, damping=DAMPING, solver_options={"unconstrained_first": False}
    )
    _targets(controller, left, right)
    result = controller.solve(robot.home)
    assert result.ok, result.message
    (JL, bL), (JR, bR) = left.compute(controller.model, DT), right.compute(controller.model, DT)
    A1, A2 = hierarchy_matrix([JL, JR]), hierarchy_matrix([JR, JL])
    mu1, mu2 = np.concatenate([bL, bR]), np.concatenate([bR, bL])
    lams = [np.linalg.pinv(A @ s @ A.T, rcond=1e-10, hermitian=True) for A, s in ((A1, sigmas[0]), (A2, sigmas[1]))]
    H = lams[0] + lams[1] + DAMPING * np.eye(JL.shape[1])
    expected = np.linalg.solve(H, lams[0] @ A1 @ mu1 + lams[1] @ A2 @ mu2)
    assert np.abs(result.velocity - expected).max() < 1e-7 * max(1.0, np.abs(expected).max())
    assert np.abs(expected).max() > 1e-2


def test_a_dominant_product_candidate_gives_its_strict_hierarchy(setup):
    """A candidate with a covariance 1e8 times smaller than the other's: the blend is its
    strict solution A_1 mu to 1e-6 (rel.)."""
    robot, left, right = setup
    candidates = [HierarchyTask([left, right], form="product"), HierarchyTask([right, left], form="product")]
    candidates[0].set_covariance(1e-8 * np.eye(6))
    candidates[1].set_covariance(np.eye(6))
    controller = Controller(robot, HierarchyBlend(candidates), [], dt=DT, damping=1e-9)
    _targets(controller, left, right)
    result = controller.solve(robot.home)
    (JL, bL), (JR, bR) = left.compute(controller.model, DT), right.compute(controller.model, DT)
    strict = hierarchy_matrix([JL, JR]) @ np.concatenate([bL, bR])
    assert np.abs(result.velocity - strict).max() < 1e-6 * np.abs(strict).max()


def test_candidates_with_hard_constraints_keep_them_and_the_primary():
    """A floating base standing on its feet: each candidate built in the null space of the
    feet (hard constraints C v = b_C) proposes a strict solution that keeps the feet exactly
    and still reaches its primary; without them the minimum-norm solution moves the feet."""
    from tpgmm_wbc.control import ControlModel, FramePoseTask

    robot = load_robot("g1", base="floating")
    model = ControlModel(robot)
    model.update(robot.home)
    feet = [FramePoseTask(name, gain=20.0) for name in ("left_foot", "right_foot")]
    left, right = PositionTask("left_tool", gain=10.0), PositionTask("right_tool", gain=10.0)
    for task in feet + [left, right]:
        task.bind(model)
        task.set_target_from_configuration(model)
    left.set_target(left.target + np.array([0.05, 0.1, 0.2]))
    right.set_target(right.target + np.array([0.05, -0.1, 0.2]))
    q = robot.home.copy()
    q[2] += 0.01  # the base 1 cm up: the feet targets ask for a rate, b_C != 0
    model.update(q)
    constrained = HierarchyTask([left, right], constraints=feet)
    free = HierarchyTask([left, right])
    for task in (constrained, free):
        task.bind(model)
        task.compute(model, DT)
    C = np.vstack([f.compute(model, DT)[0] for f in feet])
    b_C = np.concatenate([f.compute(model, DT)[1] for f in feet])
    assert np.abs(b_C).max() > 0.05
    b_left = left.compute(model, DT)[1]
    J_left = left.compute(model, DT)[0]
    assert np.abs(C @ constrained.strict_velocity - b_C).max() < 1e-9
    assert np.abs(J_left @ constrained.strict_velocity - b_left).max() < 1e-9
    assert np.abs(C @ free.strict_velocity - b_C).max() > 1e-2  # the base moves, the feet with it


def test_a_candidate_restricted_to_joints_moves_only_them_and_still_reaches_its_primary():
    """``joints``: the arms' Jacobians from the base link (thesis §6.3.1): the strict solution
    is zero outside the named joints, and the primary's rate is still met."""
    from tpgmm_wbc.control import ControlModel

    robot = load_robot("g1", base="floating")
    model = ControlModel(robot)
    model.update(robot.home)
    left, right = PositionTask("left_tool", gain=10.0), PositionTask("right_tool", gain=10.0)
    for task in (left, right):
        task.bind(model)
        task.set_target_from_configuration(model)
        task.set_target(task.target + np.array([0.05, 0.0, 0.1]))
    upper = [n for group in ("waist", "left_arm", "right_arm") for n in robot.definition.joint_groups[group]]
    candidate = HierarchyTask([left, right], joints=upper)
    candidate.bind(model)
    candidate.compute(model, DT)
    used = np.zeros(model.nv, dtype=bool)
    used[[model.n_base_v + model.joint_index(n) for n in upper]] = True
    assert np.abs(candidate.strict_velocity[~used]).max() < 1e-12
    jac, b = left.compute(model, DT)
    assert np.abs(jac @ candidate.strict_velocity - b).max() < 1e-9


def _g1_at_the_waist_pitch_bound():
    """G1 on a fixed base with its waist pitch 1 mrad inside its bound (the configuration
    limit's margin included), and hand targets whose strict solution drives it further."""
    from tpgmm_wbc.control import ConfigurationLimit, ControlModel

    robot = load_robot("g1", base="fixed")
    model = ControlModel(robot)
    limit = ConfigurationLimit(gain=0.9, margin=0.02)
    limit.bind(model)
    pitch = model.joint_index("waist_pitch_joint")
    q = robot.home.copy()
    q[model.n_base_q + pitch] = model.limits.upper[pitch] - 0.021
    model.update(q)
    left, right = PositionTask("left_tool", gain=10.0), PositionTask("right_tool", gain=10.0)
    for task in (left, right):
        task.bind(model)
        task.set_target_from_configuration(model)
    # both hands forward and down: the waist pitch helps both
    left.set_target(left.target + np.array([0.15, 0.05, -0.1]))
    right.set_target(right.target + np.array([0.15, -0.05, -0.1]))
    return model, limit, model.n_base_v + pitch, left, right


def _bounds(model, limit):
    lower, upper = np.full(model.nv, -np.inf), np.full(model.nv, np.inf)
    limit.bounds(model, DT, lower, upper)
    return lower, upper


def test_a_saturating_candidate_stays_within_the_bounds_and_keeps_its_primary():
    """Saturation in the null space: the coordinate the strict solution would drive past its
    bound stands still, the hierarchy is rebuilt on the others, and the primary's rate is still
    met exactly (the other joints have the rank for it)."""
    model, limit, pitch, left, right = _g1_at_the_waist_pitch_bound()
    plain = HierarchyTask([left, right])
    saturating = HierarchyTask([left, right], saturation=[limit])
    for task in (plain, saturating):
        task.bind(model)
        task.compute(model, DT)
    lower, upper = _bounds(model, limit)
    assert plain.strict_velocity[pitch] > upper[pitch] + 0.1  # without: past the bound
    assert saturating.saturated[pitch]
    assert saturating.strict_velocity[pitch] == 0.0
    v = saturating.strict_velocity
    assert (v <= upper + 1e-9).all() and (v >= lower - 1e-9).all()
    assert np.abs(saturating.hierarchy[saturating.saturated]).max() == 0.0  # no weight there
    jac, b = left.compute(model, DT)
    assert np.abs(jac @ v - b).max() < 1e-9


def test_saturation_changes_nothing_while_no_bound_is_reached():
    model, limit, pitch, left, right = _g1_at_the_waist_pitch_bound()
    for task in (left, right):  # targets whose strict solution moves the waist pitch away
        task.set_target(task.target + np.array([-0.3, 0.0, 0.2]))
    plain = HierarchyTask([left, right], form="product")
    saturating = HierarchyTask([left, right], form="product", saturation=[limit])
    for task in (plain, saturating):
        task.bind(model)
        task.compute(model, DT)
    assert not saturating.saturated.any()
    assert plain.strict_velocity[pitch] < 0.0
    assert np.array_equal(plain.strict_velocity, saturating.strict_velocity)
    assert np.array_equal(plain.hierarchy, saturating.hierarchy)


def test_saturation_takes_box_limits_only():
    from tpgmm_wbc.control import TaskDefinitionError

    left = PositionTask("left_tool")
    with pytest.raises(TaskDefinitionError, match="saturation"):
        HierarchyTask([left], saturation=[left])
