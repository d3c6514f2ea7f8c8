"""Matplotlib for the scenarios' figures: the headless backend, and one way to save a figure."""

from __future__ import annotations

from pathlib import Path


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig, path: Path, dpi: int = 90) -> Path:
    """Lay out, write a PNG and close ``fig``; returns ``path``."""
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    pyplot().close(fig)
    return path


def gaussian_ellipse(ax, mean, covariance, n_std: float = 1.0, **style) -> None:
    """Draw the ``n_std`` isocontour of a 2-D Gaussian (mean (2,), covariance (2, 2)) on ``ax``."""
    import numpy as np
    from matplotlib.patches import Ellipse

    values, vectors = np.linalg.eigh(np.asarray(covariance, float))
    values = np.clip(values, 0.0, None)
    angle = float(np.degrees(np.arctan2(vectors[1, 1], vectors[0, 1])))
    width, height = 2 * n_std * np.sqrt(values[1]), 2 * n_std * np.sqrt(values[0])
    ax.add_patch(Ellipse(tuple(mean), width, height, angle=angle, **style))
