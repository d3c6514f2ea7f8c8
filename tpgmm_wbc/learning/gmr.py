"""Gaussian mixture regression (3.39–3.46).

One vectorised call conditions a mixture on many inputs at once. The mixture may be the
same for every input (``means (K, D)``) or differ per input (``means (N, K, D)``, e.g. a
TP-GMM product whose frames move with time).
"""

from __future__ import annotations

import numpy as np

from ..checks import as_array
from ..errors import InputError, NonFiniteError, ShapeError
from .gaussian import FAR_FIELD, LOG_2PI, cholesky, exp_normalised, far_log_weights


class GMRResult:
    """GMR output for ``N`` inputs.

    Attributes:
        mean: ``(N, O)``, the moment-matched mean (3.45; the approximation is 3.44).
        covariance: ``(N, O, O)``, the moment-matched covariance (3.46), from centred
            moments: symmetric positive semi-definite.
        activations: ``(N, K)``, ``h_k(x_I)`` (3.43), summing to one over K.
        component_covariances: ``(K, O, O)`` or ``(N, K, O, O)``, the conditional
            covariances (3.42), which do not depend on the input.
        component_means: ``(N, K, O)``, the conditional means (3.41); computed on first
            access when the mixture is shared by all inputs (the moments need them only
            where several components have weight, and it is the largest array of the
            result). Far from the data, where a component of no weight overflows, its
            entries are 0. After the compiled product over moving frames
            (:mod:`~tpgmm_wbc.learning.product_kernel`), both the component means and
            covariances are computed on first access.
    """

    def __init__(
        self, mean, covariance, activations, component_covariances, component_means=None, affine=None, components=None
    ):
        self.mean = mean
        self.covariance = covariance
        self.activations = activations
        self._component_covariances = component_covariances
        self._component_means = component_means
        self._affine = affine  # (x', c, G) with mu_k = c_k + G_k x'  (x' = shifted input)
        # () -> (component means, component covariances), for results that formed them only
        # for the components with weight (the compiled product over moving frames).
        self._components = components

    @property
    def component_covariances(self) -> np.ndarray:
        if self._component_covariances is None:
            self._component_means, self._component_covariances = self._components()
        return self._component_covariances

    @component_covariances.setter
    def component_covariances(self, value: np.ndarray) -> None:
        self._component_covariances = value

    @property
    def component_means(self) -> np.ndarray:
        if self._component_means is None and self._components is not None:
            self._component_means, self._component_covariances = self._components()
        if self._component_means is None:
            x, c, gain = self._affine
            with np.errstate(over="ignore", invalid="ignore"):
                means = c + np.einsum("koi,ni->nko", gain, x)
            if not np.isfinite(means).all():
                means = np.where(self.activations[..., None] > 0.0, means, 0.0)
            self._component_means = means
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
        :class:`GMRResult`. Activations (3.43) are computed in log space, and the
        covariance (3.46) from centred moments, so it is positive semi-definite at any
        input. Far from the data (squared Mahalanobis distance above
        :data:`~tpgmm_wbc.learning.gaussian.FAR_FIELD` to every component) the
        activations are evaluated without forming the distances
        (:func:`~tpgmm_wbc.learning.gaussian.far_log_weights`): the component of the
        widest input marginal in the direction of the input, or for equal ones the
        nearest, takes all the weight and its conditional Gaussian is the answer
        (docs/method.md §2).

    Raises:
        NonFiniteError: naming ``x_in`` if an input is so far that the answer itself (a
            conditional mean ``~ G_k x``) is not representable in double precision.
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
    lower, lower_inv, gain, cond_cov = _conditioning(s_ii, s_oi, s_oo)

    # Far from the data, overflow is expected and handled (the far-field activations, the
    # representability check): no floating-point warnings.
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        return _regress(x, priors, means, mu_i, mu_o, lower, lower_inv, gain, cond_cov, in_idx.size)


