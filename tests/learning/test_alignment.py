"""DTW alignment of demonstrations (learning/alignment.py; docs/method.md §2)."""

from __future__ import annotations

import numpy as np
import pytest

from tpgmm_wbc.errors import InputError, QuaternionError, ShapeError
from tpgmm_wbc.geometry import quaternion as quat
from tpgmm_wbc.learning.alignment import align, median_length_index, warping_path


def curve(t: np.ndarray) -> np.ndarray:
    """A smooth 3-D curve over ``t`` in [0, 1], amplitude about 1 per dimension: ``(T, 3)``."""
    return np.c_[np.sin(2 * np.pi * t), np.cos(3 * np.pi * t), t**2 - 0.5 * np.sin(5 * t)]


def warp_map(s: np.ndarray) -> np.ndarray:
    """A smooth monotone map of [0, 1] onto itself (slope 0.69 to 1.31)."""
    return s + 0.1 * np.sin(np.pi * s)


def identity_path(n: int) -> np.ndarray:
    return np.repeat(np.arange(n), 2).reshape(n, 2)


def test_known_warp_is_undone():
    t_ref = np.linspace(0.0, 1.0, 400)
    s = np.linspace(0.0, 1.0, 520)
    reference, signal = curve(t_ref), curve(warp_map(s))
    result = align([reference, signal], reference=0)
    aligned = result.features[1]
    amplitude = np.ptp(reference, axis=0).max()
    error = np.abs(aligned - reference).max() / amplitude
    # Uniform time normalisation (what one would do without DTW) leaves the warp in.
    naive = np.stack([np.interp(t_ref, s, signal[:, j]) for j in range(3)], axis=1)
    naive_error = np.abs(naive - reference).max() / amplitude
    assert error < 0.01  # of the peak-to-peak amplitude; measured 0.0041
    assert naive_error > 0.2  # measured 0.45
    path = result.paths[1]
    assert path[0].tolist() == [0, 0] and path[-1].tolist() == [399, 519]
    assert (np.diff(path, axis=0) >= 0).all()
    # The path follows the known map: reference time of each matched signal sample.
    assert np.abs(t_ref[path[:, 0]] - warp_map(s[path[:, 1]])).max() < 0.005  # measured 0.0013


def test_identity_warp_gives_identity_path():
    x = curve(np.linspace(0.0, 1.0, 300))
    assert np.array_equal(warping_path(x, x), identity_path(300))
    assert np.array_equal(warping_path(x, x, window=5), identity_path(300))


def test_signal_aligned_to_itself_is_exact():
    x = curve(np.linspace(0.0, 1.0, 250))
    joints = np.sin(np.arange(250)[:, None] * [0.01, 0.02])
    result = align([x, x.copy()], [{"joints": joints}, {"joints": joints.copy()}], reference=0)
    assert np.array_equal(result.paths[1], identity_path(250))
    assert np.array_equal(result.series[1]["joints"], joints)
    assert result.distances.tolist() == [0.0, 0.0]


def test_one_dimensional_features_and_last_reduction():
    t = np.linspace(0.0, 1.0, 200)
    reference = np.sin(2 * np.pi * t)[:, None]
    signal = np.sin(2 * np.pi * warp_map(np.linspace(0.0, 1.0, 260)))[:, None]
    for reduce in ("mean", "last"):
        aligned = align([reference, signal], reference=0, reduce=reduce).features[1]
        assert aligned.shape == (200, 1)
        assert np.abs(aligned - reference).max() < 0.05


