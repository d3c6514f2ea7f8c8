"""The layers' geometry: covariance ellipsoids, path segments, the metrics panel's lines."""

import numpy as np
import pytest

from tpgmm_wbc.errors import InputError
from tpgmm_wbc.geometry import quaternion as quat
from tpgmm_wbc.viewer.layers import ellipsoid, segments
from tpgmm_wbc.viewer.server import metrics_lines


def test_the_ellipsoid_of_a_covariance_is_its_n_std_level_set():
    rng = np.random.default_rng(3)
    rotation = quat.to_matrix(quat.normalize(rng.normal(size=4)))
    stds = np.array([0.004, 0.01, 0.02])  # m
    sigma = rotation @ np.diag(stds**2) @ rotation.T
    axes, wxyz = ellipsoid(sigma, n_std=2.0)
    assert np.allclose(np.sort(axes), 2.0 * stds, rtol=1e-9)
    # points of the unit sphere, scaled by the axes and turned by wxyz, lie on x^T Sigma^-1 x = 4
    sphere = rng.normal(size=(50, 3))
    sphere /= np.linalg.norm(sphere, axis=1, keepdims=True)
    points = (quat.to_matrix(wxyz) @ (axes * sphere).T).T
    levels = np.einsum("ni,ij,nj->n", points, np.linalg.inv(sigma), points)
    assert np.allclose(levels, 4.0, rtol=1e-9)


def test_a_degenerate_covariance_gives_a_flat_ellipsoid_and_a_bad_one_is_refused():
    axes, _ = ellipsoid(np.diag([1e-4, 0.0, 4e-4]), n_std=1.0)
    assert np.allclose(np.sort(axes), [0.0, 0.01, 0.02])
    with pytest.raises(InputError, match="covariance"):
        ellipsoid(np.array([[1.0, 2.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]))
    with pytest.raises(InputError, match="eigenvalues >= 0"):
        ellipsoid(-np.eye(3))


def test_segments_subsample_a_path_and_keep_its_ends():
    path = np.cumsum(np.ones((1001, 3)), axis=0)
    lines = segments(path, max_segments=300)
    assert lines.shape[1:] == (2, 3) and len(lines) <= 300
    assert np.array_equal(lines[0, 0], path[0]) and np.array_equal(lines[-1, 1], path[-1])
    assert np.array_equal(lines[1:, 0], lines[:-1, 1])  # a connected polyline


def test_the_metrics_panel_shows_the_experiments_section():
    metrics = {
        "scenario": "sweeping",
        "perturb": {"P1": {"recovery_time_s": 0.123456}, "push": {"force_N": [0, 30.0, 0]}},
        "reproduce": {"rmse_m": 0.01},
    }
    lines = metrics_lines(metrics, "perturb_P1")
    assert lines == ["perturb.P1.recovery_time_s: 0.1235", "perturb.push.force_N: [0, 30, 0]"]
    assert metrics_lines(metrics, "standing") == ["scenario: sweeping"]


def test_plots_take_the_runs_small_arrays_subsampled_with_the_ends_kept():
    from tpgmm_wbc.viewer.plots import plot_data, plottable

    t = np.linspace(0.0, 1.0, 2501)
    arrays = {"time": t, "q": np.zeros((2501, 32)), "error": t**2, "hand": np.c_[t, 2 * t, 3 * t]}
    assert plottable(arrays) == ["error", "hand"]  # not time, not the 32 joints
    data, labels = plot_data(arrays, "hand", max_points=1000)
    assert labels == ("hand[0]", "hand[1]", "hand[2]") and len(data) == 4
    assert len(data[0]) <= 1001 and data[0][0] == 0.0 and data[0][-1] == 1.0
    assert np.allclose(data[2], 2 * data[0]) and np.all(np.diff(data[0]) > 0)
    with pytest.raises(InputError, match="plot: expected one of error, hand"):
        plot_data(arrays, "q")


def test_the_plot_cursor_is_a_vertical_line_at_t_and_leaves_the_curves_unchanged():
    from tpgmm_wbc.viewer.plots import with_cursor

    t = np.linspace(0.0, 1.0, 11)
    data = (t, 3 * t, t**2)
    out = with_cursor(data, 0.35)
    assert len(out) == 4 and all(len(c) == 14 for c in out)
    assert np.all(np.diff(out[0]) >= 0)  # x in order (uPlot's aligned data)
    line = np.flatnonzero(out[3] >= 0)  # on the cursor's [0, 1] scale: the rest is off the plot
    assert np.array_equal(line, [4, 5, 6]) and np.array_equal(out[3][line], [0.0, 1.0, 0.0])
    assert np.array_equal(out[0][line], [0.35] * 3) and np.isfinite(out[3]).all()
    assert np.allclose(out[1], 3 * out[0]) and np.allclose(np.delete(out[2], line), t**2)
    assert np.allclose(out[2][line], np.interp(0.35, t, t**2))
    assert np.array_equal(with_cursor(data, 7.0)[0][-3:], [1.0] * 3)  # clipped to the run
