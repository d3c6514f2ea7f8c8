"""The per-tick reproduction equals the general one; pose frames two ways."""

import numpy as np
import pytest

from tpgmm_wbc.errors import InputError, NonFiniteError, QuaternionError, ShapeError
from tpgmm_wbc.geometry import quaternion as Q
from tpgmm_wbc.learning.online import OnlineTPGMR
from tpgmm_wbc.learning.pose_frames import PoseFrameBuilder, pose_task_parameters
from tpgmm_wbc.learning.tpgmm import TPGMM, local_data


@pytest.fixture(scope="module")
def bimanual_model():
    """A 15-D model of two hand poses seen from 'the other hand' and a fixed object."""
    rng = np.random.default_rng(0)
    per_frame = [[], []]
    for _ in range(3):
        t = np.linspace(0.0, 4.0, 200)
        left = np.column_stack([0.4 + 0.1 * np.sin(t), 0.2 + 0.02 * t, 0.9 + 0.0 * t]) + rng.normal(0, 0.01, 3)
        right = left + np.column_stack([0.0 * t, -0.4 + 0.05 * np.sin(t), -0.1 + 0.0 * t])
        e_l = Q.exp(np.column_stack([0.2 * np.sin(t), 0.1 * np.cos(t), 0.3 + 0.0 * t]))
        e_r = Q.exp(np.column_stack([0.1 * np.cos(t), 0.2 * np.sin(t), -0.3 + 0.0 * t]))
        data = np.column_stack([t, left, e_l, right, e_r])
        other = pose_task_parameters(np.stack([right, left], 1), np.stack([e_r, e_l], 1))
        obj_q = np.tile(Q.exp(np.array([0.0, 0.0, rng.uniform(-0.3, 0.3)])), (200, 2, 1))
        obj = pose_task_parameters(np.tile(rng.normal([0.5, 0, 0], 0.05), (200, 2, 1)), obj_q)
        for j, x in enumerate(local_data(data, [other, obj])):
            per_frame[j].append(x)
    return TPGMM.fit([np.concatenate(x) for x in per_frame], 5, reg=1e-5, max_iter=200)


def random_poses(rng, n_frames=2):
    return rng.normal(size=(n_frames, 2, 3)), Q.normalize(rng.normal(size=(n_frames, 2, 4)))


def test_pose_frame_builder_equals_pose_task_parameters():
    rng = np.random.default_rng(1)
    p, q = random_poses(rng, 5)
    A, b = PoseFrameBuilder(2).build(p, q)
    for j in range(5):
        frame = pose_task_parameters(p[j], q[j])
        np.testing.assert_allclose(A[j], frame.A, atol=1e-15)
        np.testing.assert_array_equal(b[j], frame.b)
        np.testing.assert_allclose(frame.A @ frame.A_pinv, np.eye(15), atol=1e-14)


def test_pose_frame_maps_local_poses_by_the_frame():
    rng = np.random.default_rng(2)
    p, q = random_poses(rng, 1)
    frame = pose_task_parameters(p[0], q[0])
    x_local, e_local = rng.normal(size=3), Q.normalize(rng.normal(size=4))
    xi = frame.A @ np.r_[1.5, x_local, e_local, x_local, e_local] + frame.b
    np.testing.assert_allclose(xi[1:4], Q.to_matrix(q[0, 0]) @ x_local + p[0, 0], atol=1e-14)
    np.testing.assert_allclose(xi[4:8], Q.multiply(q[0, 0], e_local), atol=1e-14)
    assert xi[0] == 1.5


@pytest.mark.parametrize("t", [0.05, 1.7, 3.9])
def test_online_step_equals_general_regression(bimanual_model, t):
    rng = np.random.default_rng(3)
    p, q = random_poses(rng)
    frames = [pose_task_parameters(p[j], q[j]) for j in range(2)]
    want = bimanual_model.regress(frames, np.array([[t]]))
    A, b = PoseFrameBuilder(2).build(p, q)
    mean, cov = OnlineTPGMR(bimanual_model).step(np.swapaxes(A, -1, -2), b, [t])
    np.testing.assert_allclose(mean, want.mean[0], atol=1e-10)
    np.testing.assert_allclose(cov, want.covariance[0], rtol=1e-7, atol=1e-12 * np.abs(cov).max())


