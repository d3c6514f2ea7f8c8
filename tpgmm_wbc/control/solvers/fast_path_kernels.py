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

__all__ = ["accept_within_bounds", "box_optimum", "unconstrained_optimum"]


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
    if not _factor_block(H, index, m, factor):
        return False
    y = np.empty(m)
    for a in range(m):
        y[a] = c[index[a]]
    _substitute(factor, m, y)  # H_cc x_c = c_c
    for a in range(m):
        x[index[a]] = y[a]
    return accept_within_bounds(x, lower, upper, bounded, tolerance)


@kernel
def _factor_block(H: np.ndarray, index: np.ndarray, m: int, factor: np.ndarray) -> bool:
    """Cholesky ``L L^T`` of ``H[index[:m]][:, index[:m]]`` into ``factor[:m, :m]`` (lower);
    False at a pivot that is not positive (or NaN)."""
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
    return True


@kernel
def _substitute(factor: np.ndarray, m: int, y: np.ndarray) -> None:
    """``y <- (L L^T)^-1 y`` in place, ``L = factor[:m, :m]``: forward, then backward."""
    for a in range(m):  # L z = y
        s = y[a]
        for k in range(a):
            s -= factor[a, k] * y[k]
        y[a] = s / factor[a, a]
    for a in range(m - 1, -1, -1):  # L^T x = z
        s = y[a]
        for k in range(a + 1, m):
            s -= factor[k, a] * y[k]
        y[a] = s / factor[a, a]


@kernel
def box_optimum(
    H: np.ndarray,
    c: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    tolerance: float,
    max_iterations: int,
    x: np.ndarray,
    factor: np.ndarray,
    index: np.ndarray,
    state: np.ndarray,
) -> bool:
    """The QP's optimum with some bounds active, by a primal-dual active set on the box.

    For a box-constrained QP whose unconstrained optimum violates a few bounds (a joint that
    the posture pulls into its limit's margin, every tick): coordinates at a bound are held
    there (``state`` -1 lower, +1 upper, 0 free), the free ones solve
    ``H_FF x_F = -(c_F + H_FA x_A)`` by Cholesky; a free coordinate beyond its bound by more
    than ``tolerance`` joins the active set, an active one whose multiplier has the wrong
    sign (the gradient ``g = H x + c`` pointing into the box) leaves it. Returns True only at
    a point that satisfies the optimality (KKT) conditions: the free coordinates within
    their bounds (clipped onto them within ``tolerance``), every active multiplier of the
    right sign (to ``1e-12`` of the gradient's scale). A strictly convex QP has one such
    point, so it is the solver's optimum to rounding. False (the solver decides) if H is
    not positive definite on the free set or ``max_iterations`` pass.

    ``factor`` (n, n), ``index`` (n,) int64 and ``state`` (n,) int64 are scratch.
    """
    n = H.shape[0]
    scale = 1.0
    for i in range(n):
        state[i] = 0
        if abs(c[i]) > scale:
            scale = abs(c[i])
    for _ in range(max_iterations):
        # the free coordinates' system
        m = 0
        for i in range(n):
            if state[i] == 0:
                index[m] = i
                m += 1
            else:
                x[i] = lower[i] if state[i] < 0 else upper[i]
        if not _factor_block(H, index, m, factor):
            return False
        y = np.empty(m)
        for a in range(m):  # H_FF x_F = -(c_F + H_FA x_A)
            i = index[a]
            s = -c[i]
            for j in range(n):
                if state[j] != 0:
                    s -= H[i, j] * x[j]
            y[a] = s
        _substitute(factor, m, y)
        changed = False
        for a in range(m):
            i = index[a]
            x[i] = y[a]
            if x[i] != x[i]:
                return False
            if x[i] < lower[i] - tolerance:
                state[i] = -1
                changed = True
            elif x[i] > upper[i] + tolerance:
                state[i] = 1
                changed = True
        if changed:
            continue
        # the multipliers of the active bounds: g_i >= 0 at a lower, <= 0 at an upper bound
        worst, worst_i = 0.0, -1
        for i in range(n):
            if state[i] == 0:
                continue
            g = c[i]
            for j in range(n):
                g += H[i, j] * x[j]
            wrong = g * state[i]  # > 0: descent leads back inside the box (the bound is not needed)
            if wrong > 1e-12 * scale and wrong > worst:
                worst, worst_i = wrong, i
        if worst_i < 0:
            for i in range(n):  # within the tolerance: onto the bound
                if x[i] < lower[i]:
                    x[i] = lower[i]
                if x[i] > upper[i]:
                    x[i] = upper[i]
            return True
        state[worst_i] = 0
    return False
