"""Closed forms for Gaussian products, conditioning and log-densities."""

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from tpgmm_wbc.errors import InputError, SingularMatrixError
from tpgmm_wbc.learning import gaussian


def random_spd(rng, dim, n=None):
    shape = (dim, dim) if n is None else (n, dim, dim)
    m = rng.normal(size=shape)
    return m @ np.swapaxes(m, -1, -2) + 0.5 * np.eye(dim)


def test_product_of_two_scalar_gaussians_matches_hand_derivation():
    # N(1, 4) * N(3, 1): precision 1/4 + 1 = 5/4, mean (1/4 * 1 + 1 * 3) / (5/4) = 2.6
    mean, cov = gaussian.product(np.array([[1.0], [3.0]]), np.array([[[4.0]], [[1.0]]]))
    assert mean == pytest.approx([2.6], abs=1e-14)
    assert cov[0, 0] == pytest.approx(0.8, abs=1e-14)


def test_product_of_two_2d_gaussians_matches_closed_form():
    rng = np.random.default_rng(0)
    s1, s2 = random_spd(rng, 2), random_spd(rng, 2)
    m1, m2 = rng.normal(size=2), rng.normal(size=2)
    mean, cov = gaussian.product(np.stack([m1, m2]), np.stack([s1, s2]))
    # Closed form in moment form: Sigma = S1 (S1 + S2)^-1 S2, mu = S2 (S1+S2)^-1 m1 + S1 (S1+S2)^-1 m2
    inv_sum = np.linalg.inv(s1 + s2)
    np.testing.assert_allclose(cov, s1 @ inv_sum @ s2, atol=1e-12)
    np.testing.assert_allclose(mean, s2 @ inv_sum @ m1 + s1 @ inv_sum @ m2, atol=1e-12)


def test_conditioning_bivariate_matches_textbook_formula():
    sx, sy, rho, mx, my = 2.0, 0.5, 0.6, 1.0, -1.0
    cov = np.array([[sx**2, rho * sx * sy], [rho * sx * sy, sy**2]])
    y = np.array([[0.3], [-2.0]])
    mean, var = gaussian.condition(np.array([mx, my]), cov, np.array([1]), np.array([0]), y)
    np.testing.assert_allclose(mean[:, 0], mx + rho * sx / sy * (y[:, 0] - my), atol=1e-13)
    assert var[0, 0] == pytest.approx(sx**2 * (1 - rho**2), abs=1e-13)


def test_log_density_matches_scipy():
    rng = np.random.default_rng(1)
    means = rng.normal(size=(3, 4))
    covs = random_spd(rng, 4, 3)
    x = rng.normal(size=(50, 4))
    got = gaussian.log_density(x, means, gaussian.precision_cholesky(covs))
    want = np.stack([multivariate_normal(means[k], covs[k]).logpdf(x) for k in range(3)], axis=1)
    np.testing.assert_allclose(got, want, atol=1e-10)


def test_log_sum_exp_does_not_underflow():
    values = np.array([[-2000.0, -2001.0], [-np.inf, 0.0]])
    np.testing.assert_allclose(gaussian.log_sum_exp(values), [-2000.0 + np.log1p(np.exp(-1.0)), 0.0], atol=1e-12)


def test_cholesky_names_the_failing_matrix():
    covs = np.stack([np.eye(2), np.diag([1.0, -1.0])])
    with pytest.raises(SingularMatrixError, match=r"covariances\[1\]"):
        gaussian.cholesky(covs, "covariances")


def test_information_form_without_information_raises_or_regularises():
    precision = np.diag([1.0, 0.0])
    with pytest.raises(SingularMatrixError, match="precision"):
        gaussian.from_information(precision, np.array([2.0, 0.0]))
    mean, cov = gaussian.from_information(precision, np.array([2.0, 0.0]), reg=1e-9)
    assert np.isfinite(cov).all() and mean == pytest.approx([2.0, 0.0], abs=1e-6)


def test_independent_given_keeps_the_marginals_and_zeroes_the_conditional_cross_covariance():
    rng = np.random.default_rng(3)
    a = rng.normal(size=(4, 8, 8))
    covariances = a @ np.swapaxes(a, -1, -2) + 0.1 * np.eye(8)
    given, first, second = [0], [1, 2, 3], [4, 5, 6, 7]
    out = gaussian.independent_given(covariances, given, first, second)
    for keep in ([0, 1, 2, 3], [0, 4, 5, 6, 7]):  # (given, first) and (given, second) marginals
        np.testing.assert_allclose(out[:, keep][:, :, keep], covariances[:, keep][:, :, keep], atol=1e-12)
    for k in range(4):
        _, conditional = gaussian.condition(np.zeros(8), out[k], np.array(given), np.arange(1, 8), np.zeros((1, 1)))
        np.testing.assert_allclose(conditional[:3, 3:], 0.0, atol=1e-10)
        _, before = gaussian.condition(np.zeros(8), covariances[k], np.array(given), np.arange(1, 8), np.zeros((1, 1)))
        np.testing.assert_allclose(conditional[:3, :3], before[:3, :3], atol=1e-10)  # p(f | g) unchanged
        assert np.abs(before[:3, 3:]).max() > 0.1  # ... and there was a cross-covariance to remove
    assert np.linalg.eigvalsh(out).min() > 0.0
    np.testing.assert_allclose(gaussian.independent_given(out, given, first, second), out, atol=1e-12)  # a projection


def test_independent_given_needs_a_partition():
    with pytest.raises(InputError, match="partition"):
        gaussian.independent_given(np.eye(4), [0], [1], [2])
    with pytest.raises(InputError, match="partition"):
        gaussian.independent_given(np.eye(4), [0], [1, 2], [2, 3])
