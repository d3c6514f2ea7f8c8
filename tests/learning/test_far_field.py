"""GMR far from the data and TP-GMMs whose frames are far apart (docs/method.md §2, §3).

The toys have data in [0, 1] and a known answer far away: the conditional Gaussian of one
component (3.41, 3.42), or, for a TP-GMM, the conditional of the product (3.56) computed
per component. Each case is checked for ``gmr``, ``GMM.regress``, ``TPGMM.regress``
(fixed and per-step frames) and ``OnlineTPGMR.step``, with floating-point warnings turned
into errors.
"""

import warnings

import numpy as np
import pytest

from tpgmm_wbc.errors import NonFiniteError
from tpgmm_wbc.learning import gaussian
from tpgmm_wbc.learning.gmm import GMM
from tpgmm_wbc.learning.gmr import gmr
from tpgmm_wbc.learning.online import OnlineTPGMR
from tpgmm_wbc.learning.task_parameters import TaskParameters
from tpgmm_wbc.learning.tpgmm import PRODUCT_REG, TPGMM

FAR = [1e6, 1e8, -1e20, 1e100, 1e200, -1e200]


def assert_psd_and_symmetric(cov):
    cov = np.asarray(cov)
    np.testing.assert_array_equal(cov, np.swapaxes(cov, -1, -2))
    assert np.linalg.eigvalsh(cov).min() > 0.0


