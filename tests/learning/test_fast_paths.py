"""The faster paths of the learning code against their straightforward numpy references."""

import numpy as np
import pytest

from tpgmm_wbc.learning.em import check_regulariser, expectation, fit_em
from tpgmm_wbc.learning.initialization import kmeans, time_bins
from tpgmm_wbc.learning.mixture import EMData, second_order_features, second_order_features_reference


def bimanual_like(rng, n=3200):
    """Two frames of 15-D centred data (time + two poses), as a bimanual fit sees them."""
    t = np.linspace(0.0, 8.0, n)
    smooth = np.column_stack([np.sin((k + 1) * 0.3 * t + k) for k in range(14)])
    frames = [np.column_stack([t, smooth + rng.normal(0.0, 0.01, (n, 14))]) for _ in range(2)]
    return [x - x.mean(axis=0) for x in frames]


@pytest.mark.parametrize("dim", [1, 2, 8, 15])
def test_second_order_features_equal_the_gathered_products(dim):
    x = np.random.default_rng(dim).normal(size=(317, dim))
    expected = second_order_features_reference(x)
    assert np.array_equal(second_order_features(x), expected)
    out = np.empty((expected.shape[1], 317)).T  # column-major, as EMData passes it
    second_order_features(x, out=out)
    assert np.array_equal(out, expected)


def test_em_data_holds_the_data_and_the_reference_features():
    data = bimanual_like(np.random.default_rng(0))
    prepared = EMData(data)
    for j, x in enumerate(data):
        assert np.array_equal(prepared.frame(j), x)
        assert np.array_equal(prepared.stacked[:, prepared.f_slices[j]], second_order_features_reference(x))


def test_initialisations_take_the_prepared_data():
    data = bimanual_like(np.random.default_rng(1), n=800)
    regs = [check_regulariser(1e-5, 15)] * 2
    prepared = EMData(data)
    for init in (lambda d: time_bins(d, 10, regs), lambda d: kmeans(d, 10, regs, seed=3)):
        a, b = init(data), init(prepared)
        assert np.array_equal(a.priors, b.priors)
        for x, y in zip(a.means + a.covariances, b.means + b.covariances):
            assert np.array_equal(x, y)


def test_em_on_the_prepared_data_is_em_on_the_arrays():
    data = bimanual_like(np.random.default_rng(2), n=800)
    regs = [check_regulariser(1e-5, 15)] * 2
    start = time_bins(data, 10, regs)
    a = fit_em(data, start, regs, n_iter=5).parameters
    b = fit_em(EMData(data), start, regs, n_iter=5).parameters
    for x, y in zip(a.means + a.covariances, b.means + b.covariances):
        np.testing.assert_allclose(y, x, rtol=0.0, atol=1e-12 * np.abs(x).max())
    resp, log_p, _ = expectation(EMData(data), b, regs)
    assert resp.shape == (800, 10) and np.isfinite(log_p).all()


# ---------------------------------------------------------------- OnlineTPGMR.step_moving


