"""The compiled factor of a learned weight (weight_kernels) against the numpy reference
(weights.precision_factor_reference) and the closed form ``W Sigma = scale I``."""

import numpy as np
import pytest

from tpgmm_wbc.control.errors import WeightError
from tpgmm_wbc.control.weights import precision_factor, precision_factor_and_weight, precision_factor_reference


@pytest.mark.parametrize("m", [1, 2, 3, 4, 6])
@pytest.mark.parametrize("seed", range(5))
def test_factor_and_weight_equal_the_reference(m, seed):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(m, m)) * 10.0 ** rng.uniform(-3, 0)
    covariance = a @ a.T + 1e-4 * np.eye(m)
    covariance[0, -1] += 1e-13  # a rounding asymmetry: both paths use the symmetric part
    scale = 10.0 ** rng.uniform(-2, 2)
    factor, weight = precision_factor_and_weight(covariance, m, scale)
    reference = precision_factor_reference(covariance, m, scale)
    np.testing.assert_allclose(factor, reference, rtol=0, atol=1e-12 * np.abs(reference).max())
    assert np.array_equal(np.triu(factor, 1), np.zeros((m, m)))
    np.testing.assert_allclose(weight, reference.T @ reference, rtol=0, atol=1e-11 * np.abs(weight).max())
    assert np.array_equal(weight, weight.T)
    symmetric = 0.5 * (covariance + covariance.T)
    np.testing.assert_allclose(weight @ symmetric, scale * np.eye(m), rtol=0, atol=1e-8 * scale)
    assert np.array_equal(precision_factor(covariance, m, scale), factor)


@pytest.mark.parametrize(
    "covariance, expected",
    [
        (np.array([[1.0, 0.0], [0.0, np.nan]]), "finite"),
        (np.array([[1.0, 0.0], [0.0, np.inf]]), "finite"),
        (np.array([[1.0, 2.0], [2.0, 1.0]]), "positive definite"),  # indefinite
        (np.array([[1.0, 1.0], [1.0, 1.0]]), "positive definite"),  # singular
        (np.zeros((2, 2)), "positive definite"),
        (np.eye(3), r"\(2, 2\)"),
    ],
)
def test_bad_covariances_raise_like_the_reference(covariance, expected):
    for call in (precision_factor_and_weight, precision_factor_reference):
        with pytest.raises(WeightError, match=expected) as info:
            call(covariance, 2, 1.0, "hand.covariance")
        assert "hand.covariance" in str(info.value)


@pytest.mark.parametrize("scale", [0.0, -1.0, np.nan, np.inf])
def test_a_bad_scale_is_named(scale):
    with pytest.raises(WeightError, match="scale"):
        precision_factor_and_weight(np.eye(2), 2, scale)
