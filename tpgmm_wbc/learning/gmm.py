"""Gaussian mixture model fitted by EM (3.33–3.38), with GMR (3.39–3.46) and BIC."""

from __future__ import annotations

import numpy as np

from ..checks import as_array
from ..errors import InputError
from .em import EMResult, MixtureParameters, fit_mixture, log_responsibilities, n_free_parameters
from .gmr import GMRResult, gmr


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
        init: str | GMM = "time",
        reg: object = 1e-8,
        time_dim: int = 0,
        seed: int = 0,
        max_iter: int = 100,
        min_iter: int = 5,
        tol: float = 1e-6,
        n_iter: int | None = None,
        allow_constant: bool = False,
        reg_mode: str = "prior",
    ) -> GMM:
        """Fit by EM.

        Args:
            data: ``(N, D)``.
            n_components: K.
            init: ``"time"`` (K equal bins of ``data[:, time_dim]``), ``"kmeans"``
                (seeded by ``seed``) or a :class:`GMM` whose parameters start EM.
            reg: covariance regulariser (scalar or ``(D,)``, in data units squared),
                added to the diagonal at every M-step as a prior: ``reg`` for a component
                of average weight (see :mod:`tpgmm_wbc.learning.em`).
            reg_mode: ``"prior"`` (default, the above) or ``"constant"``: ``reg`` itself on
                every covariance after each M-step, as pbdlib (its fixed points).
            max_iter, min_iter, tol: convergence control (see :func:`tpgmm_wbc.learning.em.fit_em`);
                stopping at ``max_iter`` warns with a
                :class:`~tpgmm_wbc.learning.em.ConvergenceWarning`.
            n_iter: run exactly this many iterations instead.
            allow_constant: accept zero-variance dimensions.

        The fit's log-likelihood history is in ``fit_result``.
        """
        start = MixtureParameters(init.priors, [init.means], [init.covariances]) if isinstance(init, GMM) else init
        result = fit_mixture(
            [data],
            ["data"],
            n_components,
            start,
            [reg],
            time_dim=time_dim,
            seed=seed,
            max_iter=max_iter,
            min_iter=min_iter,
            tol=tol,
            n_iter=n_iter,
            allow_constant=allow_constant,
            reg_mode=reg_mode,
        )
        p = result.parameters
        model = cls(p.priors, p.means[0], p.covariances[0])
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
        """GMR at ``x_in (N, |I|)`` (3.39–3.46); see :func:`tpgmm_wbc.learning.gmr.gmr`."""
        return gmr(self.priors, self.means, self.covariances, x_in, in_dims, out_dims)