def no_float_warnings(fn, *args, **kwargs):
    """``fn(*args, **kwargs)`` with numpy's floating-point warnings (overflow, invalid,
    division by zero) raised as errors."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with np.errstate(over="warn", invalid="warn", divide="warn", under="ignore"):
            return fn(*args, **kwargs)


# --------------------------------------------------------------------------- GMM / gmr
def one_component():
    mean = np.array([0.5, 0.3, 0.7])
    cov = np.array([[0.04, 0.012, -0.008], [0.012, 0.01, 0.001], [-0.008, 0.001, 0.005]])
    return np.array([1.0]), mean[None], cov[None]


def two_components(equal_input_variance: bool):
    """Two components over [t, y1, y2] in [0, 1]. With different input variances the wider
    one dominates far away on both sides; with equal ones, the one nearer in the direction
    of the input does."""
    means = np.array([[0.25, 0.2, 0.8], [0.75, 0.6, 0.3]])
    cov_a = np.array([[0.01, 0.004, -0.002], [0.004, 0.004, 0.0], [-0.002, 0.0, 0.003]])
    cov_b = np.array([[0.02 if not equal_input_variance else 0.01, -0.005, 0.003], [-0.005, 0.006, 0.001]])
    cov_b = np.vstack([cov_b, [0.003, 0.001, 0.004]])
    return np.array([0.4, 0.6]), means, np.stack([cov_a, cov_b])


def closed_form(means, covs, k, x):
    """The conditional Gaussian of component ``k`` at ``x`` (3.41, 3.42)."""
    return gaussian.condition(means[k], covs[k], np.array([0]), np.array([1, 2]), np.array([[x]]))


def winner(equal_input_variance, x):
    if not equal_input_variance:
        return 1  # the wider input marginal
    return 1 if x > 0 else 0  # the nearer mean in the direction of x


def regress_both_ways(priors, means, covs, x):
    """``gmr`` for a shared mixture, ``gmr`` for per-input mixtures and ``GMM.regress``."""
    xs = np.array([[x]])
    shared = no_float_warnings(gmr, priors, means, covs, xs, [0])
    per_input = no_float_warnings(gmr, priors[None], means[None], covs[None], xs, [0])
    model = no_float_warnings(GMM(priors, means, covs).regress, xs, [0])
    return shared, per_input, model


@pytest.mark.parametrize("x", FAR)
def test_gmr_of_one_component_far_away_is_its_conditional(x):
    priors, means, covs = one_component()
    want_mean, want_cov = closed_form(means, covs, 0, x)
    for result in regress_both_ways(priors, means, covs, x):
        np.testing.assert_allclose(result.mean, want_mean, rtol=1e-12)
        np.testing.assert_allclose(result.covariance[0], want_cov, rtol=1e-12, atol=1e-18)
        assert_psd_and_symmetric(result.covariance)
        np.testing.assert_array_equal(result.activations, [[1.0]])


@pytest.mark.parametrize("equal_input_variance", [False, True])
@pytest.mark.parametrize("x", FAR)
def test_gmr_far_away_returns_the_dominant_components_conditional(x, equal_input_variance):
    priors, means, covs = two_components(equal_input_variance)
    k = winner(equal_input_variance, x)
    want_mean, want_cov = closed_form(means, covs, k, x)
    for result in regress_both_ways(priors, means, covs, x):
        np.testing.assert_array_equal(result.activations, [np.eye(2)[k]])
        np.testing.assert_allclose(result.mean, want_mean, rtol=1e-12)
        np.testing.assert_allclose(result.covariance[0], want_cov, rtol=1e-12, atol=1e-18)
        assert_psd_and_symmetric(result.covariance)


def test_gmr_covariance_stays_psd_along_the_way_out():
    """Between the data and the far field the answer moves from the mixture to the dominant
    component; the covariance is PSD at every input and matches the centred moments."""
    priors, means, covs = two_components(False)
    x = np.concatenate([np.linspace(-3, 4, 50), np.geomspace(10.0, 1e150, 60), -np.geomspace(10.0, 1e150, 60)])
    result = no_float_warnings(gmr, priors, means, covs, x[:, None], [0])
    assert np.isfinite(result.covariance).all()
    assert_psd_and_symmetric(result.covariance)
    conditionals = [closed_form(means, covs, k, 0.0)[1] for k in range(2)]
    for n in range(0, x.size, 7):
        mus = [closed_form(means, covs, k, x[n])[0][0] for k in range(2)]
        h = result.activations[n]
        mu = h[0] * mus[0] + h[1] * mus[1]
        want = sum(h[k] * (conditionals[k] + np.outer(mus[k] - mu, mus[k] - mu)) for k in range(2))
        np.testing.assert_allclose(result.covariance[n], want, rtol=1e-9, atol=1e-15)


def test_gmr_of_a_fitted_model_on_unit_data_far_away():
    """The issue's case: data in [0, 1], inputs 1e6 and 1e8 (the covariance had a negative
    diagonal at 1e6 and was 8.0 instead of 8.8e-4 at 1e8)."""
    rng = np.random.default_rng(0)
    t = rng.uniform(0, 1, 500)
    data = np.column_stack([t, np.sin(3 * t) + 0.05 * rng.normal(size=500), t**2 + 0.05 * rng.normal(size=500)])
    model = GMM.fit(data, 4, reg=1e-4)
    far = no_float_warnings(model.regress, np.array([[1e6], [1e8], [1e200]]), [0])
    k = int(np.argmax(far.activations[0]))
    np.testing.assert_array_equal(far.activations, np.tile(np.eye(4)[k], (3, 1)))
    for n, x in enumerate((1e6, 1e8, 1e200)):
        want_mean, want_cov = closed_form(model.means, model.covariances, k, x)
        np.testing.assert_allclose(far.mean[n], want_mean[0], rtol=1e-12)
        np.testing.assert_allclose(far.covariance[n], want_cov, rtol=1e-12, atol=1e-18)
    assert_psd_and_symmetric(far.covariance)


def test_gmr_whose_output_overflows_raises_a_named_error():
    """Beyond the far field: an output that is not representable is a typed error naming
    the input, not inf or NaN."""
    priors, means = np.array([1.0]), np.array([[0.5, 0.3]])
    covs = np.array([[[0.01, 0.1], [0.1, 1.01]]])  # y = 10 t + noise
    result = no_float_warnings(gmr, priors, means, covs, np.array([[1e307]]), [0])
    np.testing.assert_allclose(result.mean, [[1e308]], rtol=1e-12)
    for model in (lambda x: gmr(priors, means, covs, x, [0]), lambda x: GMM(priors, means, covs).regress(x, [0])):
        with pytest.raises(NonFiniteError, match="x_in"):
            no_float_warnings(model, np.array([[0.0], [1e308]]))


# ------------------------------------------------------------------------------ TP-GMM
def frame(angle, offset):
    c, s = np.cos(angle), np.sin(angle)
    A = np.eye(3)
    A[1:, 1:] = [[c, -s], [s, c]]
    return TaskParameters(A, np.array([0.0, *offset]))


def tp_model(n_components, correlated=False):
    """Local [t, x, y] in every frame, time independent of position in both frames (so the
    activations do not depend on where the frames are; unless ``correlated``), and the same
    position covariance for every component (so the components' products differ by O(1)
    however far apart the frames are)."""
    position = [np.array([[2e-3, 4e-4], [4e-4, 1e-3]]), np.array([[1e-3, -3e-4], [-3e-4, 3e-3]])]
    means, covs = [], []
    for j in range(2):
        m = np.array([[0.2, 0.1, 0.0], [0.8, 0.3, 0.1]])[:n_components] + 0.05 * j
        c = np.zeros((n_components, 3, 3))
        c[:, 0, 0] = [0.02, 0.03][:n_components]
        c[:, 1:, 1:] = position[j]
        if correlated:
            c[:, 0, 1:] = c[:, 1:, 0] = [[3e-3, -2e-3], [4e-3, 1e-3]][j]
        means.append(m)
        covs.append(c)
    return TPGMM(np.full(n_components, 1.0 / n_components), means, covs)


def tp_closed_form(model, frames, t, far=False):
    """Per component: the product (3.56) in information form, then its conditional on t;
    then the centred moments (3.45, 3.46) with activations from the time marginals. With
    ``far``, the activation is all on the component of the widest time marginal (the
    limit of (3.43) as |t| grows)."""
    means, covs, log_h, var = [], [], [], []
    for k in range(model.n_components):
        lam, eta = PRODUCT_REG * np.eye(3), np.zeros(3)
        for f, m, c in zip(frames, model.means, model.covariances):
            a_inv = np.linalg.inv(f.A)
            lam_j = a_inv.T @ np.linalg.inv(c[k]) @ a_inv
            lam += lam_j
            eta += lam_j @ (f.A @ m[k] + f.b)
        cond_cov = np.linalg.inv(lam[1:, 1:])
        means.append(cond_cov @ (eta[1:] - lam[1:, 0] * t))
        covs.append(cond_cov)
        var_t = 1.0 / (lam[0, 0] - lam[0, 1:] @ cond_cov @ lam[1:, 0])
        mean_t = var_t * (eta[0] - lam[0, 1:] @ cond_cov @ eta[1:])
        var.append(var_t)
        if not far:
            log_h.append(np.log(model.priors[k]) - 0.5 * np.log(var_t) - 0.5 * (t - mean_t) ** 2 / var_t)
    if far:
        assert np.ptp(var) > 1e-3 * max(var)  # one component is clearly the widest
        h = np.eye(len(var))[int(np.argmax(var))]
    else:
        log_h = np.array(log_h)
        h = np.exp(log_h - log_h.max())
        h /= h.sum()
    mean = sum(hk * m for hk, m in zip(h, means) if hk > 0)
    cov = sum(hk * (c + np.outer(m - mean, m - mean)) for hk, m, c in zip(h, means, covs) if hk > 0)
    return mean, cov


def tp_regress_all_ways(model, frames, t):
    """(mean, covariance) from TPGMM.regress with fixed and per-step frames and from
    OnlineTPGMR.step."""
    fixed = no_float_warnings(model.regress, frames, np.array([[t]]))
    per_step = [TaskParameters(np.repeat(f.A[None], 2, 0), np.repeat(f.b[None], 2, 0)) for f in frames]
    stepped = no_float_warnings(model.regress, per_step, np.array([[t], [t]]))
    A_pinv = np.stack([np.linalg.inv(f.A) for f in frames])
    b = np.stack([f.b for f in frames])
    online = no_float_warnings(OnlineTPGMR(model).step, A_pinv, b, [t])
    return [
        (fixed.mean[0], fixed.covariance[0]),
        (stepped.mean[1], stepped.covariance[1]),
        online,
    ]


@pytest.mark.parametrize("n_components", [1, 2])
@pytest.mark.parametrize("separation", [1.0, 1e6, 1e8])
def test_tpgmm_with_frames_far_apart_has_a_psd_covariance(n_components, separation):
    model = tp_model(n_components)
    frames = [frame(0.3, (0.0, 0.0)), frame(-0.5, (separation, 0.0))]
    want_mean, want_cov = tp_closed_form(model, frames, 0.5)
    for mean, cov in tp_regress_all_ways(model, frames, 0.5):
        np.testing.assert_allclose(mean, want_mean, rtol=1e-12)
        # The components' means are ~5e7 m with errors ~1e-8 m: their O(1) spread is good
        # to ~1e-7 relative; the within-component covariances to rounding.
        np.testing.assert_allclose(cov, want_cov, rtol=1e-6, atol=1e-10)
        assert_psd_and_symmetric(cov)


@pytest.mark.parametrize("n_components", [1, 2])
def test_product_of_frames_far_apart_is_symmetric_psd(n_components):
    model = tp_model(n_components)
    frames = [frame(0.3, (0.0, 0.0)), frame(-0.5, (1e8, -3e7))]
    mean, cov = no_float_warnings(model.product, frames)
    assert_psd_and_symmetric(cov)
    near_mean, near_cov = model.product([frame(0.3, (0.0, 0.0)), frame(-0.5, (0.0, 0.0))])
    np.testing.assert_allclose(cov, near_cov, rtol=1e-12)  # the covariance does not depend on b
    # and gaussian.product of the transformed Gaussians (moment form) agrees
    transformed = model.transform(frames)
    g_mean, g_cov = no_float_warnings(
        gaussian.product,
        np.stack([m for m, _ in transformed], -2),
        np.stack([c for _, c in transformed], -3),
        PRODUCT_REG,
    )
    assert_psd_and_symmetric(g_cov)
    np.testing.assert_allclose(g_cov, near_cov, rtol=1e-8)
    np.testing.assert_allclose(g_mean, mean, rtol=1e-10)


@pytest.mark.parametrize("x", FAR)
def test_tpgmm_far_input_is_the_dominant_components_conditional(x):
    """Time far outside the demonstrations: the component with the wider time marginal
    takes all the weight; its product's conditional is the answer."""
    model = tp_model(2, correlated=True)
    frames = [frame(0.3, (0.1, 0.2)), frame(-0.5, (1.0, 0.4))]
    want_mean, want_cov = tp_closed_form(model, frames, x, far=True)
    assert np.isfinite(want_mean).all() and np.abs(want_mean).max() > 1e-3 * abs(x)  # the output follows t
    for mean, cov in tp_regress_all_ways(model, frames, x):
        np.testing.assert_allclose(mean, want_mean, rtol=1e-12)
        np.testing.assert_allclose(cov, want_cov, rtol=1e-10)
        assert_psd_and_symmetric(cov)
