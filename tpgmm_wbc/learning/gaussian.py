"""Pure functions on (batches of) Gaussians: Cholesky factors, log-densities, products,
conditioning.

Conventions: a batch of ``K`` Gaussians in ``D`` dimensions is ``means (..., K, D)`` and
``covariances (..., K, D, D)``. Precisions are represented by their Cholesky factor
``U`` with ``Sigma^-1 = U U^T`` (``U = L^-T`` where ``Sigma = L L^T``), so a Mahalanobis
distance is ``|(x - mu) @ U|^2`` and no covariance is ever inverted explicitly.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError, SingularMatrixError

LOG_2PI = float(np.log(2.0 * np.pi))


def cholesky(covariances: np.ndarray, name: str = "covariance") -> np.ndarray:
    """Lower Cholesky factors of a batch of SPD matrices ``(..., D, D)``.

    Raises:
        SingularMatrixError: if a matrix is not (numerically) positive definite; the
            message names ``name`` and the index of the first failing matrix.
    """
    try:
        return np.linalg.cholesky(covariances)
    except np.linalg.LinAlgError:
        batch = covariances.reshape(-1, *covariances.shape[-2:])
        for index, matrix in enumerate(batch):
            try:
                np.linalg.cholesky(matrix)
            except np.linalg.LinAlgError:
                where = np.unravel_index(index, covariances.shape[:-2]) if covariances.ndim > 2 else ()
                raise SingularMatrixError(
                    f"{name}{list(int(i) for i in where) if where else ''}",
                    "a symmetric positive definite matrix (increase the regulariser?)",
                    f"smallest eigenvalue {np.linalg.eigvalsh(0.5 * (matrix + matrix.T))[0]:.3g}",
                ) from None
        raise  # pragma: no cover - cholesky failed on the batch but on no single matrix


def precision_cholesky(covariances: np.ndarray, name: str = "covariance") -> np.ndarray:
    """``U (..., D, D)`` with ``Sigma^-1 = U U^T``: the transposed inverse Cholesky factor."""
    lower = cholesky(covariances, name)
    return np.swapaxes(np.linalg.inv(lower), -1, -2)


def log_density(x: np.ndarray, means: np.ndarray, prec_chol: np.ndarray) -> np.ndarray:
    """Log-densities of ``N`` points under ``K`` Gaussians, ``(N, K)``.

    Args:
        x: points, ``(N, D)``.
        means: ``(K, D)``.
        prec_chol: precision Cholesky factors ``(K, D, D)`` (see :func:`precision_cholesky`).

    One matrix product ``x @ [U_1 ... U_K]`` whitens the points for all components at
    once, which is what makes the E-step fast.
    """
    n_components, dim = means.shape
    stacked = np.transpose(prec_chol, (1, 0, 2)).reshape(dim, n_components * dim)
    whitened = (x @ stacked).reshape(-1, n_components, dim)
    whitened -= np.einsum("kd,kde->ke", means, prec_chol)
    mahalanobis = np.einsum("nkd,nkd->nk", whitened, whitened)
    log_det_prec = np.log(np.diagonal(prec_chol, axis1=-2, axis2=-1)).sum(-1)
    return -0.5 * (mahalanobis + dim * LOG_2PI) + log_det_prec


def log_sum_exp(values: np.ndarray, axis: int = -1) -> np.ndarray:
    """``log(sum(exp(values)))`` along ``axis`` without overflow or underflow."""
    peak = np.max(values, axis=axis, keepdims=True)
    peak = np.where(np.isfinite(peak), peak, 0.0)
    return np.squeeze(peak, axis) + np.log(np.sum(exp_normalised(values - peak), axis=axis))


def exp_normalised(log_values: np.ndarray) -> np.ndarray:
    """``exp(log_values)`` for log-probabilities, with values below ``e^-500`` set to 0.

    Both the ``exp`` of very negative numbers and later products with the tiny results
    fall into the subnormal range, where the CPU is 10-100x slower; below ``e^-500``
    (~1e-217) a probability is as good as zero, and products of what remains with
    ordinary numbers stay normal.
    """
    clipped = np.maximum(log_values, -500.0)
    values = np.exp(clipped)
    values[clipped <= -500.0] = 0.0
    return values


def product(means: np.ndarray, covariances: np.ndarray, reg: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Product of ``P`` full-rank Gaussians along axis ``-3`` of ``covariances`` (3.56).

    Args:
        means: ``(..., P, D)``.
        covariances: ``(..., P, D, D)``, each SPD.
        reg: added to the diagonal of the summed precision.

    Returns:
        ``(mean (..., D), covariance (..., D, D))`` of the (renormalised) product,
        ``Sigma = (sum_j Sigma_j^-1)^-1``, ``mu = Sigma sum_j Sigma_j^-1 mu_j``.

    For rank-deficient transformed Gaussians use
    :meth:`tpgmm_wbc.learning.task_parameters.TaskParameters.information` and :func:`from_information`.
    """
    u = precision_cholesky(covariances, "covariances")
    precisions = u @ np.swapaxes(u, -1, -2)
    information = np.einsum("...ij,...j->...i", precisions, means)
    return from_information(precisions.sum(-3), information.sum(-2), reg)


