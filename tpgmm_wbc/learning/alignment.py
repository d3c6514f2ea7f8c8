"""Temporal alignment of demonstrations by dynamic time warping (thesis §5.3, docs/method.md §2).

Demonstrations of one skill differ in timing: a teacher is faster in one phase and slower in
another. :func:`align` warps every demonstration onto the timeline of one of them, the
*reference*, so that all have the reference's ``T_r`` samples and the same phase at the
same index; learning then sees the spread of the motion, not of its timing.

The warping path is computed by multi-dimensional DTW (dependent DTW, squared Euclidean
local cost) in ``dtaidistance`` (its C implementation when compiled, as in its wheels) on
*features* the caller chooses (e.g. joint angles and hand positions), standardised per
dimension over all demonstrations so that radians and metres weigh alike. The same path then
warps every array of the demonstration (joints, positions, quaternions, ...).
"""

from __future__ import annotations

from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from dtaidistance import dtw as _dtw
from dtaidistance import dtw_ndim

from ..checks import as_array
from ..errors import InputError, ShapeError
from ..geometry.quaternion import check_unit

#: dtaidistance's compiled DTW is available (its wheels ship it); without it the pure-Python
#: path is used, about 300 times slower (9 s for 1300 x 1300 samples of 20 features).
USE_C: bool = _dtw.dtw_cc is not None

REDUCTIONS = ("mean", "last")


@dataclass(frozen=True)
class AlignmentResult:
    """The demonstrations on the reference's timeline.

    Attributes:
        series: one dict per demonstration, the caller's arrays warped to ``(T_r, ...)``.
        features: ``(M, T_r, d)``, the (unstandardised) features warped the same way.
        paths: per demonstration, ``(L_m, 2)`` int: rows ``[reference index, demonstration
            index]`` of the warping path, both non-decreasing, from ``[0, 0]`` to
            ``[T_r - 1, T_m - 1]``. The reference's own path is the identity.
        reference: index of the reference demonstration.
        distances: ``(M,)``, each demonstration's DTW distance to the reference on the
            standardised features: the square root of the summed squared Euclidean
            distances along the path (dimensionless; 0 for the reference).
        mean, scale: ``(d,)``, the standardisation ``(x - mean) / scale`` used for DTW.
    """

    series: list[dict[str, np.ndarray]]
    features: np.ndarray
    paths: list[np.ndarray]
    reference: int
    distances: np.ndarray
    mean: np.ndarray
    scale: np.ndarray


def _window(window: int | None) -> int | None:
    if window is None:
        return None
    if isinstance(window, bool) or not isinstance(window, (int, np.integer)) or window < 1:
        # dtaidistance reads window=0 as "no band": rejected rather than surprising.
        raise InputError("window", "None or an int >= 1 (samples)", repr(window))
    return int(window)


def _path(reference: np.ndarray, signal: np.ndarray, window: int | None) -> tuple[np.ndarray, float]:
    """DTW path ``(L, 2)`` and distance of two checked ``(T, d)`` arrays."""
    if reference.shape[1] == 1:  # dtaidistance takes one dimension as a 1-D series
        reference, signal = reference[:, 0], signal[:, 0]
    path, distance = dtw_ndim.warping_path(
        np.ascontiguousarray(reference), np.ascontiguousarray(signal), window=window, use_c=USE_C, include_distance=True
    )
    return np.asarray(path, dtype=int).reshape(-1, 2), float(distance)


def warping_path(reference: object, signal: object, window: int | None = None) -> np.ndarray:
    """The DTW warping path of ``signal`` onto ``reference``.

    Args:
        reference: ``(T_r, d)``.
        signal: ``(T_s, d)``, the same ``d``.
        window: Sakoe–Chiba band in samples, or None for none: matched indices satisfy
            ``|i - j| < window + |T_r - T_s|`` (dtaidistance's definition).

    Returns:
        ``(L, 2)`` int, rows ``[reference index, signal index]``, both non-decreasing, from
        ``[0, 0]`` to ``[T_r - 1, T_s - 1]``. The data are used as given (no
        standardisation; :func:`align` standardises).

    Raises:
        ShapeError: if an input is not 2-D, empty, or the dimensions differ.
    """
    ref = as_array(reference, "reference", (None, None))
    sig = as_array(signal, "signal", (None, ref.shape[1]))
    for name, array in (("reference", ref), ("signal", sig)):
        if array.shape[0] == 0 or array.shape[1] == 0:
            raise ShapeError(name, "at least one sample of at least one dimension", f"shape {array.shape}")
    return _path(ref, sig, _window(window))[0]


