"""Tests of tpgmm_wbc.geometry.se3: mink's numbers (its public SE3 as the reference), the
first-order property of jlog, and the sign-freedom of the quaternion."""

import numpy as np
import pytest
from mink.lie import SE3, SO3

from tpgmm_wbc.geometry import quaternion as Q
from tpgmm_wbc.geometry import se3

N = 300
TOL = 1e-12


@pytest.fixture
def poses():
    rng = np.random.default_rng(20240612)
    out = []
    for _ in range(N):
        q = Q.normalize(rng.normal(size=4))
        out.append(np.concatenate([q, rng.normal(size=3)]))
    return out


def same_pose(a, b, tol=TOL):
    """Poses equal up to the sign of the quaternion."""
    sign = 1.0 if a[:4] @ b[:4] >= 0 else -1.0
    return np.abs(a[:4] - sign * b[:4]).max() < tol and np.abs(a[4:] - b[4:]).max() < tol


def test_agrees_with_minks_se3(poses):
    for a, b in zip(poses[:-1], poses[1:]):
        relative = se3.inverse_multiply(a, b)
        assert same_pose(relative, (SE3(wxyz_xyz=a).inverse() @ SE3(wxyz_xyz=b)).wxyz_xyz)
        reference = SE3(wxyz_xyz=relative)
        assert np.abs(se3.log(relative) - reference.log()).max() < TOL
        assert np.abs(se3.jlog(relative) - reference.jlog()).max() < TOL
        error, jacobian = se3.log_jlog(relative)
        assert np.array_equal(error, se3.log(relative)) and np.array_equal(jacobian, se3.jlog(relative))
        assert np.abs(se3.adjoint(relative) - reference.adjoint()).max() < TOL
        assert same_pose(se3.inverse(relative), reference.inverse().wxyz_xyz)
        rotation = Q.to_matrix(a[:4])
        assert same_pose(
            se3.pose_from_matrix(rotation, a[4:]),
            SE3.from_rotation_and_translation(SO3.from_matrix(rotation), a[4:]).wxyz_xyz,
        )


def test_jlog_is_the_first_order_map_of_the_log(poses):
    rng = np.random.default_rng(3)
    for pose in poses[:50]:
        if np.linalg.norm(se3.log(pose)[3:]) > 3.0:  # keep away from the cut at pi
            continue
        xi = rng.normal(size=6) * 1e-6
        moved = (SE3(wxyz_xyz=pose) @ SE3.exp(xi)).wxyz_xyz
        change = se3.log(moved) - se3.log(pose)
        assert np.abs(change - se3.jlog(pose) @ xi).max() < 1e-10


def test_log_ignores_the_quaternion_sign(poses):
    for pose in poses[:50]:
        flipped = np.concatenate([-pose[:4], pose[4:]])
        assert np.abs(se3.log(flipped) - se3.log(pose)).max() < TOL
        assert np.abs(se3.jlog(flipped) - se3.jlog(pose)).max() < TOL
        assert np.linalg.norm(se3.log(pose)[3:]) <= np.pi + 1e-12


@pytest.mark.parametrize("theta", [1e-12, 2e-7, 2e-5, 1e-4, 1e-3, 1e-2, 3.14])
def test_small_and_large_rotations_follow_mink(theta):
    """mink's series thresholds and branches: e.g. jlog is the identity below theta^2 = 1e-10."""
    rng = np.random.default_rng(int(-np.log10(theta)))
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    pose = np.concatenate([[np.cos(theta / 2)], np.sin(theta / 2) * axis, rng.normal(size=3)])
    reference = SE3(wxyz_xyz=pose)
    assert np.abs(se3.log(pose) - reference.log()).max() < TOL
    assert np.abs(se3.jlog(pose) - reference.jlog()).max() < TOL
    if theta * theta < 1e-10:
        assert np.array_equal(se3.jlog(pose), np.eye(6))


def test_identity():
    identity = se3.pose_vector(np.zeros(3), Q.IDENTITY)
    assert np.array_equal(se3.log(identity), np.zeros(6)) and np.array_equal(se3.jlog(identity), np.eye(6))


def test_pose_vector_layout():
    assert np.array_equal(se3.pose_vector(np.array([4.0, 5, 6]), np.array([1.0, 0, 0, 0])), [1, 0, 0, 0, 4, 5, 6])


def test_compiled_kernels_equal_the_reference(poses):
    """se3_kernels (the fused tick's) give se3's relative pose and error bit for bit, and its
    jlog to rounding, including the zero rotation (identity) and tiny rotations (series)."""
    from tpgmm_wbc.geometry import se3_kernels as sk

    relative, error, jacobian = np.zeros(7), np.zeros(6), np.zeros((6, 6))
    rng = np.random.default_rng(8)
    cases = list(zip(poses[:-1], poses[1:]))
    for scale in (0.0, 1e-12, 1e-6, 1e-3):  # b = a exp(small twist)
        a = poses[0]
        b = (SE3(wxyz_xyz=a) @ SE3.exp(rng.normal(size=6) * scale)).wxyz_xyz
        cases.append((a, b))
    cases.append((poses[3], poses[3]))
    for a, b in cases:
        sk.inverse_multiply_into(a, b, relative)
        assert np.array_equal(relative, se3.inverse_multiply(a, b))
        sk.log_jlog_into(relative, error, jacobian)
        reference_error, reference_jlog = se3.log_jlog(relative)
        assert np.array_equal(error, reference_error)
        assert np.abs(jacobian - reference_jlog).max() < 1e-14
    sk.log_jlog_into(se3.inverse_multiply(poses[3], poses[3]), error, jacobian)
    assert np.array_equal(jacobian, np.eye(6))


def test_compiled_jlog_is_the_first_order_map_of_the_log(poses):
    """Finite differences of the compiled log along body twists equal its jlog."""
    from tpgmm_wbc.geometry import se3_kernels as sk

    rng = np.random.default_rng(9)
    error, moved_error, jacobian, scratch = np.zeros(6), np.zeros(6), np.zeros((6, 6)), np.zeros((6, 6))
    checked = 0
    for pose in poses[:60]:
        sk.log_jlog_into(pose, error, jacobian)
        if np.linalg.norm(error[3:]) > 3.0:  # keep away from the cut at pi
            continue
        for k in range(6):
            h = 1e-6
            xi = np.zeros(6)
            xi[k] = h
            plus = (SE3(wxyz_xyz=pose) @ SE3.exp(xi)).wxyz_xyz
            minus = (SE3(wxyz_xyz=pose) @ SE3.exp(-xi)).wxyz_xyz
            sk.log_jlog_into(plus, moved_error, scratch)
            column = moved_error.copy()
            sk.log_jlog_into(minus, moved_error, scratch)
            column = (column - moved_error) / (2 * h)
            assert np.abs(column - jacobian[:, k]).max() < 1e-7
        checked += 1
    assert checked > 20
    assert rng is not None
