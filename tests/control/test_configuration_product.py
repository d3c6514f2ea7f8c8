"""Reproduction in configuration space (thesis ch. 5): each frame's candidate joint Gaussian
``(q_hat_j, Sigma_j)`` is a posture task weighted by its precision; one QP step then lands on
the Gaussian product ``(sum Lambda_j)^-1 sum Lambda_j q_hat_j`` (no limit active), and stays
within the joint limits when the product lies outside them."""

import numpy as np
import pytest

from tpgmm_wbc.control import ConfigurationLimit, Controller, PostureTask
from tpgmm_wbc.geometry import quaternion as quat
from tpgmm_wbc.learning import jacobian_frames as jf
from tpgmm_wbc.robots import load_robot

DT = 0.002


@pytest.fixture(scope="module")
def g1():
    return load_robot("g1", base="fixed")


def _frames(robot, rng):
    """A joint-space frame (5.13) and an absolute-pose frame (5.14) of the left hand, with
    learned-looking Gaussians; the pose frame's joint covariance has rank 6."""
    kin = robot.kinematics("pinocchio")
    q = robot.home + 0.1 * rng.standard_normal(robot.home.size)
    kin.update(q)
    pose = kin.frame_pose("left_hand")
    n = q.size
    a = rng.standard_normal((n, n))
    joint = (q + 0.05 * rng.standard_normal(n), 1e-3 * (a @ a.T / n + 0.1 * np.eye(n)))
    A, b = jf.absolute_pose(kin.frame_jacobian("left_hand"), pose.position, pose.quaternion, q)
    mu = np.r_[
        pose.position + [0.02, -0.01, 0.01], quat.multiply(quat.exp(np.array([0.0, 0.02, 0.0])), pose.quaternion)
    ]
    sigma = np.diag([1e-5] * 3 + [1e-4] * 4)
    candidate = jf.configuration_gaussian(A, b, mu, sigma)
    A0, b0 = jf.joint_space(n)
    return q, [jf.configuration_gaussian(A0, b0, *joint), candidate]


def _qp(robot, frames, limits=()):
    tasks = []
    for k, (mean, covariance) in enumerate(frames):
        task = PostureTask(list(robot.joint_names), gain=1.0 / DT, name=f"frame_{k}")  # reaches it in one tick
        task.set_target(mean)
        task.set_weight(np.linalg.pinv(covariance, hermitian=True, rcond=1e-10))
        tasks.append(task)
    return Controller(robot, tasks, list(limits), dt=DT, solver="daqp", damping=1e-12)


def test_one_qp_step_is_the_gaussian_product(g1):
    rng = np.random.default_rng(0)
    q, frames = _frames(g1, rng)
    assert np.linalg.matrix_rank(frames[1][1], tol=1e-12) == 6
    precisions = [np.linalg.pinv(c, hermitian=True, rcond=1e-10) for _, c in frames]
    product = np.linalg.solve(sum(precisions), sum(p @ m for p, (m, _) in zip(precisions, frames)))
    result = _qp(g1, frames).solve(q)
    assert result.ok, result.message
    assert np.abs(q + result.velocity * DT - product).max() < 1e-9


def test_the_product_is_bounded_by_the_joint_limits(g1):
    rng = np.random.default_rng(1)
    q, frames = _frames(g1, rng)
    lower, upper = g1.kinematics("pinocchio").joint_limits().lower, g1.kinematics("pinocchio").joint_limits().upper
    beyond = frames[0][0].copy()
    beyond[3] = upper[3] + 0.3  # the joint frame asks past a limit
    frames[0] = (beyond, frames[0][1])
    result = _qp(g1, frames, [ConfigurationLimit(gain=1.0)]).solve(q)
    assert result.ok, result.message
    reached = q + result.velocity * DT
    assert (reached <= upper + 1e-9).all() and (reached >= lower - 1e-9).all()
    assert reached[3] == pytest.approx(upper[3], abs=1e-6)  # held at the limit
