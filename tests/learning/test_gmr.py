"""GMR against Gaussian conditioning, and its batch forms against loops."""

import numpy as np
import pytest

from tpgmm_wbc.errors import NonFiniteError, ShapeError
from tpgmm_wbc.learning import gaussian
from tpgmm_wbc.learning.gmr import gmr


def random_mixture(rng, k, d):
    priors = rng.dirichlet(np.ones(k))
    means = rng.normal(size=(k, d))
    m = rng.normal(size=(k, d, d))
    covs = m @ np.swapaxes(m, -1, -2) + 0.3 * np.eye(d)
    return priors, means, covs


def test_gmr_of_a_single_gaussian_is_its_conditional():
    rng = np.random.default_rng(0)
    _, means, covs = random_mixture(rng, 1, 5)
    x = rng.normal(size=(20, 2))
    result = gmr([1.0], means, covs, x, [0, 3])
    mean, cov = gaussian.condition(means[0], covs[0], np.array([0, 3]), np.array([1, 2, 4]), x)
    np.testing.assert_allclose(result.mean, mean, atol=1e-12)
    np.testing.assert_allclose(result.covariance, np.broadcast_to(cov, (20, 3, 3)), atol=1e-12)
    np.testing.assert_allclose(result.activations, 1.0)


def test_moment_matching_against_a_loop_over_components():
    rng = np.random.default_rng(1)
    priors, means, covs = random_mixture(rng, 4, 4)
    x = rng.normal(size=(7, 1))
    result = gmr(priors, means, covs, x, [0])
    for n in range(7):
        conds = [gaussian.condition(means[k], covs[k], np.array([0]), np.array([1, 2, 3]), x[n]) for k in range(4)]
        weights = np.array(
            [
                priors[k] * np.exp(-0.5 * (x[n, 0] - means[k, 0]) ** 2 / covs[k, 0, 0]) / np.sqrt(covs[k, 0, 0])
                for k in range(4)
            ]
        )
        weights /= weights.sum()
        mu = sum(w * c[0] for w, c in zip(weights, conds))
        sigma = sum(w * (c[1] + np.outer(c[0], c[0])) for w, c in zip(weights, conds)) - np.outer(mu, mu)
        np.testing.assert_allclose(result.activations[n], weights, atol=1e-12)
        np.testing.assert_allclose(result.mean[n], mu, atol=1e-12)
        np.testing.assert_allclose(result.covariance[n], sigma, atol=1e-10)


def test_per_input_mixture_equals_repeated_fixed_mixture():
    rng = np.random.default_rng(2)
    priors, means, covs = random_mixture(rng, 3, 3)
    x = rng.normal(size=(6, 1))
    fixed = gmr(priors, means, covs, x, [0])
    per_input = gmr(np.tile(priors, (6, 1)), np.tile(means, (6, 1, 1)), np.tile(covs, (6, 1, 1, 1)), x, [0])
    np.testing.assert_allclose(per_input.mean, fixed.mean, atol=1e-13)
    np.testing.assert_allclose(per_input.covariance, fixed.covariance, atol=1e-13)


def test_far_input_gives_nearest_component_not_nan():
    priors, means, covs = np.array([0.5, 0.5]), np.array([[0.0, 1.0], [1.0, 2.0]]), np.stack([np.eye(2) * 1e-4] * 2)
    result = gmr(priors, means, covs, np.array([[1e3]]), [0])
    assert np.isfinite(result.mean).all()
    np.testing.assert_allclose(result.activations, [[0.0, 1.0]], atol=1e-12)


def test_bad_inputs_are_named():
    rng = np.random.default_rng(3)
    priors, means, covs = random_mixture(rng, 2, 3)
    with pytest.raises(NonFiniteError, match="x_in"):
        gmr(priors, means, covs, np.array([[np.nan]]), [0])
    with pytest.raises(ShapeError, match="x_in"):
        gmr(priors, means, covs, np.zeros((4, 2)), [0])
    with pytest.raises(ShapeError, match="covariances"):
        gmr(priors, means, covs[:, :2, :2], np.zeros((4, 1)), [0])


def test_lazy_component_means_equal_the_conditionals():
    rng = np.random.default_rng(4)
    priors, means, covs = random_mixture(rng, 3, 4)
    x = rng.normal(size=(5, 2)) + 10.0  # far from the origin
    result = gmr(priors, means, covs, x, [0, 2])
    for k in range(3):
        mean, _ = gaussian.condition(means[k], covs[k], np.array([0, 2]), np.array([1, 3]), x)
        np.testing.assert_allclose(result.component_means[:, k], mean, atol=1e-10)
