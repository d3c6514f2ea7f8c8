"""Time plots of a run's quantities: which arrays can be plotted and their columns over time.

A key can be plotted when its array is (T,) or (T, k) with k <= :data:`MAX_COLUMNS` (a
position, a quaternion, an error, a speed...); ``time`` is the x axis. The plot holds at most
:data:`MAX_POINTS` samples (every m-th, the last kept), so that a 4000-tick run stays light
in the browser.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..errors import InputError

MAX_COLUMNS = 4
MAX_POINTS = 1000
#: The columns' colours (x, y, z, w order of the arrays' columns).
STROKES = ("#d62728", "#2ca02c", "#1f77b4", "#7f7f7f")


def plottable(arrays: Mapping[str, np.ndarray]) -> list[str]:
    """The keys of ``arrays`` that :func:`plot_data` accepts, in the file's order."""
    return [
        name
        for name, array in arrays.items()
        if name != "time" and (array.ndim == 1 or (array.ndim == 2 and 1 <= array.shape[1] <= MAX_COLUMNS))
    ]


def plot_data(
    arrays: Mapping[str, np.ndarray], name: str, max_points: int = MAX_POINTS
) -> tuple[tuple[np.ndarray, ...], tuple[str, ...]]:
    """``((time, column 0, column 1, ...), (labels))`` of ``arrays[name]``, at most
    ``max_points`` samples each (1-D, float).

    Raises:
        InputError: ``name`` is not one of :func:`plottable`'s keys.
    """
    keys = plottable(arrays)
    if name not in keys:
        raise InputError("plot", f"one of {', '.join(keys)}", repr(name))
    time, values = np.asarray(arrays["time"], float), np.asarray(arrays[name], float)
    values = values[:, None] if values.ndim == 1 else values
    step = max(1, int(np.ceil(len(time) / max_points)))
    kept = np.unique(np.r_[np.arange(0, len(time), step), len(time) - 1])
    columns = tuple(values[kept, j] for j in range(values.shape[1]))
    labels = (name,) if len(columns) == 1 else tuple(f"{name}[{j}]" for j in range(len(columns)))
    return (time[kept], *columns), labels


def with_cursor(data: tuple[np.ndarray, ...], t: float) -> tuple[np.ndarray, ...]:
    """``data`` (:func:`plot_data`'s ``(time, columns...)``) with a cursor at time ``t`` s:
    :data:`CURSOR_SAMPLES` samples at ``t`` inserted in order (each column linearly
    interpolated, so its curve is unchanged) and one more column, ``0, 1, 0`` at those
    samples and -1 elsewhere. Drawn on a scale of its own fixed to [0, 1]
    (:data:`CURSOR_SCALE`), that column is a vertical line across the plot at ``t`` (the rest,
    at -1, is outside the plot: uPlot clips it; no NaN, which uPlot's per-pixel decimation of
    dense data does not skip). uPlot's own cursor follows the mouse only (viser sets no
    position), and uPlot's aligned data need x in order (repeated values are allowed).
    """
    time = np.asarray(data[0], float)
    t = float(np.clip(t, time[0], time[-1]))
    k = int(np.searchsorted(time, t, side="right"))
    n = len(CURSOR_LINE)
    columns = [np.insert(np.asarray(c, float), k, [np.interp(t, time, c)] * n) for c in data[1:]]
    cursor = np.full(len(time) + n, -1.0)
    cursor[k : k + n] = CURSOR_LINE
    return (np.insert(time, k, [t] * n), *columns, cursor)


#: The cursor column at its samples (up, down: the line back to the plot's bottom edge).
CURSOR_LINE = (0.0, 1.0, 0.0)
#: The plot's scales: x in seconds (not uPlot's default, dates), the cursor's [0, 1].
CURSOR_SCALE = {"x": {"time": False}, "cursor": {"auto": False, "range": (0.0, 1.0)}}
CURSOR_SERIES = {"label": "now", "scale": "cursor", "stroke": "#000000", "width": 1.0}

__all__ = [
    "CURSOR_LINE",
    "CURSOR_SCALE",
    "CURSOR_SERIES",
    "MAX_COLUMNS",
    "MAX_POINTS",
    "STROKES",
    "plot_data",
    "plottable",
    "with_cursor",
]