def _conditioning(s_ii: np.ndarray, s_oi: np.ndarray, s_oo: np.ndarray) -> tuple[np.ndarray, ...]:
    """``(L, L^-1, gain, cond_cov)`` of covariance blocks ``(..., I, I)``, ``(..., O, I)``,
    ``(..., O, O)``: ``S_II = L L^T``, ``gain = S_OI S_II^-1 (..., O, I)`` and the conditional
    covariances (3.42). A scalar input (``I = 1``, e.g. time, with one mixture per input: a
    TP-GMM product over moving frames) takes the same arithmetic elementwise, without a
    factorisation and an inverse of each 1 x 1 block (:func:`_conditioning_reference`)."""
    if s_ii.shape[-1] == 1 and s_ii.ndim > 3 and (s_ii > 0.0).all():
        lower = np.sqrt(s_ii)
        lower_inv = 1.0 / lower
        half = lower_inv * np.swapaxes(s_oi, -1, -2)  # L^-1 S_IO, (..., 1, O)
        gain = np.swapaxes(lower_inv * half, -1, -2)
        cond_cov = s_oo - np.swapaxes(half, -1, -2) * half
        return lower, lower_inv, gain, 0.5 * (cond_cov + np.swapaxes(cond_cov, -1, -2))
    return _conditioning_reference(s_ii, s_oi, s_oo)


def _conditioning_reference(s_ii: np.ndarray, s_oi: np.ndarray, s_oo: np.ndarray) -> tuple[np.ndarray, ...]:
    """:func:`_conditioning` by a Cholesky factorisation and triangular inverse of every block."""
    lower = cholesky(s_ii, "covariances[in, in]")
    lower_inv = np.linalg.inv(lower)
    # gain = S_OI S_II^-1 = (L^-T L^-1 S_IO)^T
    half = lower_inv @ np.swapaxes(s_oi, -1, -2)  # L^-1 S_IO
    gain = np.swapaxes(np.swapaxes(lower_inv, -1, -2) @ half, -1, -2)
    cond_cov = s_oo - np.swapaxes(half, -1, -2) @ half
    return lower, lower_inv, gain, 0.5 * (cond_cov + np.swapaxes(cond_cov, -1, -2))


class FixedGMR:
    """:func:`gmr` of one fixed mixture ``(K, D)``, with what depends only on the mixture
    (the input blocks' Cholesky factors, the gains ``S_OI S_II^-1``, the conditional
    covariances (3.42)) computed once: for a control loop that conditions the same mixture
    on a new input every tick. ``FixedGMR(...)(x)`` equals ``gmr(..., x, ...)`` exactly
    (the same arithmetic on the same factors).

    Args: as :func:`gmr` (``priors (K,)``, ``means (K, D)``, ``covariances (K, D, D)``,
    ``in_dims``, ``out_dims``).
    """

    def __init__(self, priors: object, means: object, covariances: object, in_dims: object, out_dims: object = None):
        means = as_array(means, "means", (None, None))
        n_components, dim = means.shape
        covariances = as_array(covariances, "covariances", (n_components, dim, dim))
        self.priors = as_array(priors, "priors", (n_components,))
        in_idx = np.atleast_1d(np.asarray(in_dims, dtype=int))
        if out_dims is None:
            in_idx, out_idx = dims_complement(in_idx, dim)
        else:
            out_idx = np.atleast_1d(np.asarray(out_dims, dtype=int))
        self.n_in = in_idx.size
        self.means = means
        self.mu_i, self.mu_o = means[:, in_idx], means[:, out_idx]
        s_ii = covariances[:, in_idx[:, None], in_idx]
        s_oi = covariances[:, out_idx[:, None], in_idx]
        s_oo = covariances[:, out_idx[:, None], out_idx]
        self.lower = cholesky(s_ii, "covariances[in, in]")
        self.lower_inv = np.linalg.inv(self.lower)
        half = self.lower_inv @ np.swapaxes(s_oi, -1, -2)
        self.gain = np.swapaxes(np.swapaxes(self.lower_inv, -1, -2) @ half, -1, -2)
        cond_cov = s_oo - np.swapaxes(half, -1, -2) @ half
        self.cond_cov = 0.5 * (cond_cov + np.swapaxes(cond_cov, -1, -2))

    def __call__(self, x_in: object) -> GMRResult:
        """GMR at ``x_in`` (N, |I|) (a 1-D array: N scalar inputs when |I| = 1)."""
        x = np.asarray(x_in, dtype=float)
        if x.ndim == 1:
            x = x[:, None] if self.n_in == 1 else x[None, :]
        if x.ndim != 2 or x.shape[1] != self.n_in:
            raise ShapeError("x_in", f"shape (N, {self.n_in})", f"shape {x.shape}")
        with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
            return _regress(
                x,
                self.priors,
                self.means,
                self.mu_i,
                self.mu_o,
                self.lower,
                self.lower_inv,
                self.gain,
                self.cond_cov,
                self.n_in,
            )


