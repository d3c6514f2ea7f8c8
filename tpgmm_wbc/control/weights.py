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

import numpy as np
import scipy.linalg

from .errors import WeightError

# Relative tolerance for symmetry and for negative eigenvalues of a "PSD" weight.
PSD_TOLERANCE = 1e-10


def weight_matrix(value: object, m: int, name: str = "weight") -> np.ndarray:
    """Validate a weight and return it as a symmetric PSD (m, m) matrix.

    Args:
        value: a non-negative scalar (``value * I``), a non-negative (m,) vector (diagonal)
            or a symmetric PSD (m, m) matrix.
        m: task dimension.
        name: input name for errors.

    Raises:
        WeightError: wrong shape, non-finite, negative, asymmetric or indefinite.
    """
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise WeightError(name, f"a scalar, an ({m},) vector or an ({m}, {m}) matrix", repr(value)) from None
    if not np.isfinite(array).all():
        raise WeightError(name, "finite values", "NaN or infinity")
    if array.ndim == 0 or (array.ndim == 1 and array.shape[0] in (1, m)):
        diagonal = np.broadcast_to(array.reshape(-1), (m,))
        if (diagonal < 0).any():
            raise WeightError(name, "non-negative weights", f"{diagonal.min():.6g}")
        return np.diag(diagonal)
    if array.shape != (m, m):
        raise WeightError(name, f"a scalar, an ({m},) vector or an ({m}, {m}) matrix", f"shape {array.shape}")
    scale = max(np.abs(array).max(), 1e-300)
    if np.abs(array - array.T).max() > PSD_TOLERANCE * scale:
        raise WeightError(name, "a symmetric matrix", f"asymmetry {np.abs(array - array.T).max():.3g}")
    symmetric = 0.5 * (array + array.T)
    smallest = np.linalg.eigvalsh(symmetric)[0]
    if smallest < -PSD_TOLERANCE * scale:
        raise WeightError(name, "a positive semi-definite matrix", f"eigenvalue {smallest:.6g}")
    return symmetric


def weight_factor(weight: np.ndarray) -> np.ndarray:
    """A square factor ``F`` (m, m) with ``F^T F = weight`` for a validated PSD weight.

    Diagonal weights give ``diag(sqrt(w))``; positive definite ones the transposed Cholesky
    factor; singular PSD ones ``sqrt(Lambda) V^T`` from the eigendecomposition.
    """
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
    # F = sqrt(scale) L^-1: then F^T F = scale L^-T L^-1 = scale Sigma^-1. LAPACK's
    # triangular inverse directly: called for every learned task at every tick, and the
    # checks of scipy.linalg.solve_triangular cost more than the 3 x 3 solve.
    inverse, info = scipy.linalg.lapack.dtrtri(lower, lower=1)
    if info != 0:
        raise WeightError(name, "a symmetric positive definite covariance", "a singular Cholesky factor")
    return np.sqrt(scale) * inverse
