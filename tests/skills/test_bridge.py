"""The bridge from a skill's Gaussians to the QP's tasks (tpgmm_wbc.skills.skill): one
convention for orientation covariances (rotation vector, world axes), whatever axes the
task's weight acts in."""

import numpy as np
import pytest

from tpgmm_wbc.control import Controller, OrientationTask, PositionTask, PostureTask
from tpgmm_wbc.errors import InputError
from tpgmm_wbc.geometry import quaternion as Q
from tpgmm_wbc.robots import load_robot
from tpgmm_wbc.skills import TaskCommand, apply, orientation_covariance


@pytest.fixture(scope="module")
def talos():
    return load_robot("talos", base="fixed")


def _spd(rng, n, scale=1.0):
    a = rng.normal(size=(n, n))
    return scale * (a @ a.T + n * np.eye(n))


def test_orientation_covariance_is_the_world_rotation_vector_spread():
    """e' = exp(delta / 2) * e for a small world rotation delta: the 4-D spread of e' maps
    back to delta's covariance (first order, exact for the linearised map)."""
    rng = np.random.default_rng(4)
    e = Q.normalize(rng.normal(size=4))
    w, x, y, z = e
    hminus = np.array([[w, -x, -y, -z], [x, w, z, -y], [y, -z, w, x], [z, y, -x, w]])  # (.) * e
    sigma_delta = _spd(rng, 3, 1e-6)
    de = 0.5 * hminus[:, 1:]  # d([1, delta / 2] * e) / d delta
    sigma_e = de @ sigma_delta @ de.T
    assert np.abs(orientation_covariance(e, sigma_e) - sigma_delta).max() < 1e-15
    # any norm of the mean: the GMR mean of a quaternion is not unit
    assert np.abs(orientation_covariance(2.0 * e, 4.0 * sigma_e) - sigma_delta).max() < 1e-15


def test_a_world_covariance_gives_the_same_qp_whatever_the_tasks_weight_axes(talos):
    """The same command into a target-axes and a world-axes orientation task: the weights
    differ by the target's rotation (W_target = R^T W_world R) and the QP's solutions agree."""
    rng = np.random.default_rng(5)
    target = Q.exp(np.array([0.3, -0.2, 0.5]))
    covariance = _spd(rng, 3, 1e-3)
    command = TaskCommand(target, np.array([0.0, 0.1, -0.05]), covariance, scale=2.0)
    velocities = []
    for axes in ("target", "world"):
        hand = OrientationTask("left_tool", weight_axes=axes, gain=10.0)
        reach = PositionTask("right_tool", gain=10.0)
        posture = PostureTask(weight=1e-4)
        controller = Controller(talos, [hand, reach, posture], dt=0.002)
        reach.set_target_from_configuration(controller.model)
        reach.set_target(reach.target + 0.05)
        posture.set_target_from_configuration(controller.model)
        apply(command, hand)
        np.testing.assert_allclose(hand.target[:4], target, atol=1e-15)
        rotation = Q.to_matrix(target)
        expected = 2.0 * np.linalg.inv(covariance)
        if axes == "target":
            expected = rotation.T @ expected @ rotation
        np.testing.assert_allclose(hand.weight, expected, rtol=1e-9)
        result = controller.solve(talos.home)
        assert result.ok
        velocities.append(result.velocity)
    np.testing.assert_allclose(velocities[0], velocities[1], atol=1e-9)
    assert np.abs(velocities[0]).max() > 1e-3  # the tasks moved the robot


def test_apply_keeps_what_a_command_leaves_out(talos):
    task = PositionTask("left_tool", weight=3.0)
    apply(TaskCommand(target=np.array([0.4, 0.2, 0.9])), task)
    np.testing.assert_array_equal(task.target, [0.4, 0.2, 0.9])
    np.testing.assert_array_equal(task.weight, 3.0 * np.eye(3))  # no covariance: weight unchanged
    apply(TaskCommand(covariance=np.diag([1e-4, 4e-4, 1e-2])), task)
    np.testing.assert_allclose(task.weight, np.diag([1e4, 2.5e3, 1e2]))
    np.testing.assert_array_equal(task.target, [0.4, 0.2, 0.9])


def test_finite_and_bad_commands(talos):
    assert TaskCommand(np.zeros(3), np.zeros(3), np.eye(3)).finite()
    assert not TaskCommand(np.array([0.0, np.nan, 0.0])).finite()
    assert not TaskCommand(feedforward=np.array([np.inf, 0.0, 0.0])).finite()
    assert not TaskCommand(target=(np.zeros(3), np.array([1.0, 0.0, 0.0, np.nan]))).finite()
    hand = OrientationTask("left_tool")
    with pytest.raises(InputError, match="target first"):  # its axes carry the weight
        apply(TaskCommand(covariance=np.eye(3)), hand)
