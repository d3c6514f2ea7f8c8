"""A sweep's figures (PNG): a metric over one or two swept parameters.

* ``heatmap``: ``x`` and ``y`` the swept parameters, colour the metric. On a grid each cell
  is a tile (tile edges halfway between the values); a cell that failed is a hatched grey
  tile (the title counts them), one not run yet is left white. Cells that differ only in other swept
  parameters are averaged (said in the title). A random design is drawn as points, failed
  ones as crosses.
* ``curve``: the metric against ``x``, one line per combination of the other swept
  parameters; failed cells are crosses on the x axis.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np

from ..scenarios.plotting import pyplot, save
from .design import Cell
from .results import read_record
from .sweep_file import Figure, SweepFile

FIGURES = "figures"


def prepare() -> None:
    """Import what drawing needs (matplotlib), e.g. while waiting for the last cells."""
    pyplot()
    from matplotlib.patches import Rectangle  # noqa: F401 - the heatmaps' tiles


def _label(name: str, units: dict[str, str]) -> str:
    unit = units.get(name, "")
    return f"{name} ({unit})" if unit else name


def _edges(values: np.ndarray) -> np.ndarray:
    """Tile edges around sorted ``values``: halfway between neighbours, half a step outside."""
    if values.size == 1:
        return np.array([values[0] - 0.5, values[0] + 0.5])
    middle = 0.5 * (values[1:] + values[:-1])
    return np.concatenate([[2 * values[0] - middle[0]], middle, [2 * values[-1] - middle[-1]]])


def _points(out: Path, cells: list[Cell], figure: Figure) -> list[tuple[float, float | None, str, float]]:
    """``(x, y, status, value)`` of each cell (status ``""``: not run)."""
    points = []
    for cell in cells:
        record = read_record(out, cell.id) or {}
        status = record.get("status", "")
        value = record.get("metrics", {}).get(figure.metric) if status == "ok" else None
        y = float(cell.params[figure.y]) if figure.y else None
        points.append((float(cell.params[figure.x]), y, status, np.nan if value is None else float(value)))
    return points


def heatmap(out: Path, sweep: SweepFile, cells: list[Cell], figure: Figure, units: dict[str, str], path: Path) -> Path:
    plt = pyplot()
    points = _points(out, cells, figure)
    fig, ax = plt.subplots(figsize=(7.5, 5.5))
    others = [name for name in sweep.parameters if name not in (figure.x, figure.y)]
    title = f"{sweep.experiment}: {figure.metric}"
    if sweep.design == "random":
        ok = [(x, y, v) for x, y, s, v in points if s == "ok"]
        bad = [(x, y) for x, y, s, _ in points if s == "failed"]
        if ok:
            xs, ys, vs = map(np.array, zip(*ok))
            drawn = ax.scatter(xs, ys, c=vs, cmap="viridis", s=60, edgecolors="k", linewidths=0.3)
            fig.colorbar(drawn, ax=ax, label=_label(figure.metric, units))
        if bad:
            ax.scatter(*zip(*bad), marker="x", c="tab:red", s=60, label="failed")
            ax.legend(loc="best")
    else:
        xs = np.unique([p[0] for p in points])
        ys = np.unique([p[1] for p in points])
        sums, counts, failed = np.zeros((ys.size, xs.size)), np.zeros((ys.size, xs.size)), np.zeros((ys.size, xs.size))
        for x, y, status, value in points:
            i, j = np.searchsorted(ys, y), np.searchsorted(xs, x)
            if status == "ok":
                sums[i, j] += value
                counts[i, j] += 1
            elif status == "failed":
                failed[i, j] += 1
        values = np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)
        mesh = ax.pcolormesh(_edges(xs), _edges(ys), np.ma.masked_invalid(values), cmap="viridis", shading="flat")
        fig.colorbar(mesh, ax=ax, label=_label(figure.metric, units))
        ex, ey = _edges(xs), _edges(ys)
        from matplotlib.patches import Rectangle

        for i, j in zip(*np.nonzero((failed > 0) & (counts == 0))):
            ax.add_patch(
                Rectangle(
                    (ex[j], ey[i]), ex[j + 1] - ex[j], ey[i + 1] - ey[i], facecolor="0.8", hatch="xx", edgecolor="0.35"
                )
            )
        ax.set_xlim(ex[0], ex[-1])
        ax.set_ylim(ey[0], ey[-1])
    if others:
        title += f" (mean over {', '.join(others)})"
    statuses = [p[2] for p in points]
    title += f"\n{statuses.count('ok')} cells ok, {statuses.count('failed')} failed (hatched)"
    ax.set_xlabel(_label(figure.x, units))
    ax.set_ylabel(_label(figure.y, units))
    ax.set_title(title, fontsize=10)
    return save(fig, path)


def curve(out: Path, sweep: SweepFile, cells: list[Cell], figure: Figure, units: dict[str, str], path: Path) -> Path:
    plt = pyplot()
    others = [name for name in sweep.parameters if name != figure.x]
    lines: dict[tuple, list[tuple[float, str, float]]] = defaultdict(list)
    for cell, (x, _, status, value) in zip(cells, _points(out, cells, figure)):
        lines[tuple(cell.params[n] for n in others)].append((x, status, value))
    fig, ax = plt.subplots(figsize=(7.0, 4.5))
    for key, rows in lines.items():
        rows.sort()
        label = ", ".join(f"{n} = {v:g}" for n, v in zip(others, key)) or None
        xs = [x for x, s, _ in rows if s == "ok"]
        ax.plot(xs, [v for _, s, v in rows if s == "ok"], "o-", label=label)
    bad = [x for rows in lines.values() for x, s, _ in rows if s == "failed"]
    if bad:
        ax.plot(bad, np.zeros(len(bad)), "x", color="tab:red", markersize=9, label="failed")
    if bad or others:
        ax.legend(loc="best", fontsize=8)
    ax.set_xlabel(_label(figure.x, units))
    ax.set_ylabel(_label(figure.metric, units))
    ax.set_title(f"{sweep.experiment}: {figure.metric}", fontsize=10)
    ax.grid(alpha=0.3)
    return save(fig, path)


def save_all(out: Path, sweep: SweepFile, cells: list[Cell]) -> list[Path]:
    """Every figure of the sweep file into ``<out>/figures/``; returns their paths."""
    module = sweep.module()
    units = {p.name: p.unit for p in module.PARAMETERS} | {m.name: m.unit for m in module.METRICS[sweep.experiment]}
    paths = []
    for figure in sweep.figures:
        axes = "_".join(n for n in (figure.x, figure.y) if n)
        path = out / FIGURES / f"{figure.kind}_{figure.metric}_{axes}.png"
        path.parent.mkdir(parents=True, exist_ok=True)
        draw = heatmap if figure.kind == "heatmap" else curve
        paths.append(draw(out, sweep, cells, figure, units, path))
    return paths


__all__ = ["FIGURES", "curve", "heatmap", "prepare", "save_all"]
