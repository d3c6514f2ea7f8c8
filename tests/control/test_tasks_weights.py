"""Task weights: validation with named errors, learned Gaussians (W = scale Sigma^-1),
weights in world axes, and the fused per-tick rows equal F @ (J, b)."""

import numpy as np
import pytest

from tpgmm_wbc.control import (
    Controller,
    ControlModel,
    FramePoseTask,
    HierarchyTask,
    LinearTask,
    OrientationTask,
    PositionTask,
    PostureTask,
    SolveStatus,
    TaskDefinitionError,
    WeightError,
    weight_factor,
    weight_matrix,
)
from tpgmm_wbc.errors import ShapeError
from tpgmm_wbc.geometry.quaternion import tangent_covariance, to_matrix
from tpgmm_wbc.robots import UnknownFrameError, load_robot


@pytest.fixture(scope="module")
def model():
    return ControlModel(load_robot("talos", base="fixed"))


def _spd(rng, n):
    a = rng.normal(size=(n, n))
    return a @ a.T + 0.1 * np.eye(n)


@pytest.mark.parametrize(
    "weight, problem",
    [
        (-1.0, "non-negative"),
        ([1, 2], "scalar"),
        (np.array([[1.0, 2.0, 0], [0, 1, 0], [0, 0, 1]]), "symmetric"),
        (np.diag([1.0, -1.0, 1.0]), "semi-definite"),
        (np.array([[1.0, 2.0, 0], [2.0, 1.0, 0], [0, 0, 1]]), "semi-definite"),
        (np.full((3, 3), np.nan), "finite"),
        (np.eye(4), "scalar"),
    ],
)
def test_bad_weights_raise_named_errors(weight, problem):
    with pytest.raises(WeightError) as info:
        PositionTask("left_hand", weight=weight, name="reach")
    assert "reach.weight" in str(info.value) and problem in str(info.value)


def test_scalars_vectors_and_psd_matrices_are_accepted():
    assert np.array_equal(weight_matrix(2.0, 3), 2.0 * np.eye(3))
    assert np.array_equal(weight_matrix([1.0, 2.0, 3.0], 3), np.diag([1.0, 2.0, 3.0]))
    singular = np.array([[1.0, 1.0], [1.0, 1.0]])  # PSD, rank 1: its factor reproduces it
    task = LinearTask(2, weight=singular)
    assert np.abs(task.factor.T @ task.factor - singular).max() < 1e-12


def test_gaussian_sets_target_and_precision_by_cholesky(model):
    rng = np.random.default_rng(7)
    sigma = np.linalg.inv(_spd(rng, 3)) * 1e-4  # m^2
    task = PositionTask("left_hand")
    task.set_gaussian([0.3, 0.2, 1.0], sigma, scale=5.0)
    assert np.array_equal(task.target, [0.3, 0.2, 1.0])
    expected = 5.0 * np.linalg.inv(sigma)
    assert np.abs(task.weight - expected).max() < 1e-9 * np.abs(expected).max()
    with pytest.raises(WeightError, match="positive definite"):
        task.set_weight_from_covariance(np.diag([1.0, 0.0, 1.0]))
    with pytest.raises(WeightError, match="scale"):
        task.set_weight_from_covariance(sigma, scale=0.0)


def test_world_axes_weight_is_rotated_into_the_target_axes(model):
    rng = np.random.default_rng(8)
    W = _spd(rng, 3)
    task = OrientationTask("left_hand", weight=W, weight_axes="world")
    quaternion = rng.normal(size=4)
    quaternion /= np.linalg.norm(quaternion)
    task.set_target(quaternion)
    R = to_matrix(quaternion)
    # e_world = R e_target, so the weight on e_target is R^T W R
    F = task.effective_factor()
    assert np.abs(F.T @ F - R.T @ W @ R).max() < 1e-12


@pytest.mark.parametrize(
    "task",
    [
        FramePoseTask("left_tool", weight=np.diag([1, 2, 3, 4, 5, 6.0]), gain=7.0),
        FramePoseTask("left_tool", weight=np.diag([1, 1, 2, 3, 3, 1.0]), weight_axes="world"),
        PostureTask(["arm_left_1_joint", "arm_left_2_joint"], weight=[[2.0, 0.5], [0.5, 1.0]]),
    ],
)
def test_fused_rows_equal_factor_times_jacobian_and_target(model, task):
    rng = np.random.default_rng(9)
    model.update(model.robot.random_configuration(rng))
    task.bind(model)
    task.set_target_from_configuration(model)
    model.update(model.robot.random_configuration(rng))
    if task.dim == 6:
        task.set_feedforward(rng.normal(size=6))
    rows, rhs = np.zeros((task.dim, model.nv)), np.zeros(task.dim)
    task.weighted_rows(model, 0.002, rows, rhs)
    J, b = task.compute(model, 0.002)
    F = task.effective_factor()
    assert np.abs(rows - F @ J).max() < 1e-12 and np.abs(rhs - F @ b).max() < 1e-9 * max(1, np.abs(rhs).max())