def test_a_batch_of_models_equals_each_model_alone(bimanual_model):
    """Two models (here: the fixture and a copy with other means), each with its own frames
    and input, reproduced together give what each gives alone."""
    other = TPGMM(bimanual_model.priors, [m + 0.05 for m in bimanual_model.means], bimanual_model.covariances)
    rng = np.random.default_rng(7)
    frames = [PoseFrameBuilder(2).build(*random_poses(rng)) for _ in range(2)]
    W = np.stack([np.swapaxes(A, -1, -2) for A, _ in frames])
    b = np.stack([b for _, b in frames])
    means, covs = OnlineTPGMR([bimanual_model, other]).step(W, b, [[0.7], [2.9]])
    assert means.shape == (2, 14) and covs.shape == (2, 14, 14)
    for i, (model, t) in enumerate(((bimanual_model, 0.7), (other, 2.9))):
        mean, cov = OnlineTPGMR(model).step(W[i], b[i], [t])
        np.testing.assert_allclose(means[i], mean, atol=1e-12)
        np.testing.assert_allclose(covs[i], cov, rtol=1e-10, atol=1e-14 * np.abs(cov).max())


def test_a_batch_needs_models_of_one_structure(bimanual_model):
    fewer = TPGMM.fit([x[:, :15] for x in [np.random.default_rng(8).normal(size=(60, 15))] * 2], 2, reg=1e-3)
    with pytest.raises(InputError, match=r"model\[1\]"):
        OnlineTPGMR([bimanual_model, fewer])
    with pytest.raises(InputError, match="sequence"):
        OnlineTPGMR([])
    regressor = OnlineTPGMR([bimanual_model, bimanual_model])
    A, b = PoseFrameBuilder(2).build(*random_poses(np.random.default_rng(9)))
    with pytest.raises(ShapeError, match="A_pinv"):
        regressor.step(A, b, [1.0])  # one model's frames for a batch of two


def test_online_bad_input(bimanual_model):
    regressor = OnlineTPGMR(bimanual_model)
    A, b = PoseFrameBuilder(2).build(*random_poses(np.random.default_rng(4)))
    with pytest.raises(ShapeError, match="A_pinv"):
        regressor.step(A[:1], b[:1], [1.0])
    bad = b.copy()
    bad[0, 3] = np.nan
    with pytest.raises(InputError, match="finite"):
        regressor.step(A, bad, [1.0])
    with pytest.raises(NonFiniteError):
        regressor.step(A, b + 1e200, [1.0])  # overflows: an error, never a silent zero
    p, q = random_poses(np.random.default_rng(5))
    with pytest.raises(InputError, match="unit quaternions"):
        PoseFrameBuilder(2).build(p, 2 * q)
    with pytest.raises(QuaternionError, match="orientations"):
        pose_task_parameters(p[0], 2 * q[0])


def test_rigid_motion_of_the_scene_moves_the_bimanual_reproduction(bimanual_model):
    """Moving every frame by one rigid motion (R_g, p_g) moves the reproduced positions
    by it and pre-multiplies the reproduced orientations by q_g (4.2–4.5)."""
    rng = np.random.default_rng(6)
    p, q = random_poses(rng)
    q_g = Q.normalize(rng.normal(size=4))
    R_g, p_g = Q.to_matrix(q_g), rng.normal(size=3)
    moved_p = p @ R_g.T + p_g
    moved_q = Q.multiply(q_g, q)
    t = np.array([[1.3]])
    base = bimanual_model.regress([pose_task_parameters(p[j], q[j]) for j in range(2)], t).mean[0]
    moved = bimanual_model.regress([pose_task_parameters(moved_p[j], moved_q[j]) for j in range(2)], t).mean[0]
    for s in (0, 7):  # left and right hand blocks of [x, e]
        np.testing.assert_allclose(moved[s : s + 3], R_g @ base[s : s + 3] + p_g, atol=1e-8)
        np.testing.assert_allclose(moved[s + 3 : s + 7], Q.multiply(q_g, base[s + 3 : s + 7]), atol=1e-8)
