"""Compiled factor of a learned task weight: ``F = sqrt(scale) L^-1`` with ``Sigma = L L^T``.

The per-tick half of :func:`tpgmm_wbc.control.weights.precision_factor` (docs/method.md §7:
a learned covariance ``Sigma`` gives the weight ``W = scale Sigma^-1 = F^T F``): a skill sets
the weights of its tasks from covariances at every control tick, and numpy's and LAPACK's
per-call costs (about 16 µs for a 3 x 3 covariance) exceeded the arithmetic. The numpy path
of ``precision_factor`` is the reference (tests/control/test_weight_kernels.py).
"""

from __future__ import annotations

import math

import numpy as np

from ..compiled import kernel

#: Statuses of :func:`precision_factor_into`.
OK, NOT_FINITE, NOT_POSITIVE_DEFINITE = 0, 1, 2


@kernel
def precision_factor_into(covariance, scale, factor, weight):
    """Cholesky ``L L^T`` of the symmetric part of ``covariance`` (m, m), then
    ``factor = sqrt(scale) L^-1`` (lower triangular) and ``weight = factor^T factor`` (m, m),
    written in place. Returns :data:`OK`, :data:`NOT_FINITE` (a NaN or infinity in
    ``covariance``) or :data:`NOT_POSITIVE_DEFINITE` (a pivot not positive: the outputs are
    then undefined)."""
    m = covariance.shape[0]
    lower = np.zeros((m, m))
    for i in range(m):
        for j in range(m):
            if not math.isfinite(covariance[i, j]):
                return NOT_FINITE
    for j in range(m):
        pivot = covariance[j, j]
        for k in range(j):
            pivot -= lower[j, k] * lower[j, k]
        if not pivot > 0.0:
            return NOT_POSITIVE_DEFINITE
        root = math.sqrt(pivot)
        lower[j, j] = root
        for i in range(j + 1, m):
            value = 0.5 * (covariance[i, j] + covariance[j, i])
            for k in range(j):
                value -= lower[i, k] * lower[j, k]
            lower[i, j] = value / root
    # L^-1 by forward substitution, column by column; then the scale.
    gain = math.sqrt(scale)
    for j in range(m):
        for i in range(j):
            factor[i, j] = 0.0
        factor[j, j] = 1.0 / lower[j, j]
        for i in range(j + 1, m):
            value = 0.0
            for k in range(j, i):
                value -= lower[i, k] * factor[k, j]
            factor[i, j] = value / lower[i, i]
    for i in range(m):
        for j in range(i + 1):
            factor[i, j] *= gain
    # W = F^T F, symmetric by construction.
    for i in range(m):
        for j in range(i, m):
            value = 0.0
            for k in range(j, m):  # F lower triangular: F[k, i] F[k, j] vanishes for k < max(i, j)
                value += factor[k, i] * factor[k, j]
            weight[i, j] = value
            weight[j, i] = value
    return OK
