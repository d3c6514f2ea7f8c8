"""TP-GMM: invariance, reproduction of demonstrations, the product's information form,
the two GMR orders, and bad input."""

import numpy as np
import pytest

from tpgmm_wbc.errors import DegenerateDataError, NonFiniteError, ShapeError, SingularMatrixError
from tpgmm_wbc.learning import gaussian
from tpgmm_wbc.learning.task_parameters import TaskParameters
from tpgmm_wbc.learning.tpgmm import TPGMM, local_data
from tpgmm_wbc.scenarios.two_frames import FramePose, make_demonstrations, task_parameters


@pytest.fixture(scope="module")
def dataset():
    return make_demonstrations(n_demos=8, n_steps=200, seed=0)


@pytest.fixture(scope="module")
def model(dataset):
    return TPGMM.fit(dataset.local_data(), 4, reg=1e-3)


def rotation(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def moved(frame: TaskParameters, R, p):
    """The frame after the rigid motion x -> R x + p of the plane."""
    G = np.eye(3)
    G[1:, 1:] = R
    return TaskParameters(G @ frame.A, G @ frame.b + np.r_[0.0, p])


def test_rigid_motion_of_all_frames_moves_the_reproduction_rigidly(model):
    frames = [task_parameters(FramePose((0.1, -0.1), 0.3)), task_parameters(FramePose((1.1, 0.4), -0.4))]
    R, p = rotation(2.1), np.array([3.0, -1.5])
    t = np.linspace(0.0, 2.0, 100)
    base = model.regress(frames, t)
    after = model.regress([moved(f, R, p) for f in frames], t)
    np.testing.assert_allclose(after.mean, base.mean @ R.T + p, atol=1e-8)
    np.testing.assert_allclose(after.covariance, R @ base.covariance @ R.T, atol=1e-10)
    per_frame = model.regress_per_frame([moved(f, R, p) for f in frames], t)
    np.testing.assert_allclose(per_frame.mean, model.regress_per_frame(frames, t).mean @ R.T + p, atol=1e-8)


def test_reproduction_with_own_frames_lands_close_to_the_demonstration(model, dataset):
    def rmse(a, b):
        return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=1))))

    for m, demo in enumerate(dataset):
        result = model.regress(demo.frames, demo.time)
        own = rmse(result.mean, demo.data[:, 1:])
        # The paths are ~1.2 m long; the frames disagree most in the middle.
        assert own < 0.08
        # The frames, not an average motion, decide: every other demonstration is farther.
        others = [rmse(result.mean, other.data[:, 1:]) for n, other in enumerate(dataset) if n != m]
        assert own < 0.7 * min(others)


def test_product_in_information_form_equals_moment_form(model):
    frames = [task_parameters(FramePose((0.0, 0.2), 0.1)), task_parameters(FramePose((1.0, 0.0), 0.5))]
    svd_frames = [TaskParameters(f.A, f.b) for f in frames]  # pseudo-inverse computed, not given
    transformed = model.transform(frames)
    want_mean, want_cov = gaussian.product(
        np.stack([m for m, _ in transformed], -2), np.stack([c for _, c in transformed], -3)
    )
    for fr in (frames, svd_frames):
        mean, cov = model.product(fr, reg=0.0)
        np.testing.assert_allclose(mean, want_mean, atol=1e-10)
        np.testing.assert_allclose(cov, want_cov, atol=1e-12)


@pytest.mark.parametrize("rank_deficient", ["tall", "square"])
def test_rank_deficient_frame_precision_is_the_pseudo_inverse(rank_deficient):
    rng = np.random.default_rng(4)
    if rank_deficient == "tall":  # 4x3 of rank 3: a local space smaller than the global one
        A = rng.normal(size=(4, 3))
    else:  # 4x4 of rank 2
        A = rng.normal(size=(4, 2)) @ rng.normal(size=(2, 4))
    d = A.shape[1]
    m = rng.normal(size=(3, d, d))
    covs = m @ np.swapaxes(m, -1, -2) + 0.2 * np.eye(d)
    means = rng.normal(size=(3, d))
    frame = TaskParameters(A, rng.normal(size=4))
    precision, information = frame.information(means, covs)
    mean_g, cov_g = frame.transform(means, covs)
    want = np.linalg.pinv(cov_g, rcond=1e-10, hermitian=True)
    np.testing.assert_allclose(precision, want, atol=1e-8 * np.abs(want).max())
    np.testing.assert_allclose(information, np.einsum("kij,kj->ki", want, mean_g), atol=1e-8 * np.abs(want).max())


def test_product_with_a_rank_deficient_frame_stays_defined():
    # Frame 2 constrains only the first coordinate: the product must take the other
    # coordinate from frame 1 alone.
    priors, means, covs = (
        np.array([1.0]),
        [np.zeros((1, 2)), np.zeros((1, 1))],
        [np.eye(2)[None] * 0.5, np.eye(1)[None] * 0.1],
    )
    model = TPGMM(priors, means, covs)
    f1 = TaskParameters(np.eye(2), np.array([1.0, 2.0]))
    f2 = TaskParameters(np.array([[1.0], [0.0]]), np.array([3.0, 0.0]))
    mean, cov = model.product([f1, f2], reg=0.0)
    # coordinate 0: N(1, .5) * N(3, .1) -> var 1/12, mean (1/.5 + 3/.1) / 12; coordinate 1 untouched.
    np.testing.assert_allclose(mean[0], [(2.0 + 30.0) / 12.0, 2.0], atol=1e-12)
    np.testing.assert_allclose(cov[0], np.diag([1.0 / 12.0, 0.5]), atol=1e-12)


