"""The bimanual layout of thesis §4.3.2: frames, learning data, output split."""

import numpy as np
import pytest

from tpgmm_wbc.errors import InputError
from tpgmm_wbc.geometry import quaternion as Q
from tpgmm_wbc.learning import attractor as ds
from tpgmm_wbc.learning.tpgmm import TPGMM
from tpgmm_wbc.skills.bimanual import layout as bimanual


def hand_motion(t, phase=0.0):
    left = np.column_stack([0.4 + 0.1 * np.sin(t + phase), 0.2 + 0.05 * np.cos(t), 0.9 + 0.01 * t])
    right = np.column_stack([0.4 + 0.05 * np.sin(t), -0.2 + 0.03 * np.cos(t + phase), 0.8 + 0.02 * np.sin(2 * t)])
    e_l = Q.exp(np.column_stack([0.2 * np.sin(t), 0.1 * np.cos(t), 0.3 + 0.0 * t]))
    e_r = Q.exp(np.column_stack([0.1 * np.cos(t), 0.2 * np.sin(t + phase), -0.3 + 0.0 * t]))
    return left, e_l, right, e_r


def test_other_hand_frame_is_equation_4_3_2():
    rng = np.random.default_rng(0)
    xl, xr = rng.normal(size=3), rng.normal(size=3)
    el, er = Q.normalize(rng.normal(size=4)), Q.normalize(rng.normal(size=4))
    frame = bimanual.other_hand_frame(xl, el, xr, er)
    A = np.zeros((15, 15))
    A[0, 0] = 1.0
    A[1:4, 1:4], A[4:8, 4:8] = Q.to_matrix(er), Q.hplus(er)
    A[8:11, 8:11], A[11:15, 11:15] = Q.to_matrix(el), Q.hplus(el)
    np.testing.assert_allclose(frame.A, A, atol=1e-15)
    np.testing.assert_array_equal(frame.b, np.r_[0.0, xr, np.zeros(4), xl, np.zeros(4)])
    # Local data of the left hand in this frame: its pose relative to the right hand.
    local = frame.to_local(np.r_[0.0, xl, el, xr, er][None])[0]
    np.testing.assert_allclose(local[1:4], Q.to_matrix(er).T @ (xl - xr), atol=1e-14)
    np.testing.assert_allclose(local[4:8], Q.multiply(Q.conjugate(er), el), atol=1e-14)


def test_attractor_demonstration_rolls_back_to_the_demonstration():
    t = np.arange(0.0, 4.0, 0.01)
    left, e_l, right, e_r = hand_motion(t)
    demo = bimanual.attractor_demonstration(t, left, -e_l, right, e_r, [0.6, 0.0, 0.0], Q.IDENTITY)
    assert demo.data.shape == (t.size, 15) and len(demo.frames) == 2
    data = demo.data
    # The attractors, fed to the thesis's spring-dampers, give back the hands' motion.
    x, _ = ds.rollout_position(
        data[:, bimanual.LEFT_POSITION], left[0], (left[1] - left[0]) / 0.01, 0.01, ds.LEFT_ARM_KP, ds.LEFT_ARM_KV
    )
    assert np.abs(x - left).max() < 2e-3
    # The sign was aligned to the identity's hemisphere and kept continuous.
    e = data[:, bimanual.LEFT_ORIENTATION]
    assert e[0] @ Q.IDENTITY > 0 and (np.sum(e[1:] * e[:-1], axis=1) > 0).all()
    one_frame = bimanual.attractor_demonstration(
        t, left, e_l, right, e_r, [0.6, 0, 0], Q.IDENTITY, with_other_hand=False
    )
    assert len(one_frame.frames) == 1


@pytest.mark.parametrize("axes", ["world", "local"])
def test_tangent_covariance_matches_sampling(axes):
    rng = np.random.default_rng(1)
    mu = 1.3 * Q.normalize(rng.normal(size=4))
    m = rng.normal(size=(4, 4)) * 1e-3
    sigma = m @ m.T
    samples = Q.normalize(rng.multivariate_normal(mu, sigma, size=200_000))
    e_hat = mu / np.linalg.norm(mu)
    relative = Q.multiply(samples, Q.conjugate(e_hat)) if axes == "world" else Q.multiply(Q.conjugate(e_hat), samples)
    empirical = np.cov((2.0 * Q.log(relative)).T)
    closed = Q.tangent_covariance(mu, sigma, axes)
    np.testing.assert_allclose(closed, empirical, atol=0.02 * np.abs(closed).max())
    # The radial direction (the norm) carries no rotation.
    np.testing.assert_allclose(Q.tangent_covariance(mu, np.outer(mu, mu), axes), 0.0, atol=1e-12)


def test_split_output_normalises_and_picks_the_nearest_sign():
    rng = np.random.default_rng(2)
    mean = rng.normal(size=14)
    cov = np.eye(14) * 1e-4
    left, right = bimanual.split_output(mean, cov, reference=(-mean[3:7], mean[10:14]))
    np.testing.assert_allclose(np.linalg.norm(left.orientation), 1.0)
    assert left.orientation @ mean[3:7] < 0 and right.orientation @ mean[10:14] > 0
    np.testing.assert_array_equal(left.position, mean[:3])
    np.testing.assert_array_equal(right.position_covariance, cov[7:10, 7:10])


def test_non_uniform_sampling_is_refused():
    poses = [np.zeros((3, 3)), np.tile(Q.IDENTITY, (3, 1))] * 2
    with pytest.raises(InputError, match="time"):
        bimanual.attractor_demonstration(np.r_[0.0, 0.1, 0.3], *poses, [0, 0, 0], Q.IDENTITY)


def test_bimanual_model_learns_and_reproduces():
    t = np.arange(0.0, 4.0, 0.02)
    demos = []
    for phase in (0.0, 0.2, 0.4):
        left, e_l, right, e_r = hand_motion(t, phase)
        demos.append(bimanual.attractor_demonstration(t, left, e_l, right, e_r, [0.6, 0, 0], Q.IDENTITY))
    from tpgmm_wbc.learning.demonstration import Dataset

    dataset = Dataset(demos)
    model = TPGMM.fit(dataset.local_data(), 5, reg=1e-5, max_iter=1000)  # converges (no ConvergenceWarning)
    demo = dataset[1]
    result = model.regress(demo.frames, demo.time)
    error = np.abs(result.mean[:, :3] - demo.data[:, bimanual.LEFT_POSITION])
    assert np.sqrt(np.mean(error**2)) < 0.01