@pytest.fixture(scope="module")
def arm_models():
    """The two arms' 8-D marginals of a bimanual TP-GMM (P = 2: other hand, object), K = 10."""
    from tpgmm_wbc.geometry import quaternion as Q
    from tpgmm_wbc.learning.pose_frames import pose_task_parameters
    from tpgmm_wbc.learning.tpgmm import TPGMM, local_data
    from tpgmm_wbc.skills.bimanual.skill import SIDES, arm_model, without_pose_coupling

    rng = np.random.default_rng(0)
    per_frame = [[], []]
    for _ in range(4):
        t = np.linspace(0.0, 8.0, 400)
        phase = rng.uniform(0, 0.5)
        left = np.column_stack([0.4 + 0.1 * np.sin(t + phase), 0.2 + 0.05 * np.cos(2 * t), 0.9 + 0.02 * t])
        right = left + np.column_stack([0.0 * t, -0.4 + 0.05 * np.sin(t), -0.2 + 0.0 * t])
        e_l = Q.exp(np.column_stack([0.2 * np.sin(t), 0.1 * np.cos(t), 0.3 + 0.0 * t]))
        e_r = Q.exp(np.column_stack([0.1 * np.cos(t), 0.2 * np.sin(t + phase), -0.3 + 0.0 * t]))
        data = np.column_stack([t, left, e_l, right, e_r])
        other = pose_task_parameters(np.stack([right, left], 1), np.stack([e_r, e_l], 1))
        obj_q = np.tile(Q.exp(np.array([0.0, 0.0, rng.uniform(-0.3, 0.3)])), (400, 2, 1))
        obj = pose_task_parameters(np.tile(rng.normal([0.5, 0, 0], 0.05), (400, 2, 1)), obj_q)
        for j, x in enumerate(local_data(data, [other, obj])):
            per_frame[j].append(x)
    model = TPGMM.fit([np.concatenate(x) for x in per_frame], 10, reg=1e-5, n_iter=60)
    return model, [without_pose_coupling(arm_model(model, side)) for side in SIDES]


def arm_frames(rng):
    """Both arms' frames ``(2 arms, 2 frames, 8, 8)`` and origins: the other hand, the object."""
    from tpgmm_wbc.geometry import quaternion as Q
    from tpgmm_wbc.learning.pose_frames import PoseFrameBuilder

    p = np.array([[0.5, -0.2, 1.0], [0.5, 0.2, 1.0]]) + rng.normal(0.0, 0.02, (2, 3))
    q = Q.normalize(np.array([[1.0, 0.1, -0.1, 0.2], [1.0, -0.1, 0.2, 0.1]]) + rng.normal(0.0, 0.05, (2, 4)))
    obj = PoseFrameBuilder(1).build(np.array([[[0.5, 0.0, 0.0]]]), Q.exp(np.array([[[0.0, 0.0, 0.1]]])))
    other = PoseFrameBuilder(1).build(p[::-1, None], q[::-1, None])
    W = np.stack([np.swapaxes(np.stack([other[0][i], obj[0][0]]), -1, -2) for i in range(2)])
    b = np.stack([np.stack([other[1][i], obj[1][0]]) for i in range(2)])
    return W, b


def relative_error(reference, value):
    return float(np.abs(value - reference).max() / np.abs(reference).max())


@pytest.mark.parametrize("t", [0.0, 0.37, 2.0, 4.44, 7.9, 8.0])
def test_step_moving_equals_step(arm_models, t):
    """The fixed-frame fast path (one Cholesky factorisation) against step (LU solves and
    inverses), for the batch of both arms and for one arm alone."""
    from tpgmm_wbc.learning.online import OnlineTPGMR

    _, arms = arm_models
    W, b = arm_frames(np.random.default_rng(int(10 * t)))
    batch = OnlineTPGMR(arms)
    batch.fix_frames(W[:, 1:], b[:, 1:])
    want = batch.step(W, b, [[t], [t]])
    got = batch.step_moving(W[:, :1], b[:, :1], [[t], [t]])
    # Means to 1e-12; covariances to 1e-11: (3.46) sums the components' covariances and the
    # spread of their means, whose rounding differs between the two factorisations by a few
    # 1e-12 of the largest entry (measured up to 1.6e-12, depending on the BLAS's order).
    assert relative_error(want[0], got[0]) < 1e-12 and relative_error(want[1], got[1]) < 1e-11
    one = OnlineTPGMR(arms[0])
    one.fix_frames(W[0, 1:], b[0, 1:])
    mean, cov = one.step_moving(W[0, :1], b[0, :1], [t])
    assert relative_error(want[0][0], mean) < 1e-12 and relative_error(want[1][0], cov) < 1e-11