def test_per_frame_gmr_with_one_frame_equals_product_first(dataset):
    model1 = TPGMM.fit([dataset.local_data()[0]], 4, reg=1e-4)
    frame = [task_parameters(FramePose((0.3, -0.2), 0.7))]
    t = np.linspace(0.0, 2.0, 50)
    a = model1.regress(frame, t)
    b = model1.regress_per_frame(frame, t)
    np.testing.assert_allclose(b.mean, a.mean, atol=1e-8)
    np.testing.assert_allclose(b.covariance, a.covariance, atol=1e-8)


def test_per_frame_gmr_keeps_each_frames_objective(model):
    frames = [task_parameters(FramePose((0.0, 0.0), 0.2)), task_parameters(FramePose((1.0, 0.3), -0.2))]
    t = np.linspace(0.0, 2.0, 40)
    out = model.regress_per_frame(frames, t)
    both = model.regress(frames, t)
    assert np.isfinite(out.mean).all() and not np.allclose(out.mean, both.mean, atol=1e-4)
    precision = sum(out.frame_precisions)
    np.testing.assert_allclose(np.linalg.inv(precision), out.covariance, rtol=1e-6, atol=1e-12)
    for cov, prec in zip(out.frame_covariances, out.frame_precisions):
        np.testing.assert_allclose(cov @ prec, np.broadcast_to(np.eye(2), cov.shape), atol=1e-8)


def test_per_step_frames_equal_static_frames_when_constant(model):
    pose = [FramePose((0.0, 0.1), 0.3), FramePose((1.2, 0.2), -0.1)]
    t = np.linspace(0.0, 2.0, 30)
    static = model.regress([task_parameters(p) for p in pose], t)
    steps = model.regress([task_parameters(p, n_steps=30) for p in pose], t)
    np.testing.assert_allclose(steps.mean, static.mean, atol=1e-12)
    np.testing.assert_allclose(steps.covariance, static.covariance, atol=1e-12)


def test_bad_input_raises_named_errors(model, dataset):
    frames = [task_parameters(FramePose((0.0, 0.0), 0.0))] * 2
    with pytest.raises(ShapeError, match="frames"):
        model.regress(frames[:1], np.linspace(0, 1, 5))
    locals_ = dataset.local_data()
    with pytest.raises(ShapeError, match=r"local_data\[1\]"):
        TPGMM.fit([locals_[0], locals_[1][:-1]], 3)
    with pytest.raises(NonFiniteError, match=r"frame.A"):
        TaskParameters(np.full((3, 3), np.nan), np.zeros(3))
    with pytest.raises(ShapeError, match=r"frame.b"):
        TaskParameters(np.eye(3), np.zeros(2))
    singular = TaskParameters(np.repeat(np.diag([1.0, 1.0, 0.0])[None], 3, 0), np.zeros((3, 3)), name="bottle")
    with pytest.raises(SingularMatrixError, match=r"bottle.A"):
        local_data(np.zeros((3, 3)), [singular])
    with pytest.raises(ShapeError, match="x_in"):
        model.regress([task_parameters(FramePose((0, 0), 0), n_steps=5)] * 2, np.linspace(0, 1, 4))


def test_tpgmm_em_is_monotone_and_bit_reproducible(dataset):
    locals_ = dataset.local_data()
    model = TPGMM.fit(locals_, 4, reg=1e-4, n_iter=40)
    # With a regulariser EM maximises the log-likelihood plus the regulariser's log-prior.
    objective = np.array(model.fit_result.objective)
    assert np.diff(objective).min() >= -1e-12 * np.abs(objective).max()
    plain = np.array(TPGMM.fit(locals_, 4, reg=0.0, n_iter=40).fit_result.log_likelihood)
    assert np.diff(plain).min() >= -1e-12 * np.abs(plain).max() and plain[-1] > plain[0]
    start = TPGMM.fit(locals_, 4, init="kmeans", seed=1, n_iter=0)
    a = TPGMM.fit(locals_, 4, init=start, n_iter=6)
    b = TPGMM.fit(locals_, 4, init=start, n_iter=6)
    for j in range(2):
        np.testing.assert_array_equal(a.means[j], b.means[j])
        np.testing.assert_array_equal(a.covariances[j], b.covariances[j])
    again = TPGMM.fit([x.copy() for x in locals_], 4, reg=1e-4, n_iter=40)
    np.testing.assert_array_equal(again.means[1], model.means[1])


def test_tpgmm_bad_training_data(dataset):
    locals_ = dataset.local_data()
    bad = locals_[1].copy()
    bad[10, 2] = np.inf
    with pytest.raises(NonFiniteError, match=r"local_data\[1\]"):
        TPGMM.fit([locals_[0], bad], 3)
    with pytest.raises(DegenerateDataError, match=r"local_data\[0\]"):
        TPGMM.fit([x[:3] for x in locals_], 4)
    with pytest.raises(ShapeError, match="reg"):
        TPGMM.fit(locals_, 3, reg=[1e-4])