def test_every_series_gets_the_reference_length_and_the_median_is_the_default():
    rng = np.random.default_rng(3)
    lengths = [130, 100, 120, 150, 110]
    t = [warp_map(np.linspace(0.0, 1.0, n)) ** (1.0 + 0.1 * rng.standard_normal()) for n in lengths]
    features = [curve(tm) for tm in t]
    series = [{"time": tm, "joints": np.c_[tm, 2 * tm], "stack": np.zeros((len(tm), 2, 3))} for tm in t]
    result = align(features, series, window=40)
    assert result.reference == median_length_index(lengths) == 2
    for item in result.series:
        assert item["time"].shape == (120,) and item["joints"].shape == (120, 2) and item["stack"].shape == (120, 2, 3)
    assert result.features.shape == (5, 120, 3)
    assert result.distances[2] == 0.0 and (result.distances[[0, 1, 3, 4]] > 0.0).all()
    # Standardised: every feature dimension has unit spread over all samples.
    stacked = (np.concatenate(features) - result.mean) / result.scale
    assert np.allclose(stacked.std(axis=0), 1.0)


def test_window_limits_the_path():
    x = curve(np.linspace(0.0, 1.0, 300))
    y = curve(warp_map(np.linspace(0.0, 1.0, 300)))
    free = warping_path(x, y)
    banded = warping_path(x, y, window=10)
    assert np.abs(free[:, 0] - free[:, 1]).max() >= 10
    assert np.abs(banded[:, 0] - banded[:, 1]).max() < 10


def test_quaternions_stay_unit_and_keep_their_hemisphere():
    t_ref = np.linspace(0.0, 1.0, 200)
    s = np.linspace(0.0, 1.0, 170)
    angles = [1.5 * t_ref, 1.5 * warp_map(s)]
    quats = [np.c_[np.cos(a / 2), np.sin(a / 2), np.zeros_like(a), np.zeros_like(a)] for a in angles]
    quats[1] = -quats[1]  # the other sign of the same rotations
    features = [np.c_[np.sin(a), np.cos(2 * a)] for a in angles]
    result = align(features, [{"q": q} for q in quats], reference=0, quaternions=["q"])
    q = result.series[1]["q"]
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
    assert (q[:, 0] < 0).all()  # the signal's own hemisphere
    assert (np.einsum("ij,ij->i", q[1:], q[:-1]) > 0).all()  # sign-continuous
    assert np.abs(quat.angle_between(q, quats[0])).max() < 0.01  # rad; measured 0.0056


def test_bad_inputs_raise_named_errors():
    x = curve(np.linspace(0.0, 1.0, 50))
    with pytest.raises(InputError, match="features"):
        align([])
    with pytest.raises(InputError, match="features"):
        align(x)  # one array, not a list of them
    with pytest.raises(ShapeError, match=r"features\[1\]"):
        align([x, x[:, :2]])
    with pytest.raises(ShapeError, match=r"features\[0\]"):
        align([x[:, 0], x])
    with pytest.raises(InputError, match="series"):
        align([x, x], [{"j": x}])
    with pytest.raises(ShapeError, match=r"series\[1\]\['j'\]"):
        align([x, x], [{"j": x}, {"j": x[:-1]}])
    with pytest.raises(InputError, match=r"series\[1\]"):
        align([x, x], [{"j": x}, {"k": x}])
    with pytest.raises(ShapeError, match=r"series\[0\]\['q'\]"):
        align([x, x], [{"q": x}, {"q": x}], quaternions=["q"])
    with pytest.raises(QuaternionError, match=r"series\[0\]\['q'\]"):
        align([x, x], [{"q": np.ones((50, 4))}, {"q": np.ones((50, 4))}], quaternions=["q"])
    with pytest.raises(InputError, match="quaternions"):
        align([x, x], [{"j": x}, {"j": x}], quaternions=["q"])
    with pytest.raises(InputError, match="reference"):
        align([x, x], reference=2)
    with pytest.raises(InputError, match="window"):
        align([x, x], window=0)
    with pytest.raises(InputError, match="reduce"):
        align([x, x], reduce="median")
    with pytest.raises(ShapeError, match="signal"):
        warping_path(x, x[:, :2])
    with pytest.raises(ShapeError, match="reference"):
        warping_path(x[:0], x)
