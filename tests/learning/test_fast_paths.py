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