def median_length_index(lengths: Sequence[int]) -> int:
    """Index of the demonstration whose length is the median (the lower one of an even
    count; the first of equal lengths)."""
    order = np.argsort(np.asarray(lengths), kind="stable")
    return int(order[(len(order) - 1) // 2])


def warp(values: np.ndarray, path: np.ndarray, n: int, reduce: str = "mean", quaternion: bool = False) -> np.ndarray:
    """``values (T_s, ...)`` on the reference's ``n`` samples along ``path (L, 2)``.

    Each reference index takes the mean (``reduce="mean"``) or the last (``"last"``) of the
    samples matched to it. Quaternions ``(T_s, 4)``: the matched samples are put in the
    hemisphere of the first one matched, averaged and renormalised (sign-continuous input
    stays sign-continuous).
    """
    rows, cols = path[:, 0], path[:, 1]
    starts = np.flatnonzero(np.r_[True, rows[1:] != rows[:-1]])
    if starts.size != n:
        raise ShapeError("path", f"every reference index 0..{n - 1} matched", f"{starts.size} matched")
    matched = values[cols]
    if reduce == "last":
        return matched[np.r_[starts[1:] - 1, len(rows) - 1]]
    if quaternion:
        counts = np.diff(np.r_[starts, len(rows)])
        first = np.repeat(matched[starts], counts, axis=0)
        matched = np.where((matched * first).sum(-1, keepdims=True) < 0.0, -matched, matched)
        summed = np.add.reduceat(matched, starts, axis=0)
        return summed / np.linalg.norm(summed, axis=-1, keepdims=True)
    counts = np.diff(np.r_[starts, len(rows)]).reshape(-1, *([1] * (values.ndim - 1)))
    return np.add.reduceat(matched, starts, axis=0) / counts


def standardise(features: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Per-dimension ``(mean, scale)`` over all samples of all demonstrations, ``(d,)``;
    a dimension of zero spread keeps scale 1 (it is then only centred)."""
    stacked = np.concatenate(features, axis=0)
    mean, scale = stacked.mean(axis=0), stacked.std(axis=0)
    return mean, np.where(scale > 0.0, scale, 1.0)


def _check_features(features: object) -> list[np.ndarray]:
    if isinstance(features, np.ndarray) or not isinstance(features, Sequence) or len(features) == 0:
        raise InputError("features", "a non-empty list of (T_m, d) arrays", type(features).__name__)
    checked = [as_array(f, f"features[{m}]", (None, None)) for m, f in enumerate(features)]
    d = checked[0].shape[1]
    for m, f in enumerate(checked):
        if f.shape[0] == 0 or f.shape[1] == 0 or f.shape[1] != d:
            raise ShapeError(f"features[{m}]", f"shape (T_{m} >= 1, {d})", f"shape {f.shape}")
    return checked


def _check_series(series: object, lengths: list[int], quaternions: Collection[str]) -> list[dict[str, np.ndarray]]:
    if series is None:
        return [{} for _ in lengths]
    if not isinstance(series, Sequence) or len(series) != len(lengths):
        got = f"{len(series)} items" if isinstance(series, Sequence) else type(series).__name__
        raise InputError("series", f"a list of {len(lengths)} dicts, one per demonstration", got)
    keys = None
    checked = []
    for m, (item, length) in enumerate(zip(series, lengths)):
        if not isinstance(item, Mapping):
            raise InputError(f"series[{m}]", "a dict of arrays", type(item).__name__)
        if keys is None:
            keys = set(item)
            if missing := set(quaternions) - keys:
                raise InputError("quaternions", f"keys of series ({sorted(keys)})", repr(sorted(missing)))
        elif set(item) != keys:
            raise InputError(f"series[{m}]", f"the keys {sorted(keys)}", repr(sorted(item)))
        arrays = {}
        for key, value in item.items():
            name = f"series[{m}][{key!r}]"
            array = as_array(value, name)
            if array.ndim == 0 or array.shape[0] != length or (key in quaternions and array.shape != (length, 4)):
                want = f"shape ({length}, 4)" if key in quaternions else f"shape ({length}, ...)"
                raise ShapeError(name, f"{want} (the length of features[{m}])", f"shape {array.shape}")
            if key in quaternions:
                check_unit(array, name)
            arrays[key] = array
        checked.append(arrays)
    return checked


def align(
    features: Sequence[object],
    series: Sequence[Mapping[str, object]] | None = None,
    *,
    reference: int | None = None,
    window: int | None = None,
    reduce: str = "mean",
    quaternions: Collection[str] = (),
) -> AlignmentResult:
    """Warp M demonstrations onto the timeline of a reference one by DTW.

    Args:
        features: M arrays ``(T_m, d)``: what DTW compares (e.g. joints and hand positions,
            in their own units). Standardised per dimension (z-score over all samples of
            all demonstrations; see :func:`standardise`) before DTW, so a radian and a
            metre of spread count alike.
        series: M dicts of arrays ``(T_m, ...)`` to warp along the paths (e.g. ``"joints"
            (T, n)``, ``"position" (T, 3)``, ``"orientation" (T, 4)``), the same keys in
            every dict; None for the features only.
        reference: index of the reference demonstration; default the one of median length
            (:func:`median_length_index`).
        window: Sakoe–Chiba band in samples (see :func:`warping_path`), or None.
        reduce: ``"mean"`` (the mean of the samples matched to a reference index) or
            ``"last"`` (the last of them).
        quaternions: the keys of ``series`` that hold unit quaternions ``(T_m, 4)`` (scalar
            first, sign-continuous): averaged in the hemisphere of the first sample matched
            and renormalised, so they stay unit and keep their sign.

    Returns:
        :class:`AlignmentResult`; every warped array has ``T_r`` samples.

    Raises:
        InputError: for an empty or non-list ``features``, a ``series`` of another length or
            other keys, a bad ``reference``, ``window`` or ``reduce``, or non-unit quaternions
            (QuaternionError).
        ShapeError: for features that are not 2-D or of different ``d``, and series whose
            first axis is not their demonstration's ``T_m``.
    """
    feats = _check_features(features)
    lengths = [f.shape[0] for f in feats]
    arrays = _check_series(series, lengths, quaternions)
    if reduce not in REDUCTIONS:
        raise InputError("reduce", f"one of {REDUCTIONS}", repr(reduce))
    band = _window(window)
    if reference is None:
        reference = median_length_index(lengths)
    elif isinstance(reference, bool) or not isinstance(reference, (int, np.integer)) or not 0 <= reference < len(feats):
        raise InputError("reference", f"an index in [0, {len(feats)})", repr(reference))
    reference = int(reference)

    mean, scale = standardise(feats)
    ref = (feats[reference] - mean) / scale
    n = lengths[reference]
    paths, distances, warped, warped_features = [], [], [], []
    for m, (feat, item) in enumerate(zip(feats, arrays)):
        if m == reference:
            path, distance = np.repeat(np.arange(n), 2).reshape(n, 2), 0.0
        else:
            path, distance = _path(ref, (feat - mean) / scale, band)
        paths.append(path)
        distances.append(distance)
        warped_features.append(warp(feat, path, n, reduce))
        warped.append({key: warp(v, path, n, reduce, key in quaternions) for key, v in item.items()})
    return AlignmentResult(warped, np.stack(warped_features), paths, reference, np.array(distances), mean, scale)


__all__ = [
    "REDUCTIONS",
    "USE_C",
    "AlignmentResult",
    "align",
    "median_length_index",
    "standardise",
    "warp",
    "warping_path",
]
