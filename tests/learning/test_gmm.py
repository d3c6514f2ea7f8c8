"""EM for GMMs: monotonicity, determinism, reproducibility, model selection, bad input."""

import numpy as np
import pytest

from tpgmm_wbc.errors import DegenerateDataError, InputError, NonFiniteError, ShapeError
from tpgmm_wbc.learning.gmm import GMM


@pytest.fixture(scope="module")
def trajectory_data():
    rng = np.random.default_rng(0)
    t = np.tile(np.linspace(0.0, 2.0, 200), 3)
    x = np.column_stack([t, np.sin(2 * t), np.cos(3 * t)]) + rng.normal(0, 0.02, (600, 3)) * [0, 1, 1]
    return x


def three_blobs(rng, n=300):
    centres = np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 4.0]])
    labels = rng.integers(0, 3, n)
    return centres[labels] + rng.normal(0.0, 0.5, (n, 2))


@pytest.mark.parametrize("init", ["time", "kmeans"])
def test_em_never_decreases_the_log_likelihood(trajectory_data, init):
    plain = GMM.fit(trajectory_data, 6, init=init, reg=0.0, n_iter=60)
    history = np.array(plain.fit_result.log_likelihood)
    assert len(history) == 61
    assert np.diff(history).min() >= -1e-12 * np.abs(history).max()
    assert history[-1] > history[0]
    # With a regulariser, what never decreases is the objective (log-likelihood + log-prior).
    regularised = GMM.fit(trajectory_data, 6, init=init, reg=1e-3, n_iter=60)
    objective = np.array(regularised.fit_result.objective)
    assert np.diff(objective).min() >= -1e-12 * np.abs(objective).max()
    assert not np.allclose(objective, regularised.fit_result.log_likelihood)


def test_time_bin_init_is_deterministic(trajectory_data):
    a = GMM.fit(trajectory_data, 5, init="time")
    b = GMM.fit(trajectory_data.copy(), 5, init="time")
    np.testing.assert_array_equal(a.means, b.means)
    np.testing.assert_array_equal(a.covariances, b.covariances)


def test_time_bins_split_the_time_axis_into_equal_intervals(trajectory_data):
    model = GMM.fit(trajectory_data, 4, init="time", n_iter=0)
    # With 0 iterations the components are the bins: means at the bins' centres.
    np.testing.assert_allclose(model.means[:, 0], [0.25, 0.75, 1.25, 1.75], atol=0.01)


def test_fixed_iterations_from_given_parameters_are_bit_reproducible(trajectory_data):
    start = GMM.fit(trajectory_data, 4, init="kmeans", seed=3, n_iter=0)
    a = GMM.fit(trajectory_data, 4, init=start, n_iter=7)
    b = GMM.fit(trajectory_data, 4, init=start, n_iter=7)
    assert a.fit_result.n_iter == 7 and len(a.fit_result.log_likelihood) == 8
    np.testing.assert_array_equal(a.means, b.means)
    np.testing.assert_array_equal(a.covariances, b.covariances)
    np.testing.assert_array_equal(a.priors, b.priors)


def test_kmeans_init_is_seeded():
    data = three_blobs(np.random.default_rng(1))
    a = GMM.fit(data, 3, init="kmeans", seed=5, n_iter=0)
    b = GMM.fit(data, 3, init="kmeans", seed=5, n_iter=0)
    np.testing.assert_array_equal(a.means, b.means)


def test_em_recovers_separated_blobs_and_bic_picks_three():
    rng = np.random.default_rng(2)
    data = three_blobs(rng, 600)
    bics = {k: GMM.fit(data, k, init="kmeans", seed=0, max_iter=500).bic(data) for k in (1, 2, 3, 4, 5)}
    assert min(bics, key=bics.get) == 3
    model = GMM.fit(data, 3, init="kmeans", seed=0)
    found = model.means[np.argsort(model.means @ [1.0, 10.0])]
    np.testing.assert_allclose(found, [[0, 0], [4, 0], [0, 4]], atol=0.15)
    np.testing.assert_allclose(
        np.sort(model.priors),
        np.sort(np.bincount(np.argmin(((data[:, None] - found[None]) ** 2).sum(-1), 1)) / 600),
        atol=0.02,
    )


def test_convergence_stops_before_max_iter(trajectory_data):
    model = GMM.fit(trajectory_data, 4, tol=1e-4, min_iter=3, max_iter=500)
    assert model.fit_result.converged and 3 <= model.fit_result.n_iter < 500


def test_bad_input_raises_named_errors(trajectory_data):
    bad = trajectory_data.copy()
    bad[5, 1] = np.nan
    with pytest.raises(NonFiniteError, match="data"):
        GMM.fit(bad, 3)
    bad[5, 1] = np.inf
    with pytest.raises(NonFiniteError, match="data"):
        GMM.fit(bad, 3)
    with pytest.raises(ShapeError, match="data"):
        GMM.fit(trajectory_data[:, 0], 3)
    with pytest.raises(DegenerateDataError, match="datapoints"):
        GMM.fit(trajectory_data[:3], 5)
    constant = trajectory_data.copy()
    constant[:, 2] = 1.0
    with pytest.raises(DegenerateDataError, match=r"constant dimension\(s\) \[2\]"):
        GMM.fit(constant, 3)
    assert np.isfinite(GMM.fit(constant, 3, allow_constant=True, reg=1e-6).covariances).all()
    with pytest.raises(InputError, match="n_components"):
        GMM.fit(trajectory_data, 0)
    with pytest.raises(InputError, match="init"):
        GMM.fit(trajectory_data, 3, init="random")
    with pytest.raises(InputError, match="reg"):
        GMM.fit(trajectory_data, 3, reg=-1.0)
