"""Gaussian mixture regression (3.39–3.46).

One vectorised call conditions a mixture on many inputs at once. The mixture may be the
same for every input (``means (K, D)``) or differ per input (``means (N, K, D)``, e.g. a
TP-GMM product whose frames move with time).
"""

from __future__ import annotations

import numpy as np

from ..checks import as_array
from ..errors import InputError, ShapeError
from .gaussian import LOG_2PI, cholesky, exp_normalised


class GMRResult:
    """GMR output for ``N`` inputs.

    Attributes:
        mean: ``(N, O)``, the moment-matched mean (3.45; the approximation is 3.44).
        covariance: ``(N, O, O)``, the moment-matched covariance (3.46).
        activations: ``(N, K)``, ``h_k(x_I)`` (3.43), summing to one over K.
        component_covariances: ``(K, O, O)`` or ``(N, K, O, O)``, the conditional
            covariances (3.42), which do not depend on the input.
        component_means: ``(N, K, O)``, the conditional means (3.41); computed on first
            access when the mixture is shared by all inputs (it is not needed for the
            moments, and is the largest array of the result).
    """

    def __init__(self, mean, covariance, activations, component_covariances, component_means=None, affine=None):
        self.mean = mean
        self.covariance = covariance
        self.activations = activations
        self.component_covariances = component_covariances
        self._component_means = component_means
        self._affine = affine  # (x', c, G) with mu_k = c_k + G_k x'  (x' = shifted input)

    @property
    def component_means(self) -> np.ndarray:
        if self._component_means is None:
            x, c, gain = self._affine
            self._component_means = c + np.einsum("koi,ni->nko", gain, x)
        return self._component_means


def dims_complement(in_dims: object, dim: int, name: str = "in_dims") -> tuple[np.ndarray, np.ndarray]:
    """``(in_dims, out_dims)`` as index arrays, the output being all other dimensions."""
    in_idx = np.atleast_1d(np.asarray(in_dims, dtype=int))
    if in_idx.size == 0 or in_idx.min() < 0 or in_idx.max() >= dim:
        raise InputError(name, f"distinct indices in [0, {dim})", repr(in_dims))
    is_output = np.ones(dim, dtype=bool)
    is_output[in_idx] = False
    if dim - is_output.sum() != in_idx.size:
        raise InputError(name, f"distinct indices in [0, {dim})", repr(in_dims))
    out_idx = np.flatnonzero(is_output)
    if out_idx.size == 0:
        raise InputError(name, "at least one dimension left as output", repr(in_dims))
    return in_idx, out_idx


def gmr(
    priors: object,
    means: object,
    covariances: object,
    x_in: object,
    in_dims: object,
    out_dims: object | None = None,
) -> GMRResult:
    """Condition a Gaussian mixture on ``x_I`` and approximate by one Gaussian.

    Args:
        priors: ``(K,)`` or ``(N, K)``.
        means: ``(K, D)`` or ``(N, K, D)``.
        covariances: ``(K, D, D)`` or ``(N, K, D, D)``.
        x_in: ``(N, |I|)`` inputs (a 1-D array is taken as N scalar inputs).
        in_dims: indices ``I`` of the input dimensions.
        out_dims: indices ``O`` of the outputs; default all other dimensions.

    Returns:
        :class:`GMRResult`. Activations (3.43) are computed in log space, so inputs far
        from every component give the nearest component's output instead of 0/0.
    """
    means = as_array(means, "means")
    if means.ndim not in (2, 3):
        raise ShapeError("means", "shape (K, D) or (N, K, D)", f"shape {means.shape}")
    n_components, dim = means.shape[-2:]
    covariances = as_array(covariances, "covariances", (*means.shape, dim))
    priors = as_array(priors, "priors", (..., n_components))
    in_idx = np.atleast_1d(np.asarray(in_dims, dtype=int))
    if out_dims is None:
        in_idx, out_idx = dims_complement(in_idx, dim)
    else:
        out_idx = np.atleast_1d(np.asarray(out_dims, dtype=int))
        for key, idx in (("in_dims", in_idx), ("out_dims", out_idx)):
            if idx.size == 0 or idx.min() < 0 or idx.max() >= dim:
                raise InputError(key, f"indices in [0, {dim})", repr(idx.tolist()))
    x = as_array(x_in, "x_in")
    if x.ndim == 1 and in_idx.size == 1:
        x = x[:, None]
    if x.ndim == 1:
        x = x[None, :]
    if x.ndim != 2 or x.shape[1] != in_idx.size:
        raise ShapeError("x_in", f"shape (N, {in_idx.size})", f"shape {x.shape}")
    if means.ndim == 3 and means.shape[0] != x.shape[0]:
        raise ShapeError("means", f"a leading axis of N={x.shape[0]} inputs", f"shape {means.shape}")

    mu_i = means[..., in_idx]
    mu_o = means[..., out_idx]
    s_ii = covariances[..., in_idx[:, None], in_idx]
    s_oi = covariances[..., out_idx[:, None], in_idx]
    s_oo = covariances[..., out_idx[:, None], out_idx]

    # Everything that depends only on the mixture is computed at the mixture's batch
    # shape, so a fixed mixture costs K factorisations, whatever N.
    lower = cholesky(s_ii, "covariances[in, in]")
    lower_inv = np.linalg.inv(lower)
    # gain = S_OI S_II^-1 = (L^-T L^-1 S_IO)^T
    half = lower_inv @ np.swapaxes(s_oi, -1, -2)  # L^-1 S_IO
    gain = np.swapaxes(np.swapaxes(lower_inv, -1, -2) @ half, -1, -2)
    cond_cov = s_oo - np.swapaxes(half, -1, -2) @ half
    cond_cov = 0.5 * (cond_cov + np.swapaxes(cond_cov, -1, -2))

    diff = x[:, None, :] - mu_i  # (N, K, I)
    # Broadcast products summed over the (few) input dimensions: cheaper than einsum.
    white = (lower_inv * diff[..., None, :]).sum(-1)
    log_det = np.log(np.diagonal(lower, axis1=-2, axis2=-1)).sum(-1)
    with np.errstate(divide="ignore"):
        log_h = np.log(priors) - 0.5 * (white * white).sum(-1) - log_det - 0.5 * in_idx.size * LOG_2PI
    h = exp_normalised(log_h - log_h.max(axis=-1, keepdims=True))
    h /= h.sum(axis=-1, keepdims=True)

    if means.ndim == 2:
        mean, covariance, (x_rel, c) = _moments_fixed(h, x, mu_i, mu_o, gain, cond_cov)
        return GMRResult(mean, covariance, h, cond_cov, affine=(x_rel, c, gain))
    comp_means, mean, covariance = _moments_per_input(h, diff, mu_o, gain, cond_cov)
    return GMRResult(mean, covariance, h, cond_cov, comp_means)


