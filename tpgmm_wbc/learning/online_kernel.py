"""Compiled per-tick step of :class:`tpgmm_wbc.learning.online.OnlineTPGMR`: the product of
the frames (3.56) and GMR at one scalar input (3.41–3.46), for the fixed-frames fast path
(:meth:`~tpgmm_wbc.learning.online.OnlineTPGMR.step_moving_checked`).

The same quantities as ``OnlineTPGMR._reproduce_moving`` (its numpy reference), per model
and component, in explicit loops over the small matrices (``docs/method.md`` §3, "Per
tick"):

- the moving frames' share of the product in information form, ``W^T P_jk W`` and
  ``W^T (P_jk mu_jk + P_jk W b)``, added to the fixed frames' share (ridge included). Each
  column of ``W`` is read only over its nonzero rows, and a frame of one pose with time in
  the layout of an arm's model (global ``[x, e, t]``, local ``[t, x, e]``:
  ``W = A^T``, ``A = blkdiag(1, R, Hplus(q))``, 26 of 64 entries nonzero) by loops of fixed
  length over its blocks. Skipping exact zeros of a finite ``W`` changes no sum;
- the Cholesky factor ``L`` of ``Lambda`` (outputs first, the scalar input last), the
  whitened information ``u = L^-1 eta`` and ``V = L_OO^-1``: the input marginal has precision
  ``l_II^2`` and ``s (x - m)^2 = (l_II x - u_I)^2`` (3.43), the conditional mean is
  ``V^T (u_O - l_IO x)`` (3.41) and the conditional covariance ``V^T V`` (3.42);
- the activations in log space, the ``ACTIVE`` cut-off, and the moment-matched mean (3.45)
  and covariance (3.46), symmetric by construction. Components below the cut-off have no
  weight: as in the reference, which inverts only the active ``Lambda_OO``, their ``V``,
  conditional means and covariances are not formed.

It reports instead of deciding (return value 1) where the reference path must: a failed
factorisation (a pivot not positive, or not finite), an input beyond ``near`` of every
component of some model (squared Mahalanobis distance, or NaN), whitened terms whose squared
norms reach ``border`` (where the numpy fast path's bordered factorisation could fail), or a
mean or covariance that is not finite.
"""

from __future__ import annotations

import math

import numpy as np

from ..compiled import kernel

# The nonzero rows [lo, hi) of each column of W for a frame of one pose with time, global
# dimensions [x, e, t] (an arm's model, outputs first), local [t, x, e]: x <- R^T, e <- Hplus^T, t <- 1.
POSE_LO = np.array([1, 1, 1, 4, 4, 4, 4, 0])
POSE_HI = np.array([4, 4, 4, 8, 8, 8, 8, 1])


