"""Compiled (numba) box bounds of the IK QP: joint position limits over one tick, and the
test of the unconstrained optimum against the bounds (docs/method.md §7, limits).

Position limits as velocity bounds: ``gain (q_min - q) / dt <= v <= gain (q_max - q) / dt``
(margins folded into ``q_min``, ``q_max``). The QP's unconstrained optimum ``x = -H^-1 c`` is
its solution when it satisfies the bounds; one within ``tolerance`` of a bound is clipped
onto it. Arrays are float64 (nv,) unless stated; bounds may hold ``-inf``/``inf``.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["accept_within_bounds", "assign_position_bounds"]


@numba.njit(cache=True, nogil=True)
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


@numba.njit(cache=True, nogil=True)
def accept_within_bounds(x: np.ndarray, lower: np.ndarray, upper: np.ndarray, bounded: bool, tolerance: float) -> bool:
    """Negate ``x`` in place (``dposv`` solved ``H x = c``) and test ``lower <= x <= upper``.

    Returns False if a coordinate violates a bound by more than ``tolerance``; otherwise the
    coordinates within ``tolerance`` outside are clipped onto their bound and True is
    returned. ``bounded=False``: no bounds (``lower``/``upper`` ignored)."""
    n = x.shape[0]
    for i in range(n):
        x[i] = -x[i]
    if not bounded:
        return True
    for i in range(n):
        if x[i] < lower[i] - tolerance or x[i] > upper[i] + tolerance or x[i] != x[i]:
            return False
    for i in range(n):
        if x[i] < lower[i]:  # np.maximum then np.minimum, as the numpy path
            x[i] = lower[i]
        if x[i] > upper[i]:
            x[i] = upper[i]
    return True