def test_step_moving_far_inputs_and_bad_input_go_as_step(arm_models):
    from tpgmm_wbc.errors import InputError, ShapeError
    from tpgmm_wbc.learning.online import OnlineTPGMR

    _, arms = arm_models
    W, b = arm_frames(np.random.default_rng(1))
    regressor = OnlineTPGMR(arms)
    with pytest.raises(InputError, match="fix_frames"):
        regressor.step_moving(W[:, :1], b[:, :1], [[1.0], [1.0]])
    regressor.fix_frames(W[:, 1:], b[:, 1:])
    for t in (-1e6, 1e5, 1e9):  # beyond NEAR, or in the far field: step's path
        want, got = regressor.step(W, b, [[t], [t]]), regressor.step_moving(W[:, :1], b[:, :1], [[t], [t]])
        for reference, value in zip(want, got):
            np.testing.assert_array_equal(value, reference)
    with pytest.raises(ShapeError, match="A_pinv"):
        regressor.step_moving(W, b, [[1.0], [1.0]])
    bad = b[:, :1].copy()
    bad[0, 0, 2] = np.nan
    with pytest.raises(InputError, match="finite"):
        regressor.step_moving(W[:, :1], bad, [[1.0], [1.0]])


def test_pose_frame_builder_order_permutes_rows():
    from tpgmm_wbc.geometry import quaternion as Q
    from tpgmm_wbc.learning.pose_frames import PoseFrameBuilder

    rng = np.random.default_rng(4)
    p, q = rng.normal(size=(3, 2, 3)), Q.normalize(rng.normal(size=(3, 2, 4)))
    order = np.r_[1:15, 0]
    A, b = PoseFrameBuilder(2).build(p, q)
    A_o, b_o = PoseFrameBuilder(2, order=order).build(p, q)
    np.testing.assert_array_equal(A_o, A[:, order])
    np.testing.assert_array_equal(b_o, b[:, order])


def test_both_hand_targets_at_once_equal_each_hand_alone():
    from tpgmm_wbc.geometry import quaternion as Q
    from tpgmm_wbc.skills.bimanual.layout import hand_target_of_checked, hand_targets_of_checked

    rng = np.random.default_rng(5)
    means = np.column_stack([rng.normal(size=(2, 3)), 0.9 * Q.normalize(rng.normal(size=(2, 4)))])
    root = rng.normal(size=(2, 7, 7))
    covariances = root @ np.swapaxes(root, -1, -2) * 1e-4
    references = Q.normalize(rng.normal(size=(2, 4)))
    both = hand_targets_of_checked(means, covariances, references)
    for target, mean, covariance, reference in zip(both, means, covariances, references):
        alone = hand_target_of_checked(mean, covariance, float(np.linalg.norm(mean[3:])), reference)
        for field in ("position", "orientation", "position_covariance", "orientation_covariance"):
            np.testing.assert_allclose(getattr(target, field), getattr(alone, field), rtol=1e-12, atol=1e-15)