@kernel
def _support(W: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> bool:
    """Each column's nonzero rows ``[lo, hi)`` of ``W (d, D)`` into ``lo``, ``hi`` ``(D,)``;
    whether ``W`` has the zeros of a pose frame of an arm's layout (:data:`POSE_LO`)."""
    d, D = W.shape
    pose = D == 8 and d == 8
    for g in range(D):
        first, last = d, 0
        for m in range(d):
            if W[m, g] != 0.0:
                if first == d:
                    first = m
                last = m + 1
        lo[g], hi[g] = first, max(first, last)
        if pose and lo[g] < hi[g] and (lo[g] < POSE_LO[g] or hi[g] > POSE_HI[g]):
            pose = False
    return pose


@kernel
def _add_frame(
    P: np.ndarray,
    p_mu: np.ndarray,
    W: np.ndarray,
    b: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    pw: np.ndarray,
    local: np.ndarray,
    lam: np.ndarray,
    eta: np.ndarray,
) -> None:
    """``lam += W^T P W`` (lower triangle) and ``eta += W^T (p_mu + P W b)`` for one frame and
    component: ``P (d, d)``, ``p_mu (d,)``, ``W (d, D)`` with column supports ``lo``, ``hi``,
    ``b (D,)``; ``pw (d, D)`` and ``local (d,)`` are work space."""
    d, D = W.shape
    for row in range(d):
        acc_local = p_mu[row]
        for g in range(D):
            acc = 0.0
            for m in range(lo[g], hi[g]):
                acc += P[row, m] * W[m, g]
            pw[row, g] = acc
            acc_local += acc * b[g]
        local[row] = acc_local
    for g in range(D):
        acc_eta = 0.0
        for m in range(lo[g], hi[g]):
            acc_eta += W[m, g] * local[m]
        eta[g] += acc_eta
        for h in range(g + 1):
            acc = 0.0
            for m in range(lo[g], hi[g]):
                acc += W[m, g] * pw[m, h]
            lam[g, h] += acc


@kernel
def _add_pose_frame(
    P: np.ndarray,
    p_mu: np.ndarray,
    W: np.ndarray,
    b: np.ndarray,
    pw: np.ndarray,
    local: np.ndarray,
    lam: np.ndarray,
    eta: np.ndarray,
) -> None:
    """:func:`_add_frame` for ``W (8, 8)`` with the zeros of a pose frame (:data:`POSE_LO`):
    the same sums over the same nonzero entries, by loops of fixed length."""
    for row in range(8):
        for g in range(3):
            pw[row, g] = P[row, 1] * W[1, g] + P[row, 2] * W[2, g] + P[row, 3] * W[3, g]
        for g in range(3, 7):
            pw[row, g] = P[row, 4] * W[4, g] + P[row, 5] * W[5, g] + P[row, 6] * W[6, g] + P[row, 7] * W[7, g]
        pw[row, 7] = P[row, 0] * W[0, 7]
        acc_local = p_mu[row]
        for g in range(8):
            acc_local += pw[row, g] * b[g]
        local[row] = acc_local
    for g in range(3):
        eta[g] += W[1, g] * local[1] + W[2, g] * local[2] + W[3, g] * local[3]
        for h in range(g + 1):
            lam[g, h] += W[1, g] * pw[1, h] + W[2, g] * pw[2, h] + W[3, g] * pw[3, h]
    for g in range(3, 7):
        eta[g] += W[4, g] * local[4] + W[5, g] * local[5] + W[6, g] * local[6] + W[7, g] * local[7]
        for h in range(g + 1):
            lam[g, h] += W[4, g] * pw[4, h] + W[5, g] * pw[5, h] + W[6, g] * pw[6, h] + W[7, g] * pw[7, h]
    eta[7] += W[0, 7] * local[0]
    for h in range(8):
        lam[7, h] += W[0, 7] * pw[0, h]


@kernel
def moving_step(
    lam_fixed: np.ndarray,
    eta_fixed: np.ndarray,
    precision: np.ndarray,
    p_mu: np.ndarray,
    log_priors: np.ndarray,
    W: np.ndarray,
    b: np.ndarray,
    x: np.ndarray,
    columns: np.ndarray,
    near: float,
    active: float,
    border: float,
    mean: np.ndarray,
    covariance: np.ndarray,
) -> int:
    """Product of frames and GMR at a scalar input for ``B`` models, into ``mean`` and
    ``covariance``.

    Shapes (float64; global dimensions ordered outputs first, the input last, ``O = D - 1``;
    the moving frames' local dimension ``d = D``):

    - ``lam_fixed (B, K, D, D)``, ``eta_fixed (B, K, D)``: the fixed frames' share of the
      summed precision and information (ridge included; the lower triangle is read);
    - ``precision (B, M, K, d, d)``, ``p_mu (B, M, K, d)``: the moving frames' local
      precisions ``P_jk`` and ``P_jk mu_jk``;
    - ``log_priors (B, K)``;
    - ``W (B, M, d, D)``, ``b (B, M, D)``: the moving frames' left inverses and origins
      (``M = 0`` allowed), their global dimensions in any order: ``columns (D,)`` lists them
      in the kernel's (``W[..., columns]``, ``b[..., columns]``; ``arange(D)`` when already so);
    - ``x (B, 1)``: the input of each model;
    - out: ``mean (B, O)``, ``covariance (B, O, O)``.

    Returns 0; 1 where the reference path must decide; 2 for a ``W``, ``b`` or ``x`` that is
    not finite (the outputs are then unspecified).
    """
    n, k_count, D = lam_fixed.shape[0], lam_fixed.shape[1], lam_fixed.shape[2]
    n_moving, d = W.shape[1], W.shape[2]
    n_out = D - 1
    frames = np.empty((n_moving, d, D))  # one model's moving frames, columns in order
    origins = np.empty((n_moving, D))
    lower = np.empty((k_count, D, D))  # Lambda, then its Cholesky factor, per component
    eta = np.empty(D)
    pw = np.empty((d, D))
    local = np.empty(d)
    u = np.empty((k_count, D))
    inv_diag = np.empty((k_count, D))  # the reciprocals of the factor's diagonal
    lo = np.empty((n_moving, D), np.int64)
    hi = np.empty((n_moving, D), np.int64)
    pose = np.empty(n_moving, np.bool_)
    h = np.empty(k_count)
    means = np.empty((k_count, n_out))
    v = np.empty((k_count, n_out, n_out))  # V = L_OO^-1 of each component
    finite = True  # every argument of every model, before any model may hand over to the reference
    for bi in range(n):
        finite &= math.isfinite(x[bi, 0])
        for j in range(n_moving):
            for g in range(D):
                finite &= math.isfinite(b[bi, j, g])
                for m in range(d):
                    finite &= math.isfinite(W[bi, j, m, g])
    if not finite:
        return 2
    for bi in range(n):
        xb = x[bi, 0]
        for j in range(n_moving):
            for g in range(D):
                column = columns[g]
                origins[j, g] = b[bi, j, column]
                for m in range(d):
                    frames[j, m, g] = W[bi, j, m, column]
            pose[j] = _support(frames[j], lo[j], hi[j])
        # Pass 1, every component: the product, its factorisation and the activation (3.43).
        nearest = np.inf
        for k in range(k_count):
            lam = lower[k]
            for g in range(D):
                eta[g] = eta_fixed[bi, k, g]
                for c in range(g + 1):
                    lam[g, c] = lam_fixed[bi, k, g, c]
            for j in range(n_moving):
                if pose[j]:
                    _add_pose_frame(precision[bi, j, k], p_mu[bi, j, k], frames[j], origins[j], pw, local, lam, eta)
                else:
                    _add_frame(
                        precision[bi, j, k], p_mu[bi, j, k], frames[j], origins[j], lo[j], hi[j], pw, local, lam, eta
                    )
            # Cholesky factorisation in place (lower triangle), then u = L^-1 eta. Divisions
            # by a pivot are products with its reciprocal (one division per pivot).
            for c in range(D):
                pivot = lam[c, c]
                for m in range(c):
                    pivot -= lam[c, m] * lam[c, m]
                if not pivot > 0.0:  # not positive, or NaN
                    return 1
                pivot = math.sqrt(pivot)
                lam[c, c] = pivot
                inv = 1.0 / pivot
                inv_diag[k, c] = inv
                for r in range(c + 1, D):
                    acc = lam[r, c]
                    for m in range(c):
                        acc -= lam[r, m] * lam[c, m]
                    lam[r, c] = acc * inv
            whitened = 0.0
            for r in range(D):
                acc = eta[r]
                for m in range(r):
                    acc -= lam[r, m] * u[k, m]
                u[k, r] = acc * inv_diag[k, r]
                whitened += u[k, r] * u[k, r]
            if not whitened < border:
                return 1
            l_ii = lam[n_out, n_out]
            quad = l_ii * xb - u[k, n_out]
            quad *= quad
            if quad < nearest:
                nearest = quad
            h[k] = log_priors[bi, k] + 0.5 * (math.log(l_ii * l_ii) - quad)
        if not nearest <= near:  # far from every component, or NaN
            return 1
        # The activations, normalised; below ACTIVE of the largest without weight.
        top = -np.inf
        for k in range(k_count):
            if h[k] > top:
                top = h[k]
        total = 0.0
        for k in range(k_count):
            weight = math.exp(h[k] - top)
            if not weight > active:
                weight = 0.0
            h[k] = weight
            total += weight
        # Pass 2, the components with weight: V = L_OO^-1 (lower triangular, by columns), the
        # conditional mean V^T (u_O - l_IO x) (3.41).
        for k in range(k_count):
            h[k] /= total
            if h[k] == 0.0:
                continue
            lam = lower[k]
            vk = v[k]
            spread = 0.0
            for c in range(n_out):
                vk[c, c] = inv_diag[k, c]
                spread += vk[c, c] * vk[c, c]
                for r in range(c + 1, n_out):
                    acc = 0.0
                    for m in range(c, r):
                        acc -= lam[r, m] * vk[m, c]
                    vk[r, c] = acc * inv_diag[k, r]
                    spread += vk[r, c] * vk[r, c]
            if not spread < border:
                return 1
            for r in range(n_out):
                acc = 0.0
                for m in range(r, n_out):
                    acc += vk[m, r] * (u[k, m] - lam[n_out, m] * xb)
                means[k, r] = acc
        # Moment matching (3.45), (3.46).
        for r in range(n_out):
            acc = 0.0
            for k in range(k_count):
                if h[k] > 0.0:
                    acc += h[k] * means[k, r]
            if not math.isfinite(acc):
                return 1
            mean[bi, r] = acc
        for r in range(n_out):
            for c in range(r + 1):
                acc = 0.0
                for k in range(k_count):
                    if h[k] > 0.0:
                        vk = v[k]
                        within = 0.0
                        for m in range(r, n_out):  # (V^T V)[r, c], V lower triangular, c <= r
                            within += vk[m, r] * vk[m, c]
                        acc += h[k] * (within + (means[k, r] - mean[bi, r]) * (means[k, c] - mean[bi, c]))
                if not math.isfinite(acc):
                    return 1
                covariance[bi, r, c] = acc
                covariance[bi, c, r] = acc
    return 0
