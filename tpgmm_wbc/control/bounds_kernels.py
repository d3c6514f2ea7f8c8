"""Compiled (numba) box bounds of the IK QP: joint position limits over one tick
(docs/method.md §7, limits).

Position limits as velocity bounds: ``gain (q_min - q) / dt <= v <= gain (q_max - q) / dt``
(margins folded into ``q_min``, ``q_max``). Arrays are float64 (nv,) unless stated.
"""

from __future__ import annotations

import numpy as np

from ..compiled import kernel

__all__ = ["assign_position_bounds"]


@kernel
def assign_position_bounds(
    q: np.ndarray,
    q_start: int,
    q_lower: np.ndarray,
    q_upper: np.ndarray,
    scale: float,
    v_start: int,
    n_base: int,
    lower: np.ndarray,
    upper: np.ndarray,
) -> None:
    """``lower``, ``upper`` (nv,) of a limit on every joint (contiguous from ``v_start`` in v,
    ``q_start`` in q): ``upper = scale (q_upper - q)``, ``lower = scale (q_lower - q)``
    (``scale = gain / dt``), and the first ``n_base`` coordinates (a floating base) unbounded.
    The same operations as the numpy path (a subtraction, then the product)."""
    for i in range(n_base):
        lower[i] = -np.inf
        upper[i] = np.inf
    for i in range(q_lower.shape[0]):
        x = q[q_start + i]
        upper[v_start + i] = (q_upper[i] - x) * scale
        lower[v_start + i] = (q_lower[i] - x) * scale