def from_information(
    precision: np.ndarray, information: np.ndarray, reg: float = 0.0, name: str = "precision"
) -> tuple[np.ndarray, np.ndarray]:
    """Moment form ``(mu, Sigma)`` of a Gaussian given in information form.

    Args:
        precision: ``Lambda (..., D, D)``, symmetric positive semi-definite.
        information: ``eta = Lambda mu``, ``(..., D)``.
        reg: ``Lambda + reg I`` is inverted: a weak zero-mean prior of variance ``1/reg``
            that keeps the result defined where no factor carries information.

    Returns:
        ``(mean (..., D), covariance (..., D, D))``. ``Lambda`` is symmetrised and factored,
        ``Lambda = L L^T``; then ``Sigma = V^T V`` with ``V = L^-1`` and ``mu = Sigma eta``:
        the covariance is a Gram matrix, symmetric and positive semi-definite whatever the
        size of ``eta`` (frames far apart change ``eta``, never ``Sigma``).

    Raises:
        SingularMatrixError: if ``Lambda + reg I`` is not numerically positive definite.
    """
    dim = precision.shape[-1]
    precision = precision + np.swapaxes(precision, -1, -2)
    precision *= 0.5
    if reg:
        precision += reg * np.eye(dim)
    try:
        lower = np.linalg.cholesky(precision)
    except np.linalg.LinAlgError:
        raise SingularMatrixError(
            name, "a positive definite summed precision (no direction may be unconstrained; use reg > 0)"
        ) from None
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        v = triangular_inverse(lower)  # V = L^-1: Sigma = V^T V
        covariance = np.swapaxes(v, -1, -2) @ v
        covariance += np.swapaxes(covariance, -1, -2)
        covariance *= 0.5
        mean = (covariance @ information[..., None])[..., 0]
    if not (np.isfinite(mean).all() and np.isfinite(covariance).all()):
        raise SingularMatrixError(name, "a well-conditioned summed precision (use reg > 0)")
    return mean, covariance


# From this many matrices on, triangular_inverse substitutes across the batch in numpy:
# LAPACK's per-matrix cost (~6 us for 15 x 15 through numpy) exceeds the substitution's.
BATCHED_SUBSTITUTION = 256


def triangular_inverse(lower: np.ndarray) -> np.ndarray:
    """``L^-1`` of lower-triangular ``L (..., D, D)`` with a non-zero diagonal.

    A batch of at least :data:`BATCHED_SUBSTITUTION` matrices (e.g. a TP-GMM product over
    800 moving frames, 8000 matrices) is inverted by forward substitution vectorised across
    the batch, ``V_iq = -(sum_{q <= p < i} L_ip V_pq) / L_ii``, ``V_ii = 1 / L_ii``, with
    the batch as the last, contiguous axis: ``D (D - 1) / 2`` operations on whole batches
    instead of one LAPACK call per matrix. Smaller batches use ``np.linalg.inv`` (the
    reference, :func:`triangular_inverse_reference`); the two agree to rounding.
    """
    dim = lower.shape[-1]
    if lower.ndim < 3 or lower.size // (dim * dim) < BATCHED_SUBSTITUTION:
        return triangular_inverse_reference(lower)
    by_entry = np.moveaxis(lower, (-2, -1), (0, 1)).copy()  # (D, D, ...)
    inverse = np.empty_like(by_entry)
    for i in range(dim):
        inverse[i, i + 1 :] = 0.0
    diag = 1.0 / np.moveaxis(np.diagonal(lower, axis1=-2, axis2=-1), -1, 0)  # (D, ...)
    for i in range(dim):
        inverse[i, i] = diag[i]
        for q in range(i):
            inverse[i, q] = -(by_entry[i, q:i] * inverse[q:i, q]).sum(0) * diag[i]
    return np.moveaxis(inverse, (0, 1), (-2, -1))  # a view (..., D, D): no second copy of the batch


def triangular_inverse_reference(lower: np.ndarray) -> np.ndarray:
    """:func:`triangular_inverse` by ``np.linalg.inv`` (LAPACK, one matrix at a time)."""
    return np.linalg.inv(lower)


# Beyond this squared Mahalanobis distance from every component, (3.43) is evaluated by
# far_log_weights: the plain quadratic form loses the difference between components to
# rounding (its error is ~1e-16 of it) and overflows beyond ~1e308.
FAR_FIELD = 1e10


