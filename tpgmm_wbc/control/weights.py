"""Task weights: validation and the square-root factor used to build the QP.

A task contributes ``1/2 || J v - b ||^2_W`` to the QP objective, with ``W`` an m x m
symmetric positive semi-definite matrix (eq. 3.61; docs/method.md §7). The controller never
forms ``J^T W J`` task by task: it stores a factor ``F`` (k x m, ``F^T F = W``) and stacks the
weighted rows ``F J`` and ``F b``, so that ``H = A^T A`` is one product for all tasks.

A learned Gaussian ``N(mu, Sigma)`` gives ``W = scale * Sigma^-1``. With ``Sigma = L L^T``
(Cholesky), ``F = sqrt(scale) L^-1`` satisfies ``F^T F = scale Sigma^-1`` without inverting
``Sigma``. ``Sigma`` is in the task coordinates' units squared (m^2, rad^2, (m/s)^2 ...), so
``W`` has the inverse units; ``scale`` (default 1) sets the importance against other tasks.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from . import weight_kernels
from .errors import WeightError

#: Relative tolerance for symmetry and for negative eigenvalues of a "PSD" weight: an
#: eigenvalue (or diagonal entry) in ``[-PSD_TOLERANCE * largest, 0)`` is rounding of a
#: zero and is clipped to exactly zero (its factor row is 0, never NaN).
PSD_TOLERANCE = 1e-10
#: Largest ratio of the largest to the smallest positive eigenvalue of a weight (its
#: condition number on the directions it weighs): 1 / PSD_TOLERANCE. A smaller eigenvalue
#: cannot be told from the rounding forgiven above, so it must be 0 or at least
#: ``largest / MAX_CONDITION``. Measured (random 6 x 6 weights): ``F^T F`` reproduces every
#: eigenvalue to 6e-7 relative at a condition number of 1e10, 2e-4 at 1e12, 60 % at 1e16.
#: (The QP itself is indifferent: on Talos, a hand weight of condition number up to 1e16
#: gives the same velocity as a least-squares solution to 1e-13 with daqp and proxqp.)
MAX_CONDITION = 1e10
#: Largest magnitude of a weight's entries. Measured on Talos with one hand's weight raised,
#: 30 ticks per value, solvers daqp, proxqp and osqp: on tasks/talos_standing.yaml (floating
#: base, feet as equality constraints, damping 1e-9, posture weight 1e-2) every tick of every
#: solver is solved at its first attempt up to 1e6; proxqp then needs the damped retry from
#: 3e6 and fails outright from 3e7, osqp retries from 1e10, daqp from 1e12. On
#: tasks/talos_hands.yaml (damping 1e-12, posture 1e-3) all three solve up to 1e12, the
#: velocity agreeing with a QR least-squares solution of the same objective to ~4e-13 x the
#: weight (4e-7 at 1e6, 0.4 at 1e12); proxqp fails from 1e13 and daqp's first attempt from
#: ~1e50 (``weight: 1e300``: every tick failed in the backend). What a solver tolerates is
#: the ratio of the largest weight to the smallest regularising one (proxqp: ~1e8; with a
#: posture weight of 1e-3 on the standing stack its retries start at 1e5): keep weights
#: within a few decades of each other.
MAX_WEIGHT = 1e6
# Positive eigenvalues of a full (non-diagonal) matrix up to this many ulps of the largest,
# times the dimension, are rounding of exact zeros (e.g. a rank-deficient A A^T).
_ROUNDING_ULPS = 64


def _shape_error(name: str, m: int, got: str) -> WeightError:
    return WeightError(name, f"a scalar, an ({m},) vector or an ({m}, {m}) matrix", got)


def _check_magnitude(array: np.ndarray, name: str) -> None:
    if not np.isfinite(array).all():
        raise WeightError(name, "finite values", "NaN or infinity")
    largest = float(np.abs(array).max(initial=0.0))
    if largest > MAX_WEIGHT:
        raise WeightError(
            name,
            f"entries of magnitude at most {MAX_WEIGHT:.0e} (weights.MAX_WEIGHT, a well-posed QP)",
            f"{largest:.6g}",
        )


def _check_condition(values: np.ndarray, largest: float, floor: float, name: str) -> None:
    """Positive eigenvalues above ``floor`` (rounding of zeros) must be >= largest / MAX_CONDITION."""
    small = values[(values > floor) & (values < largest / MAX_CONDITION)]
    if small.size:
        raise WeightError(
            name,
            f"a condition number at most {MAX_CONDITION:.0e} (weights.MAX_CONDITION): every eigenvalue 0 or "
            f">= largest / {MAX_CONDITION:.0e} = {largest / MAX_CONDITION:.3g}",
            f"eigenvalue {small.min():.6g} with largest {largest:.6g} (ratio {largest / small.min():.3g})",
        )


def _diagonal(diagonal: np.ndarray, name: str, matrix: bool = False) -> np.ndarray:
    """A validated diagonal: finite, bounded, non-negative up to the tolerance (clipped), conditioned."""
    _check_magnitude(diagonal, name)
    largest = float(diagonal.max(initial=0.0))
    if (diagonal < -PSD_TOLERANCE * max(largest, 1e-300)).any() or (largest <= 0.0 and (diagonal < 0).any()):
        if matrix:
            raise WeightError(name, "a positive semi-definite matrix", f"eigenvalue {diagonal.min():.6g}")
        raise WeightError(name, "non-negative weights", f"{diagonal.min():.6g}")
    diagonal = np.where(diagonal < 0.0, 0.0, diagonal)
    _check_condition(diagonal, largest, 0.0, name)
    return diagonal


def weight_matrix(value: object, m: int, name: str = "weight") -> np.ndarray:
    """Validate a weight and return it as a symmetric PSD (m, m) matrix.

    Args:
        value: a non-negative scalar (``value * I``), a non-negative (m,) vector (diagonal)
            or a symmetric PSD (m, m) matrix; entries at most :data:`MAX_WEIGHT` in
            magnitude, condition number at most :data:`MAX_CONDITION`. Negative
            eigenvalues (diagonal entries) within :data:`PSD_TOLERANCE` of the largest are
            rounding: they are clipped to zero.
        m: task dimension.
        name: input name for errors.

    Raises:
        WeightError: wrong shape, non-finite, too large, negative, asymmetric, indefinite
            or ill-conditioned (the message names the bound).
    """
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise _shape_error(name, m, repr(value)) from None
    if array.ndim == 0 or (array.ndim == 1 and array.shape[0] in (1, m)):
        return np.diag(_diagonal(np.broadcast_to(array.reshape(-1), (m,)).copy(), name))
    if array.shape != (m, m):
        if not np.isfinite(array).all():
            raise WeightError(name, "finite values", "NaN or infinity")
        raise _shape_error(name, m, f"shape {array.shape}")
    _check_magnitude(array, name)
    scale = max(np.abs(array).max(), 1e-300)
    if np.abs(array - array.T).max() > PSD_TOLERANCE * scale:
        raise WeightError(name, "a symmetric matrix", f"asymmetry {np.abs(array - array.T).max():.3g}")
    if np.count_nonzero(array - np.diag(np.diagonal(array))) == 0:  # diagonal: exact eigenvalues
        return np.diag(_diagonal(np.diagonal(array).copy(), name, matrix=True))
    symmetric = 0.5 * (array + array.T)
    values, vectors = np.linalg.eigh(symmetric)
    largest = max(float(values[-1]), 0.0)
    if values[0] < -PSD_TOLERANCE * scale:
        raise WeightError(name, "a positive semi-definite matrix", f"eigenvalue {values[0]:.6g}")
    _check_condition(values, largest, _ROUNDING_ULPS * m * np.finfo(float).eps * largest, name)
    if values[0] < 0.0:  # rounding of a zero eigenvalue: clip it (the factor is then exact)
        symmetric = (vectors * np.clip(values, 0.0, None)) @ vectors.T
        symmetric = 0.5 * (symmetric + symmetric.T)
    return symmetric


def weight_factor(weight: object, name: str = "weight") -> np.ndarray:
    """A square factor ``F`` (m, m) with ``F^T F = weight`` for an (m, m) PSD weight.

    The weight is validated like :func:`weight_matrix` (finite, bounded, PSD up to the
    tolerance, conditioned; tiny negative eigenvalues clipped), so the factor is always
    finite. Diagonal weights give ``diag(sqrt(w))``; positive definite ones the transposed
    Cholesky factor; singular PSD ones ``sqrt(Lambda) V^T`` from the eigendecomposition.

    Raises:
        WeightError: not a square matrix, or not a valid weight (see :func:`weight_matrix`).
    """
    array = np.asarray(weight, dtype=float)
    if array.ndim != 2 or array.shape[0] != array.shape[1]:
        raise WeightError(name, "a square (m, m) weight matrix", f"shape {array.shape}")
    return weight_and_factor(array, array.shape[0], name)[1]


def weight_and_factor(value: object, m: int, name: str = "weight") -> tuple[np.ndarray, np.ndarray]:
    """:func:`weight_matrix` of ``value`` and its factor ``F`` (``F^T F = W``), validated once."""
    weight = weight_matrix(value, m, name)
    return weight, _factor(weight)


def _factor(weight: np.ndarray) -> np.ndarray:
    """The factor of a validated weight (see :func:`weight_factor`)."""
    if np.count_nonzero(weight - np.diag(np.diagonal(weight))) == 0:
        return np.diag(np.sqrt(np.diagonal(weight)))
    try:
        return np.linalg.cholesky(weight).T
    except np.linalg.LinAlgError:
        values, vectors = np.linalg.eigh(weight)
        return np.sqrt(np.clip(values, 0.0, None))[:, None] * vectors.T


def precision_factor(covariance: object, m: int, scale: float = 1.0, name: str = "covariance") -> np.ndarray:
    """Factor ``F`` (m, m) with ``F^T F = scale * covariance^-1``, by Cholesky (no inverse).

    Args:
        covariance: (m, m) symmetric positive definite, units of the task coordinates squared.
        m: task dimension.
        scale: positive importance factor.

    Raises:
        WeightError: not (m, m), not finite, not symmetric positive definite, or scale <= 0.
    """
    return precision_factor_and_weight(covariance, m, scale, name)[0]


def precision_factor_and_weight(
    covariance: object, m: int, scale: float = 1.0, name: str = "covariance"
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`precision_factor`'s ``F`` (lower triangular) and the weight ``W = F^T F``, in one
    compiled call (:mod:`.weight_kernels`; :func:`precision_factor_reference` is its numpy
    reference). Same arguments and errors."""
    array = np.ascontiguousarray(covariance, dtype=float)
    if array.shape != (m, m):
        raise WeightError(name, f"an ({m}, {m}) covariance", f"shape {array.shape}")
    if not (math.isfinite(scale) and scale > 0):
        raise WeightError("scale", "a positive finite number", repr(scale))
    factor, weight = np.empty((m, m)), np.empty((m, m))
    status = weight_kernels.precision_factor_into(array, float(scale), factor, weight)
    if status == weight_kernels.NOT_FINITE:
        raise WeightError(name, "finite values", "NaN or infinity")
    if status != weight_kernels.OK:
        raise WeightError(name, "a symmetric positive definite covariance", "a singular or indefinite matrix")
    return factor, weight


def precision_factor_reference(covariance: object, m: int, scale: float = 1.0, name: str = "covariance") -> np.ndarray:
    """:func:`precision_factor` by numpy's Cholesky and LAPACK's triangular inverse: the
    reference of the compiled path (tests/control/test_weight_kernels.py)."""
    array = np.asarray(covariance, dtype=float)
    if array.shape != (m, m):
        raise WeightError(name, f"an ({m}, {m}) covariance", f"shape {array.shape}")
    if not np.isfinite(array).all():
        raise WeightError(name, "finite values", "NaN or infinity")
    if not (np.isfinite(scale) and scale > 0):
        raise WeightError("scale", "a positive finite number", repr(scale))
    try:
        lower = np.linalg.cholesky(0.5 * (array + array.T))
    except np.linalg.LinAlgError:
        raise WeightError(name, "a symmetric positive definite covariance", "a singular or indefinite matrix") from None
    # F = sqrt(scale) L^-1: then F^T F = scale L^-T L^-1 = scale Sigma^-1.
    inverse, info = scipy.linalg.lapack.dtrtri(lower, lower=1)
    if info != 0:
        raise WeightError(name, "a symmetric positive definite covariance", "a singular Cholesky factor")
    return np.sqrt(scale) * inverse
