"""Gaussian mixture model fitted by EM (3.33–3.38), with GMR (3.39–3.46) and BIC."""

from __future__ import annotations

import numpy as np

from . import initialization
from .checks import as_array
from .em import EMResult, MixtureParameters, fit_em, log_responsibilities, n_free_parameters
from .errors import DegenerateDataError, InputError, ShapeError
from .gmr import GMRResult, gmr

INITS = ("time", "kmeans")


def check_regulariser(reg: object, dim: int, name: str = "reg") -> np.ndarray:
    """A diagonal regulariser ``(dim,)`` from a scalar or a vector of non-negative values."""
    values = as_array(reg, name)
    if values.ndim == 0:
        values = np.full(dim, float(values))
    if values.shape != (dim,) or (values < 0).any():
        raise InputError(name, f"a non-negative scalar or a vector of {dim}", repr(reg))
    return values


def check_training_data(x: np.ndarray, n_components: int, name: str, allow_constant: bool) -> None:
    """Raise for too few points or (unless allowed) constant dimensions."""
    if x.shape[0] < max(n_components, 2):
        raise DegenerateDataError(name, f"at least max(K, 2) = {max(n_components, 2)} datapoints", f"{x.shape[0]}")
    if not allow_constant:
        span = np.ptp(x, axis=0)
        flat = np.flatnonzero(span <= 1e-12 * np.maximum(1.0, np.abs(x).max(axis=0)))
        if flat.size:
            raise DegenerateDataError(
                name,
                "no zero-variance dimension (pass allow_constant=True to rely on the regulariser)",
                f"constant dimension(s) {flat.tolist()}",
            )


class GMM:
    """A Gaussian mixture ``sum_k pi_k N(mu_k, Sigma_k)`` (3.33).

    Args:
        priors: ``(K,)``; means: ``(K, D)``; covariances: ``(K, D, D)``.

    Build one from data with :meth:`fit`, or from explicit parameters.
    """

    def __init__(self, priors: object, means: object, covariances: object):
        self.means = as_array(means, "means", (None, None))
        k, d = self.means.shape
        self.priors = as_array(priors, "priors", (k,))
        self.covariances = as_array(covariances, "covariances", (k, d, d))
        if (self.priors < 0).any() or not np.isclose(self.priors.sum(), 1.0):
            raise InputError("priors", "non-negative values summing to 1", f"sum {self.priors.sum():.6g}")
        self.fit_result: EMResult | None = None

    @property
    def n_components(self) -> int:
        return self.means.shape[0]

    @property
    def dim(self) -> int:
        return self.means.shape[1]

    @classmethod
    def fit(
        cls,
        data: object,
        n_components: int,
        *,
        init: str | "GMM" = "time",
        reg: object = 1e-8,
        time_dim: int = 0,
        seed: int = 0,
        max_iter: int = 100,
        min_iter: int = 5,
        tol: float = 1e-6,
        n_iter: int | None = None,
        allow_constant: bool = False,
    ) -> "GMM":
        """Fit by EM.

        Args:
            data: ``(N, D)``.
            n_components: K.
            init: ``"time"`` (K equal bins of ``data[:, time_dim]``), ``"kmeans"``
                (seeded by ``seed``) or a :class:`GMM` whose parameters start EM.
            reg: covariance regulariser (scalar or ``(D,)``, in data units squared),
                added to the diagonal at every M-step as a prior: ``reg`` for a component
                of average weight (see :mod:`tpgmm_wbc.em`).
            max_iter, min_iter, tol: convergence control (see :func:`tpgmm_wbc.em.fit_em`).
            n_iter: run exactly this many iterations instead.
            allow_constant: accept zero-variance dimensions.

        The fit's log-likelihood history is in ``fit_result``.
        """
        x = as_array(data, "data", (None, None))
        k = _check_components(n_components)
        check_training_data(x, k, "data", allow_constant)
        regs = [check_regulariser(reg, x.shape[1])]
        # EM runs on centred data: the covariance is shift-invariant, the means shift back.
        offset = x.mean(axis=0)
        centred = [x - offset]
        if isinstance(init, GMM):
            if init.means.shape != (k, x.shape[1]):
                raise ShapeError("init", f"a GMM with K={k}, D={x.shape[1]}", f"K={init.n_components}, D={init.dim}")
            start = MixtureParameters(init.priors.copy(), [init.means - offset], [init.covariances.copy()])
        elif init == "time":
            start = initialization.time_bins(centred, k, regs, time_dim)
        elif init == "kmeans":
            start = initialization.kmeans(centred, k, regs, seed)
        else:
            raise InputError("init", f"one of {INITS} or a GMM", repr(init))
        result = fit_em(centred, start, regs, max_iter=max_iter, min_iter=min_iter, tol=tol, n_iter=n_iter)
        p = result.parameters
        model = cls(p.priors, p.means[0] + offset, p.covariances[0])
        model.fit_result = result
        return model

    def log_likelihood(self, data: object) -> float:
        """Mean log-likelihood per datapoint of ``data (N, D)``."""
        x = as_array(data, "data", (None, self.dim))
        params = MixtureParameters(self.priors, [self.means], [self.covariances])
        return float(log_responsibilities([x], params)[1].mean())

    def bic(self, data: object) -> float:
        """Bayesian information criterion ``-2 L + n_params log N`` (lower is better)."""
        x = as_array(data, "data", (None, self.dim))
        n = x.shape[0]
        return -2.0 * self.log_likelihood(x) * n + n_free_parameters([self.dim], self.n_components) * np.log(n)

    def regress(self, x_in: object, in_dims: object, out_dims: object | None = None) -> GMRResult:
        """GMR at ``x_in (N, |I|)`` (3.39–3.46); see :func:`tpgmm_wbc.gmr.gmr`."""
        return gmr(self.priors, self.means, self.covariances, x_in, in_dims, out_dims)


def _check_components(n_components: object) -> int:
    if isinstance(n_components, bool) or int(n_components) != n_components or n_components < 1:
        raise InputError("n_components", "a positive integer", repr(n_components))
    return int(n_components)