def far_log_weights(
    log_const: np.ndarray, scale: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray
) -> np.ndarray:
    """Log-weights ``log_const_k - q_k / 2`` of ``R`` inputs far from ``K`` Gaussians,
    shifted per row so that the largest is 0, without forming ``q_k``.

    With the input written ``x = s u`` (``s`` = ``scale``, ``|u|_inf <= 1``), the squared
    Mahalanobis distance to a Gaussian of mean ``m_k`` and precision ``S_k`` is
    ``q_k = s^2 a_k - 2 s b_k + c_k``, ``a_k = u^T S_k u``, ``b_k = u^T S_k m_k``,
    ``c_k = m_k^T S_k m_k``. Differences are taken against the component of smallest
    ``a`` (among those of finite ``log_const``) before multiplying by ``s``: a strictly
    wider component in the direction of ``u`` wins outright (the difference of the
    quadratic terms overflows to ``+inf``), and components with the same precision
    (``a_k == a_ref``) are compared exactly by the linear term, i.e. the nearer mean in
    the direction of ``u`` wins. The result is the log of the limit of (3.43).

    Args:
        log_const: ``(R, K)``, ``log pi_k + 1/2 log det S_k`` (``-inf`` for ``pi_k = 0``).
        scale: ``(R,)``; a, b, c: ``(R, K)``.

    Returns:
        ``(R, K)``, ``<= 0`` with a 0 in every row (``-inf`` for no weight); NaN only if
        ``a``, ``b`` or ``c`` are not finite (the caller raises).
    """
    valid = np.isfinite(log_const)
    ref = np.argmin(np.where(valid, a, np.inf), axis=1)[:, None]

    def minus_ref(v: np.ndarray) -> np.ndarray:
        return v - np.take_along_axis(v, ref, axis=1)

    s = scale[:, None]
    with np.errstate(over="ignore", invalid="ignore"):
        quad = s * (s * minus_ref(a))  # >= 0 for the valid components; +inf when it overflows
        rel = np.where(valid, minus_ref(np.where(valid, log_const, 0.0)), 0.0) - 0.5 * minus_ref(c)
        rel = rel + s * minus_ref(b) - 0.5 * quad
        rel = np.where(valid & ~np.isposinf(quad), rel, -np.inf)
        top = rel.max(axis=1, keepdims=True)
        # A linear term that overflowed to +inf: those components win, equally.
        return np.where(np.isposinf(top), np.where(np.isposinf(rel), 0.0, -np.inf), rel - top)


def condition(
    mean: np.ndarray,
    covariance: np.ndarray,
    in_dims: np.ndarray,
    out_dims: np.ndarray,
    x_in: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Conditional ``N(x_O | x_I)`` of one Gaussian (3.41, 3.42).

    Args:
        mean: ``(D,)``; covariance: ``(D, D)``; in_dims, out_dims: index arrays;
        x_in: ``(..., |I|)``.

    Returns:
        ``(mean (..., |O|), covariance (|O|, |O|))``.
    """
    s_ii = covariance[np.ix_(in_dims, in_dims)]
    s_oi = covariance[np.ix_(out_dims, in_dims)]
    lower = cholesky(s_ii, "covariance[in, in]")
    # gain = S_OI S_II^-1 through two triangular solves.
    gain = np.linalg.solve(lower.T, np.linalg.solve(lower, s_oi.T)).T
    cond_mean = mean[out_dims] + (x_in - mean[in_dims]) @ gain.T
    cond_cov = covariance[np.ix_(out_dims, out_dims)] - gain @ s_oi.T
    return cond_mean, 0.5 * (cond_cov + cond_cov.T)


def independent_given(covariances: np.ndarray, given: object, first: object, second: object) -> np.ndarray:
    """Covariances under which blocks ``first`` and ``second`` are independent given ``given``.

    The cross-covariance is replaced by the part of it that ``given`` explains,
    ``Sigma_fs = Sigma_fg Sigma_gg^-1 Sigma_gs``, so the conditional cross-covariance
    ``Sigma_fs|g`` is zero. The marginals over ``(given, first)`` and ``(given, second)``
    are unchanged: it is the Gaussian ``p(g) p(f | g) p(s | g)`` built from them (the
    maximum-likelihood covariance of the graphical model ``f - g - s`` for data with these
    marginals), so it stays positive definite.

    Args:
        covariances: ``(..., D, D)``, SPD.
        given, first, second: index arrays that together partition ``range(D)``.

    Returns:
        ``(..., D, D)``.

    Raises:
        InputError: if the three index sets do not partition the dimensions.
        SingularMatrixError: if ``Sigma_gg`` is not positive definite.
    """
    covariances = np.asarray(covariances, dtype=float)
    dim = covariances.shape[-1]
    g, f, s = (np.asarray(i, dtype=int).ravel() for i in (given, first, second))
    if np.sort(np.concatenate([g, f, s])).tolist() != list(range(dim)):
        raise InputError(
            "given, first, second",
            f"index sets that partition range({dim})",
            f"{g.tolist()}, {f.tolist()}, {s.tolist()}",
        )
    s_gg = covariances[..., g[:, None], g]
    lower = cholesky(s_gg, "covariances[given, given]")
    # Sigma_gg^-1 Sigma_gs through two triangular solves.
    gain = np.linalg.solve(np.swapaxes(lower, -1, -2), np.linalg.solve(lower, covariances[..., g[:, None], s]))
    cross = covariances[..., f[:, None], g] @ gain
    out = covariances.copy()
    out[..., f[:, None], s] = cross
    out[..., s[:, None], f] = np.swapaxes(cross, -1, -2)
    return out