def _regress(x, priors, means, mu_i, mu_o, lower, lower_inv, gain, cond_cov, n_in):
    log_det = np.log(np.diagonal(lower, axis1=-2, axis2=-1)).sum(-1)
    log_const = np.log(priors) - log_det
    diff = x[:, None, :] - mu_i  # (N, K, I)
    # Broadcast products summed over the (few) input dimensions: cheaper than einsum.
    white = (lower_inv * diff[..., None, :]).sum(-1)
    quad = (white * white).sum(-1)  # (N, K) squared Mahalanobis distances
    log_h = log_const - 0.5 * quad - 0.5 * n_in * LOG_2PI
    nearest = quad.min(axis=-1)
    if not nearest.max() <= FAR_FIELD:  # some input far from every component (or overflowed)
        far = ~(nearest <= FAR_FIELD)
        log_h[far] = _far_log_activations(x[far], mu_i, lower_inv, log_const, far)
    h = exp_normalised(log_h - log_h.max(axis=-1, keepdims=True))
    h /= h.sum(axis=-1, keepdims=True)

    if means.ndim == 2:
        mean, covariance, affine = _moments_fixed(h, x, mu_i, mu_o, gain, cond_cov)
        result = GMRResult(mean, covariance, h, cond_cov, affine=affine)
    else:
        comp_means, mean, covariance = _moments_per_input(h, diff, mu_o, gain, cond_cov)
        result = GMRResult(mean, covariance, h, cond_cov, comp_means)
    if not (np.isfinite(mean).all() and np.isfinite(covariance).all()):
        # Components with no weight whose conditional means overflowed must not enter
        # (0 * inf); what is still not finite is not representable.
        comp_means, mean, covariance = _moments_centred(h, result.component_means, cond_cov, drop_unweighted=True)
        _check_representable(x, mean, covariance, gain)
        result = GMRResult(mean, covariance, h, cond_cov, comp_means)
    return result


def _far_log_activations(x, mu_i, lower_inv, log_const, rows):
    """log h (up to a constant per row) for the inputs ``x`` far from every component:
    the expanded form of :func:`~tpgmm_wbc.learning.gaussian.far_log_weights`, whose
    whitened pieces are ``L_k^-1 u`` and ``L_k^-1 mu_k``."""
    if mu_i.ndim == 3:  # one mixture per input: keep the far rows
        mu_i, lower_inv, log_const = mu_i[rows], lower_inv[rows], log_const[rows]
    scale = np.maximum(np.abs(x).max(axis=1), 1.0)
    u = x / scale[:, None]
    white_u = (lower_inv * u[:, None, None, :]).sum(-1)  # (R, K, I)
    white_m = (lower_inv * mu_i[..., None, :]).sum(-1)  # (K, I) or (R, K, I)
    a = (white_u * white_u).sum(-1)
    b = (white_u * white_m).sum(-1)
    c = np.broadcast_to((white_m * white_m).sum(-1), a.shape)
    return far_log_weights(np.broadcast_to(log_const, a.shape), scale, a, b, c)


def _check_representable(x, mean, covariance, gain):
    """NonFiniteError naming the first input whose regression overflows."""
    bad = ~(np.isfinite(mean).all(axis=-1) & np.isfinite(covariance).all(axis=(-2, -1)))
    if bad.any():
        n = int(np.flatnonzero(bad)[0])
        # The conditional means grow as G x: about max|G|^-1 of the largest double.
        slope = float(np.abs(gain).sum(axis=-1).max(initial=0.0))
        limit = np.finfo(float).max / max(slope, 1.0)
        raise NonFiniteError(
            "x_in",
            f"inputs at which the regression is representable in double precision "
            f"(the conditional means overflow beyond |x_in| ~ {limit:.3g} for this mixture)",
            f"x_in[{n}] = {x[n].tolist()}",
        )


