"""EM: the warning when it stops at ``max_iter``, and the two regularisers (docs/method.md §2)."""

import warnings

import numpy as np
import pytest

from tpgmm_wbc.errors import InputError
from tpgmm_wbc.learning.em import ConvergenceWarning, expectation
from tpgmm_wbc.learning.gmm import GMM
from tpgmm_wbc.learning.mixture import MixtureParameters
from tpgmm_wbc.learning.tpgmm import TPGMM


@pytest.fixture(scope="module")
def trajectory_data():
    rng = np.random.default_rng(0)
    t = np.tile(np.linspace(0.0, 2.0, 200), 3)
    return np.column_stack([t, np.sin(2 * t), np.cos(3 * t)]) + rng.normal(0, 0.02, (600, 3)) * [0, 1, 1]


def two_clusters():
    """300 and 100 points in 2-D: components of unequal weight, where the prior-style
    regulariser (N / (K N_k)) r differs from the constant r."""
    rng = np.random.default_rng(1)
    a = rng.normal([0.0, 0.0], [0.3, 0.1], (300, 2))
    b = rng.normal([3.0, 1.0], [0.2, 0.4], (100, 2))
    return np.vstack([a, b])


def weighted_scatter(x, resp):
    """Per component: responsibilities, weighted mean and weighted scatter (no regulariser)."""
    weights = resp.sum(0)
    means = resp.T @ x / weights[:, None]
    scatter = np.stack([(resp[:, k, None] * (x - means[k])).T @ (x - means[k]) / weights[k] for k in range(2)])
    return weights, means, scatter


def test_em_that_stops_at_max_iter_warns_with_the_count_and_the_last_change(trajectory_data):
    with pytest.warns(ConvergenceWarning, match=r"3 iterations") as record:
        model = GMM.fit(trajectory_data, 6, max_iter=3)
    assert issubclass(ConvergenceWarning, UserWarning)
    result = model.fit_result
    assert not result.converged and result.n_iter == 3
    warning = record[0].message
    assert warning.n_iter == 3
    change = result.log_likelihood[-1] - result.log_likelihood[-2]
    assert warning.log_likelihood_change == pytest.approx(change, rel=1e-12)
    assert f"{change:.3g}" in str(warning)
    assert record[0].filename == __file__  # points at the caller's fit, not at em.py


def test_tpgmm_em_that_stops_at_max_iter_warns(trajectory_data):
    with pytest.warns(ConvergenceWarning, match="max_iter"):
        model = TPGMM.fit([trajectory_data, trajectory_data[:, :2] + 1.0], 4, max_iter=2)
    assert not model.fit_result.converged


def test_em_that_converges_does_not_warn(trajectory_data):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        model = GMM.fit(trajectory_data, 4)
        exact = GMM.fit(trajectory_data, 4, n_iter=3)  # a fixed count asks for no convergence
    assert model.fit_result.converged and model.fit_result.n_iter < 100
    assert not exact.fit_result.converged and exact.fit_result.n_iter == 3


@pytest.mark.parametrize("reg", [1e-2, np.array([1e-2, 3e-3])])
def test_constant_regulariser_fixed_point_is_scatter_plus_reg(reg):
    x = two_clusters()
    model = GMM.fit(x, 2, init="kmeans", reg=reg, reg_mode="constant", n_iter=300)
    params = MixtureParameters(model.priors, [model.means], [model.covariances])
    resp, _, _ = expectation([x], params)
    weights, means, scatter = weighted_scatter(x, resp)
    np.testing.assert_allclose(model.priors, weights / x.shape[0], rtol=1e-12)
    np.testing.assert_allclose(model.means, means, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(model.covariances, scatter + np.eye(2) * reg, rtol=1e-12, atol=1e-15)


def test_default_regulariser_is_unchanged_the_map_prior():
    """The default adds (N / (K N_k)) diag(r): at its fixed point the covariance of the
    100-point component carries 2 r, that of the 300-point one 2/3 r."""
    x = two_clusters()
    reg = 1e-2
    for model in (
        GMM.fit(x, 2, init="kmeans", reg=reg, n_iter=300),
        GMM.fit(x, 2, init="kmeans", reg=reg, reg_mode="prior", n_iter=300),
    ):
        params = MixtureParameters(model.priors, [model.means], [model.covariances])
        resp, _, _ = expectation([x], params)
        weights, means, scatter = weighted_scatter(x, resp)
        prior_weight = x.shape[0] / (2 * weights)
        assert sorted(np.round(prior_weight, 3)) == [0.667, 2.0]
        np.testing.assert_allclose(model.means, means, rtol=1e-12, atol=1e-14)
        want = scatter + prior_weight[:, None, None] * reg * np.eye(2)
        np.testing.assert_allclose(model.covariances, want, rtol=1e-12, atol=1e-15)
    default = GMM.fit(x, 2, init="kmeans", reg=reg, max_iter=50)
    named = GMM.fit(x, 2, init="kmeans", reg=reg, reg_mode="prior", max_iter=50)
    np.testing.assert_array_equal(default.covariances, named.covariances)
    constant = GMM.fit(x, 2, init="kmeans", reg=reg, reg_mode="constant", max_iter=50)
    assert np.abs(constant.covariances - default.covariances).max() > 1e-3


def test_tpgmm_constant_regulariser_fixed_point():
    x = two_clusters()
    frames = [x, 2.0 * x[:, ::-1] - 1.0]
    reg = [1e-2, 2e-2]
    model = TPGMM.fit(frames, 2, init="kmeans", reg=reg, reg_mode="constant", n_iter=300)
    params = MixtureParameters(model.priors, model.means, model.covariances)
    resp, _, _ = expectation(frames, params)
    for j in range(2):
        _, means, scatter = weighted_scatter(frames[j], resp)
        np.testing.assert_allclose(model.means[j], means, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(model.covariances[j], scatter + reg[j] * np.eye(2), rtol=1e-12, atol=1e-15)


def test_unknown_regulariser_mode_is_named(trajectory_data):
    with pytest.raises(InputError, match="reg_mode"):
        GMM.fit(trajectory_data, 3, reg_mode="pbdlib")