def test_quaternion_covariance_maps_to_rotation_vector():
    """A small rotation delta about e is the quaternion e * exp(delta/2): its 4-D spread maps
    back to delta's 3-D covariance."""
    rng = np.random.default_rng(10)
    e = rng.normal(size=4)
    e /= np.linalg.norm(e)
    w, x, y, z = e
    hplus = np.array([[w, -x, -y, -z], [x, w, -z, y], [y, z, w, -x], [z, -y, x, w]])  # e * (.)
    sigma_delta = _spd(rng, 3) * 1e-6
    de = 0.5 * hplus[:, 1:]  # d(e * [1, delta/2]) / d delta
    sigma_e = de @ sigma_delta @ de.T
    assert np.abs(tangent_covariance(e, sigma_e, axes="local") - sigma_delta).max() < 1e-15


def test_definition_errors_name_the_input(model):
    with pytest.raises(TaskDefinitionError, match="gain"):
        PositionTask("left_hand", gain=-1.0)
    with pytest.raises(TaskDefinitionError, match="weight_axes"):
        FramePoseTask("left_hand", weight_axes="body")
    with pytest.raises(UnknownFrameError):
        PositionTask("no_such_frame").bind(model)
    with pytest.raises(ShapeError, match="reach.target"):
        PositionTask("left_hand", name="reach").set_target([1.0, 2.0])
    with pytest.raises(TaskDefinitionError, match="matrix"):
        LinearTask(2, np.ones((2, 5))).bind(model)
    with pytest.raises(TaskDefinitionError, match="form"):
        HierarchyTask([PositionTask("left_hand")], form="other")
    with pytest.raises(Exception, match="joint"):
        PostureTask(["not_a_joint"]).bind(model)


def test_a_target_never_set_is_reported_not_raised():
    robot = load_robot("talos", base="fixed")
    result = Controller(robot, [PositionTask("left_hand", name="reach")]).solve(robot.home)
    assert result.status is SolveStatus.ERROR and "reach.target" in result.message
    assert np.array_equal(result.velocity, np.zeros(len(robot.joint_names)))


# ------------------------------------------- weights the QP can use (issue 13, item 5)
@pytest.mark.parametrize("weight", [np.diag([1.0, -1e-14, 1.0]), [1.0, -1e-14, 1.0]])
def test_tiny_negative_diagonal_entries_are_clipped_and_the_factor_is_finite(weight):
    matrix = weight_matrix(weight, 3)
    assert np.array_equal(matrix, np.diag([1.0, 0.0, 1.0]))
    assert np.array_equal(weight_factor(np.diag([1.0, -1e-14, 1.0])), np.diag([1.0, 0.0, 1.0]))
    task = PositionTask("left_hand", weight=weight, name="reach")
    assert np.isfinite(task.factor).all() and np.array_equal(task.factor.T @ task.factor, matrix)


def test_tiny_negative_eigenvalue_of_a_full_matrix_is_clipped():
    rotation, _ = np.linalg.qr(np.random.default_rng(3).normal(size=(3, 3)))
    weight = (rotation * [2.0, -1e-13, 1.0]) @ rotation.T
    weight = 0.5 * (weight + weight.T)
    matrix = weight_matrix(weight, 3)
    assert np.linalg.eigvalsh(matrix)[0] >= -1e-15
    factor = weight_factor(weight)
    assert np.isfinite(factor).all() and np.abs(factor.T @ factor - weight).max() < 1e-12


@pytest.mark.parametrize(
    "weight",
    [1e300, [1.0, 1e300, 1.0], 1.0001e6, np.eye(3) * 1e7, np.array([[1e7, 2e6, 0], [2e6, 1e7, 0], [0, 0, 1]])],
)
def test_weights_above_the_bound_are_refused_naming_it(weight):
    with pytest.raises(WeightError) as info:
        weight_matrix(weight, 3, "reach.weight")
    assert "reach.weight" in str(info.value) and "MAX_WEIGHT" in str(info.value) and "1e+06" in str(info.value)
    assert np.array_equal(weight_matrix(1e6, 3), 1e6 * np.eye(3))  # the bound itself (weights.MAX_WEIGHT) is allowed


@pytest.mark.parametrize(
    "weight",
    [
        [1.0, 1e-11, 1.0],
        np.diag([1e6, 1e-5, 1.0]),
        (lambda r: (r * [1.0, 1e-12, 1.0]) @ r.T)(np.linalg.qr(np.random.default_rng(4).normal(size=(3, 3)))[0]),
    ],
)
def test_ill_conditioned_weights_are_refused_naming_the_bound(weight):
    weight = np.asarray(weight)
    if weight.ndim == 2:
        weight = 0.5 * (weight + weight.T)
    with pytest.raises(WeightError) as info:
        weight_matrix(weight, 3, "reach.weight")
    assert "MAX_CONDITION" in str(info.value) and "1e+10" in str(info.value), str(info.value)


def test_zero_and_singular_weights_are_not_ill_conditioned():
    assert np.array_equal(weight_matrix([1.0, 0.0, 1e-10], 3), np.diag([1.0, 0.0, 1e-10]))  # ratio 1e10: the bound
    assert np.array_equal(weight_matrix(0.0, 3), np.zeros((3, 3)))
    rank_one = np.outer([1.0, 2.0, 3.0], [1.0, 2.0, 3.0]) / 7.0  # exact zero eigenvalues, computed as ~1e-17
    assert np.abs(weight_factor(rank_one).T @ weight_factor(rank_one) - rank_one).max() < 1e-12


@pytest.mark.parametrize("weight", [np.full((3, 3), np.nan), np.eye(3) * 1e300, np.diag([1.0, -1.0, 1.0]), np.ones(3)])
def test_weight_factor_validates_its_input(weight):
    with pytest.raises(WeightError):
        weight_factor(weight)