def _moments_fixed(h, x, mu_i, mu_o, gain, cond_cov):
    """Centred moments (3.44–3.46) for a mixture shared by all N inputs; returns the
    mean, the covariance and ``(x', c, G)`` with the conditional means ``c_k + G_k x'``.

    Each conditional mean is affine in the input taken relative to the components' mean
    input, ``mu_k(x) = c_k + G_k x'``, so the mean and the within-component part
    ``sum_k h_k Sigma_k^{O|I}`` are matrix products of ``[h, h x']`` with per-component
    constants; the spread ``sum_k h_k (mu_k - mu)(mu_k - mu)^T`` is formed only for the
    inputs where more than one component has weight (elsewhere it is zero).
    """
    n, n_in = x.shape
    k, n_out = mu_o.shape
    origin = mu_i.mean(axis=0)
    x = x - origin
    c = mu_o - np.einsum("koi,ki->ko", gain, mu_i - origin)  # (K, O): mu_k = c_k + G_k x
    g = np.transpose(gain, (0, 2, 1))  # (K, I, O): g[k, i] = G_k[:, i]
    hx = (h[:, :, None] * x[:, None, :]).reshape(n, k * n_in)
    mean = h @ c + hx @ g.reshape(k * n_in, n_out)  # (3.45)
    gains = np.transpose(g, (1, 0, 2)).reshape(n_in, k * n_out)

    def comp_means_at(rows: np.ndarray) -> np.ndarray:
        return c + (x[rows] @ gains).reshape(-1, k, n_out)

    return mean, _centred_covariance(h, mean, cond_cov, comp_means_at), (x, c, gain)


def _moments_per_input(h, diff, mu_o, gain, cond_cov):
    """As :func:`_moments_fixed` for a mixture that differs per input."""
    comp_means = mu_o + np.einsum("nkoi,nki->nko", gain, diff)  # (3.41)
    return _moments_centred(h, comp_means, cond_cov)


def _moments_centred(h, comp_means, cond_cov, drop_unweighted=False):
    """``mu = sum_k h_k mu_k`` (3.45) and
    ``Sigma = sum_k h_k (Sigma_k^{O|I} + (mu_k - mu)(mu_k - mu)^T)`` (3.46), positive
    semi-definite by construction: a weighted sum of covariances and of outer products.
    With ``drop_unweighted``, components with ``h_k = 0`` are left out exactly (their
    conditional means may have overflowed far from the data)."""
    if drop_unweighted:
        comp_means = np.where(h[..., None] > 0.0, comp_means, 0.0)
    mean = np.einsum("nk,nko->no", h, comp_means)  # (3.45)
    return comp_means, mean, _centred_covariance(h, mean, cond_cov, lambda rows: comp_means[rows])


def _centred_covariance(h, mean, cond_cov, comp_means_at):
    """(3.46) from centred moments: the within-component part ``sum_k h_k Sigma_k^{O|I}``
    for every input, the spread ``sum_k h_k (mu_k - mu)(mu_k - mu)^T`` only for the inputs
    where more than one component has weight (with one, ``h_k = 1`` and ``mu = mu_k``
    exactly: it is zero); ``comp_means_at(rows)`` gives those inputs' conditional means
    ``(R, K, O)``. Symmetrised."""
    n, k = h.shape
    n_out = mean.shape[-1]
    if cond_cov.ndim == 3:
        covariance = (h @ cond_cov.reshape(k, n_out * n_out)).reshape(n, n_out, n_out)
    else:
        covariance = np.einsum("nk,nkij->nij", h, cond_cov)
    mixed = np.flatnonzero(np.count_nonzero(h, axis=1) > 1)
    if mixed.size:
        spread = comp_means_at(mixed) - mean[mixed, None, :]
        spread *= np.sqrt(h[mixed])[:, :, None]
        covariance[mixed] += np.swapaxes(spread, -1, -2) @ spread  # (3.46)
    covariance += np.swapaxes(covariance, -1, -2)
    covariance *= 0.5
    return covariance