def _moments_fixed(h, x, mu_i, mu_o, gain, cond_cov):
    """Moment matching (3.44–3.46) for a mixture shared by all N inputs; returns the
    mean, the covariance and ``(x', c)`` with the conditional means ``c_k + G_k x'``.

    Each conditional mean is affine in the input, ``mu_k(x) = c_k + G_k x``, so the
    h-weighted sums over components — including ``sum_k h_k mu_k mu_k^T`` — are
    matrix products of ``[h, h x, h x x]`` with per-component constants: a few GEMMs
    instead of N small matrix products.
    """
    n, n_in = x.shape
    k, n_out = mu_o.shape
    # Inputs relative to the components' mean input keep the raw second moments small,
    # so subtracting the outer product of the mean loses no precision.
    origin = mu_i.mean(axis=0)
    x = x - origin
    c = mu_o - np.einsum("koi,ki->ko", gain, mu_i - origin)  # (K, O): mu_k = c_k + G_k x
    g = np.transpose(gain, (0, 2, 1))  # (K, I, O): g[k, i] = G_k[:, i]
    hx = (h[:, :, None] * x[:, None, :]).reshape(n, k * n_in)
    hxx = (hx[:, :, None] * x[:, None, :]).reshape(n, k * n_in * n_in)
    mean = h @ c + hx @ g.reshape(k * n_in, n_out)
    # sum_k h_k (Sigma_k + mu_k mu_k^T) in one product: the rows of the right-hand side
    # are Sigma_k + c_k c_k^T, c_k g_ki^T + g_ki c_k^T and g_ki g_kj^T.
    cc = cond_cov + c[:, :, None] * c[:, None, :]
    cg = c[:, None, :, None] * g[:, :, None, :]
    cg = cg + np.swapaxes(cg, -1, -2)
    gg = g[:, :, None, :, None] * g[:, None, :, None, :]
    weights = np.concatenate([h, hx, hxx], axis=1)
    table = np.concatenate([cc.reshape(k, -1), cg.reshape(k * n_in, -1), gg.reshape(k * n_in * n_in, -1)])
    covariance = (weights @ table).reshape(n, n_out, n_out)
    covariance -= np.einsum("ni,nj->nij", mean, mean)
    return mean, covariance, (x, c)


def _moments_per_input(h, diff, mu_o, gain, cond_cov):
    """As :func:`_moments_fixed` for a mixture that differs per input."""
    comp_means = mu_o + np.einsum("nkoi,nki->nko", gain, diff)  # (3.41)
    mean = np.einsum("nk,nko->no", h, comp_means)  # (3.45)
    spread = (comp_means - mean[:, None, :]) * np.sqrt(h)[:, :, None]
    within = np.einsum("nk,nkij->nij", h, cond_cov)
    covariance = within + np.einsum("nki,nkj->nij", spread, spread)  # (3.46)
    return comp_means, mean, covariance