def test_scalar_input_conditioning_equals_the_factorisation(arm_models):
    """GMR's conditioning of a per-input mixture on a scalar input (elementwise) against the
    Cholesky factorisation and inverse of every 1 x 1 block, on an 800-step product."""
    from tpgmm_wbc.learning.gmr import _conditioning, _conditioning_reference
    from tpgmm_wbc.learning.pose_frames import pose_task_parameters

    model, _ = arm_models
    rng = np.random.default_rng(6)
    t = np.linspace(0.0, 8.0, 800)
    p = np.stack([np.column_stack([0.5 + 0.0 * t, -0.2 + 0.01 * np.sin(t), 1.0 + 0.0 * t])] * 2, 1)
    q = np.tile(np.array([1.0, 0.0, 0.0, 0.0]), (800, 2, 1)) + rng.normal(0.0, 0.01, (800, 2, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    frames = [pose_task_parameters(p, q), pose_task_parameters(p + 0.1, q)]
    _, covs = model.product(frames)
    blocks = covs[..., :1, :1], covs[..., 1:, :1], covs[..., 1:, 1:]
    for fast, reference in zip(_conditioning(*blocks), _conditioning_reference(*blocks)):
        assert fast.shape == reference.shape
        assert relative_error(reference, fast) < 1e-14


@pytest.mark.parametrize("dim", [1, 2, 8, 15])
def test_batched_triangular_inverse_equals_lapack(dim):
    from tpgmm_wbc.learning.gaussian import BATCHED_SUBSTITUTION, triangular_inverse, triangular_inverse_reference

    rng = np.random.default_rng(dim)
    root = rng.normal(size=(80, 10, dim, dim))
    lower = np.linalg.cholesky(root @ np.swapaxes(root, -1, -2) + 1e-3 * np.eye(dim))
    assert lower.size // dim**2 >= BATCHED_SUBSTITUTION
    reference = triangular_inverse_reference(lower)
    fast = triangular_inverse(lower)
    assert fast.shape == reference.shape
    # Normwise per matrix: the inverse of an ill-conditioned factor has entries of all sizes.
    scale = np.abs(reference).max(axis=(-2, -1), keepdims=True)
    assert (np.abs(fast - reference) / scale).max() < 1e-12
    np.testing.assert_array_equal(np.triu(fast, 1), 0.0)


def test_moving_frames_product_and_regression_equal_the_reference(arm_models):
    """TPGMM.regress's numpy path over 800 moving frames (regress_reference; the compiled
    kernel is held to it in test_product_kernel.py) against the same computation with
    LAPACK's triangular inverses and 1 x 1 factorisations (the reference paths)."""
    from unittest import mock

    from tpgmm_wbc.learning import gaussian, gmr
    from tpgmm_wbc.learning.pose_frames import pose_task_parameters

    model, _ = arm_models
    t = np.linspace(0.0, 8.0, 800)
    p = np.stack([np.column_stack([0.5 + 0.05 * np.sin(t), -0.2 + 0.01 * t, 1.0 + 0.0 * t])] * 2, 1)
    angle = 0.2 * np.sin(t)
    q = np.stack([np.column_stack([np.cos(angle), 0.0 * t, 0.0 * t, np.sin(angle)])] * 2, 1)
    frames = [pose_task_parameters(p, q), pose_task_parameters(np.tile([0.5, 0.0, 0.0], (800, 2, 1)), q[::-1])]
    fast, fast_product = model.regress_reference(frames, t[:, None]), model.product(frames)
    with (
        mock.patch.object(gaussian, "BATCHED_SUBSTITUTION", 10**9),
        mock.patch.object(gmr, "_conditioning", gmr._conditioning_reference),
    ):
        reference, reference_product = model.regress_reference(frames, t[:, None]), model.product(frames)
    for want, got in zip(reference_product, fast_product):  # the product (3.56): to rounding
        assert relative_error(want, got) < 1e-12
    assert relative_error(reference.mean, fast.mean) < 1e-12
    assert relative_error(reference.activations, fast.activations) < 1e-12
    # The output covariance (3.42, 3.46) subtracts Sigma_OI Sigma_II^-1 Sigma_IO from Sigma_OO
    # with time strongly correlated with the outputs: rounding-level differences of the
    # product's covariances come out ~1e3 larger (either arithmetic is only that accurate).
    assert relative_error(reference.covariance, fast.covariance) < 1e-11


# ---------------------------------------------- the compiled per-tick step (online_kernel.py)


def random_arm_model(rng, n_frames=2, k=6, coupled=True):
    """A random 8-D TP-GMM ([t, x, e] per frame): times spread over [0, 8] s, covariances
    with every entry coupled (or, ``coupled=False``, position and orientation independent
    given time, the skill's default)."""
    from tpgmm_wbc.learning.tpgmm import TPGMM
    from tpgmm_wbc.skills.bimanual.skill import without_pose_coupling

    priors = rng.uniform(0.5, 1.0, k)
    means, covariances = [], []
    for _ in range(n_frames):
        mu = np.column_stack(
            [np.sort(rng.uniform(0.0, 8.0, k)), rng.normal(0.0, 0.3, (k, 3)), rng.normal(0.0, 0.5, (k, 4))]
        )
        # correlations away from 1 (a random Gram matrix plus I / 2), scaled by the
        # standard deviations of time (s), positions (m) and quaternions
        root = rng.normal(size=(k, 8, 8))
        scale = np.r_[1.0, [0.05] * 3, [0.1] * 4]
        means.append(mu)
        covariances.append((root @ np.swapaxes(root, -1, -2) + 0.5 * np.eye(8)) * np.outer(scale, scale))
    model = TPGMM(priors / priors.sum(), means, covariances)
    return model if coupled else without_pose_coupling(model)


def random_pose_frames(rng, n_models, n_frames):
    """``W = A^T (B, F, 8, 8)`` and ``b (B, F, 8)`` of random pose frames of one pose block."""
    from tpgmm_wbc.geometry import quaternion as Q
    from tpgmm_wbc.learning.pose_frames import PoseFrameBuilder

    p = rng.normal(0.0, 0.5, (n_models * n_frames, 1, 3))
    q = Q.normalize(rng.normal(size=(n_models * n_frames, 1, 4)))
    A, b = PoseFrameBuilder(1, compiled=False).build(p, q)
    return np.swapaxes(A, -1, -2).reshape(n_models, n_frames, 8, 8), b.reshape(n_models, n_frames, 8)


def compiled_and_reference(models, n_fixed, W, b):
    from tpgmm_wbc.learning.online import OnlineTPGMR

    out = []
    for compiled in (True, False):
        regressor = OnlineTPGMR(models, compiled=compiled)
        regressor.fix_frames(W[:, W.shape[1] - n_fixed :], b[:, W.shape[1] - n_fixed :])
        out.append(regressor)
    return out


def assert_agree(want, got):
    """Means to 1e-12, covariances to 1e-11 of the largest entry (as test_step_moving_equals_step)."""
    assert relative_error(want[0], got[0]) < 1e-12 and relative_error(want[1], got[1]) < 1e-11


@pytest.mark.parametrize("coupled", [True, False])
@pytest.mark.parametrize("n_frames, n_fixed", [(2, 1), (3, 1), (2, 2), (1, 1)])
def test_compiled_step_moving_equals_the_numpy_paths_on_random_models(coupled, n_frames, n_fixed):
    """The kernel (pose frames by fixed-length block loops; M = 0, 1 or 2 moving frames;
    coupled or block-sparse precisions) against step_moving's numpy fast path and step, at
    random poses and times, inside and around the data."""
    rng = np.random.default_rng(100 * n_frames + 10 * n_fixed + coupled)
    for _ in range(4):
        models = [random_arm_model(rng, n_frames, coupled=coupled) for _ in range(2)]
        W, b = random_pose_frames(rng, 2, n_frames)
        compiled, reference = compiled_and_reference(models, n_fixed, W, b)
        moving = n_frames - n_fixed
        for t in rng.uniform(-1.0, 9.0, 5):
            x = [[t], [t + 0.1]]
            got = compiled.step_moving(W[:, :moving], b[:, :moving], x)
            assert_agree(reference.step_moving(W[:, :moving], b[:, :moving], x), got)
            assert_agree(reference.step(W, b, x), got)


def test_compiled_step_moving_with_dense_frames_equals_the_reference():
    """Frames that are not pose frames (dense W: every column read over all its rows), and
    one with some zero entries (columns of partial support)."""
    rng = np.random.default_rng(7)
    models = [random_arm_model(rng, 2) for _ in range(2)]
    W = np.eye(8) + 0.2 * rng.normal(size=(2, 2, 8, 8))
    W[0, 0, 2:5, 1] = 0.0
    W[1, 0, :, 6] = 0.0
    W[1, 0, 7, 6] = 0.5
    b = rng.normal(0.0, 0.3, (2, 2, 8))
    compiled, reference = compiled_and_reference(models, 1, W, b)
    for t in (0.5, 3.0, 7.5):
        got = compiled.step_moving(W[:, :1], b[:, :1], [[t], [t]])
        assert_agree(reference.step_moving(W[:, :1], b[:, :1], [[t], [t]]), got)
        assert_agree(reference.step(W, b, [[t], [t]]), got)


def test_compiled_step_moving_hands_far_and_failing_cases_to_step():
    """Inputs beyond NEAR or in the far field, and a product the kernel cannot factorise,
    give step's numbers exactly (the reference path decides); non-finite arguments raise."""
    from unittest import mock

    from tpgmm_wbc.errors import InputError
    from tpgmm_wbc.learning import online

    rng = np.random.default_rng(8)
    models = [random_arm_model(rng, 2) for _ in range(2)]
    W, b = random_pose_frames(rng, 2, 2)
    compiled, _ = compiled_and_reference(models, 1, W, b)
    for t in (-1e6, 1e5, 1e9, 3e200):
        want = compiled.step(W, b, [[t], [t]])
        for value, reference in zip(compiled.step_moving(W[:, :1], b[:, :1], [[t], [t]]), want):
            np.testing.assert_array_equal(value, reference)
    # One model near its data, the other far: the whole batch goes as step.
    want = compiled.step(W, b, [[2.0], [1e5]])
    for value, reference in zip(compiled.step_moving(W[:, :1], b[:, :1], [[2.0], [1e5]]), want):
        np.testing.assert_array_equal(value, reference)
    # An indefinite fixed share: the factorisation fails, step's path (which has its own
    # terms) answers.
    lam, *rest = compiled.moving_terms()
    broken = (lam - 1e9 * np.eye(8),) + tuple(rest)
    with mock.patch.object(compiled, "_kernel_terms", broken):
        status, out = compiled._compiled_step(W[:, :1], b[:, :1], np.full((2, 1), 2.0), np.arange(8))
        assert status == 1 and out is None
    with mock.patch.object(online, "moving_step", return_value=1):  # the kernel undecided: step's numbers
        got = compiled.step_moving(W[:, :1], b[:, :1], [[2.0], [3.0]])
    for value, reference in zip(got, compiled.step(W, b, [[2.0], [3.0]])):
        np.testing.assert_array_equal(value, reference)
    for field in range(3):
        args = [W[:, :1].copy(), b[:, :1].copy(), np.array([[2.0], [2.0]])]
        args[field].flat[1] = (np.nan, np.inf, -np.inf)[field]
        with pytest.raises(InputError, match="finite"):
            compiled.step_moving(*args)


def test_moving_step_reports_what_it_cannot_decide():
    """The kernel's return values: 0 done, 1 (a pivot not positive or NaN, an input beyond
    NEAR, whitened terms beyond BORDER) for the reference path, 2 for arguments not finite."""
    from tpgmm_wbc.learning.online import ACTIVE, BORDER, NEAR
    from tpgmm_wbc.learning.online_kernel import moving_step

    rng = np.random.default_rng(9)
    W, b = random_pose_frames(rng, 2, 2)
    compiled, _ = compiled_and_reference([random_arm_model(rng, 2) for _ in range(2)], 1, W, b)
    terms = compiled.moving_terms()
    Wm = np.ascontiguousarray(W[:, :1][..., compiled.order])
    bm = np.ascontiguousarray(b[:, :1][..., compiled.order])
    x = np.full((2, 1), 2.0)
    identity = np.arange(8)

    def run(terms=terms, W=Wm, b=bm, x=x, border=BORDER):
        return moving_step(*terms, W, b, x, identity, NEAR, ACTIVE, border, np.empty((2, 7)), np.empty((2, 7, 7)))

    assert run() == 0
    lam = terms[0].copy()
    lam[1, 3, 2, 2] = -1e9  # Lambda indefinite
    assert run(terms=(lam,) + terms[1:]) == 1
    lam[1, 3, 2, 2] = np.nan
    assert run(terms=(lam,) + terms[1:]) == 1
    assert run(x=np.array([[2.0], [1e7]])) == 1
    assert run(border=1.0) == 1
    for bad in (np.nan, np.inf):
        x_bad, W_bad = x.copy(), Wm.copy()
        x_bad[1, 0], W_bad[0, 0, 3, 4] = bad, bad
        assert run(x=x_bad) == 2 and run(W=W_bad) == 2
    # arguments are checked before any model can hand over: model 0 far, model 1 not finite
    assert run(x=np.array([[1e7], [np.nan]])) == 2


def test_compiled_pose_frames_equal_the_table():
    """PoseFrameBuilder's kernel against its table product, with and without a reordering,
    for one and two pose blocks; its checks as build's."""
    from tpgmm_wbc.errors import InputError
    from tpgmm_wbc.geometry import quaternion as Q
    from tpgmm_wbc.learning.pose_frames import PoseFrameBuilder, pose_frame_into

    rng = np.random.default_rng(10)
    for blocks, order in ((1, None), (1, np.r_[1:8, 0]), (2, np.r_[1:15, 0]), (2, rng.permutation(15))):
        p, q = rng.normal(size=(4, blocks, 3)), Q.normalize(rng.normal(size=(4, blocks, 4)))
        compiled = PoseFrameBuilder(blocks, order=order).build(p, q)
        reference = PoseFrameBuilder(blocks, order=order, compiled=False).build(p, q)
        np.testing.assert_allclose(compiled[0], reference[0], rtol=0.0, atol=1e-15)
        np.testing.assert_array_equal(compiled[1], reference[1])
        builder = PoseFrameBuilder(blocks, order=order)
        W, b = np.empty((builder.dim, builder.dim)), np.empty(builder.dim)
        pose_frame_into(p[1], q[1], 1, builder.position, W, b, True)  # the transposed form
        np.testing.assert_array_equal(W, np.swapaxes(compiled[0][1], -1, -2))
        np.testing.assert_array_equal(b, compiled[1][1])
    builder = PoseFrameBuilder(1)
    p, q = rng.normal(size=(2, 1, 3)), Q.normalize(rng.normal(size=(2, 1, 4)))
    for bad_p, bad_q in ((np.nan, 1.0), (np.inf, 1.0), (0.0, 1.01), (0.0, np.nan)):
        pp, qq = p.copy(), q.copy()
        pp[1, 0, 2] += bad_p
        qq[1, 0] *= bad_q
        with pytest.raises(InputError, match="unit"):
            builder.build(pp, qq)


def test_compiled_quaternion_targets_equal_the_numpy_kernels():
    from tpgmm_wbc.geometry import quaternion_kernels as qk

    rng = np.random.default_rng(11)
    for _ in range(20):
        mu, reference = rng.normal(size=4), rng.normal(size=4)
        root = rng.normal(size=(4, 4))
        sigma = root @ root.T
        unit = np.empty(4)
        norm = qk.unit_attractor_into(mu, reference, unit)
        assert norm == pytest.approx(np.linalg.norm(mu), rel=1e-15)
        np.testing.assert_allclose(unit, qk.nearest_sign(mu / np.linalg.norm(mu), reference), rtol=0.0, atol=1e-15)
        out = np.empty((3, 3))
        qk.tangent_covariance_into(mu, np.tril(sigma), norm, out)  # the lower triangle is read
        want = qk.tangent_covariance(mu, sigma, norm, "world")
        np.testing.assert_allclose(out, want, rtol=0.0, atol=1e-14 * np.abs(want).max())
        assert np.array_equal(out, out.T)
    assert qk.unit_attractor_into(np.zeros(4), reference, unit) == 0.0
