"""Compiled (numba) unconstrained fast path of the QP solvers (:class:`QPSolver`).

Without inequality or equality rows, the QP ``min 1/2 x^T H x + c^T x``, ``lower <= x <= upper``
has the unconstrained optimum ``x = -H^-1 c`` as its solution when that satisfies the bounds
(what an active-set solver's first iterate would be); one within ``tolerance`` of a bound is
clipped onto it. :func:`unconstrained_optimum` computes it by Cholesky and tests it, in one
call: the coordinates whose row of H is zero off the diagonal (joints only the posture
weighs, e.g. a fixed base's legs) are solved by one division each, and only the coupled
block is factorised. The reference path is LAPACK's ``dposv`` and the numpy test
(``QPSolver(compiled=False)``); both give the same optimum to rounding.

Arrays float64: H (n, n) symmetric, c, lower, upper, x (n,); bounds may hold ``-inf``/``inf``.
"""

from __future__ import annotations

from math import sqrt

import numpy as np

from ...compiled import kernel

__all__ = ["accept_within_bounds", "unconstrained_optimum"]


@kernel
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


@kernel
def unconstrained_optimum(
    H: np.ndarray,
    c: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    bounded: bool,
    tolerance: float,
    x: np.ndarray,
    factor: np.ndarray,
    index: np.ndarray,
) -> bool:
    """``x = -H^-1 c``, accepted (True) if H is positive definite and x within the bounds
    (clipped onto them within ``tolerance``: :func:`accept_within_bounds`), else False.

    ``factor`` (n, n) and ``index`` (n,) int64 are scratch (the coupled block's Cholesky
    factor ``L``, ``H_cc = L L^T``, and its coordinates).
    """
    n = H.shape[0]
    m = 0
    for i in range(n):
        coupled = False
        for j in range(n):
            if j != i and H[i, j] != 0.0:
                coupled = True
                break
        if coupled:
            index[m] = i
            m += 1
        else:
            d = H[i, i]
            if not d > 0.0:  # not positive definite (or NaN)
                return False
            x[i] = c[i] / d
    for a in range(m):
        s = H[index[a], index[a]]
        for k in range(a):
            s -= factor[a, k] * factor[a, k]
        if not s > 0.0:
            return False
        d = sqrt(s)
        factor[a, a] = d
        for b in range(a + 1, m):
            s = H[index[b], index[a]]
            for k in range(a):
                s -= factor[b, k] * factor[a, k]
            factor[b, a] = s / d
    y = np.empty(m)
    for a in range(m):  # L y = c_c
        s = c[index[a]]
        for k in range(a):
            s -= factor[a, k] * y[k]
        y[a] = s / factor[a, a]
    for a in range(m - 1, -1, -1):  # L^T x_c = y
        s = y[a]
        for k in range(a + 1, m):
            s -= factor[k, a] * y[k]
        y[a] = s / factor[a, a]
    for a in range(m):
        x[index[a]] = y[a]
    return accept_within_bounds(x, lower, upper, bounded, tolerance)
