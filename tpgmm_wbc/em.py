"""Expectation-maximisation for a mixture observed in P frames (3.35–3.38, 3.51–3.54).

A GMM is the case ``P = 1``. The data of frame ``j`` is ``X_j (N, d_j)``; every datapoint
is seen in every frame and the frames share the responsibilities ``h_{t,k}`` (3.51), whose
log is ``log pi_k + sum_j log N(X_t^(j) | mu_k^(j), Sigma_k^(j))`` — computed in log space,
since a product of P densities in 15 dimensions underflows quickly.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import InputError
from .gaussian import log_density, log_sum_exp, precision_cholesky


@dataclass
class MixtureParameters:
    """Parameters of a K-component mixture seen in P frames.

    Attributes:
        priors: ``(K,)``, summing to one.
        means: P arrays ``(K, d_j)``.
        covariances: P arrays ``(K, d_j, d_j)``.
    """

    priors: np.ndarray
    means: list[np.ndarray]
    covariances: list[np.ndarray]

    @property
    def n_components(self) -> int:
        return self.priors.shape[0]

    def copy(self) -> "MixtureParameters":
        return MixtureParameters(self.priors.copy(), [m.copy() for m in self.means], [c.copy() for c in self.covariances])


@dataclass
class EMResult:
    """Outcome of :func:`fit_em`.

    Attributes:
        parameters: the fitted mixture.
        log_likelihood: mean log-likelihood per datapoint, one entry per E-step; the last
            entry is that of ``parameters``.
        converged: whether the relative gain fell below the tolerance.
        n_iter: number of M-steps performed.
    """

    parameters: MixtureParameters
    log_likelihood: list[float] = field(default_factory=list)
    converged: bool = False
    n_iter: int = 0


def log_responsibilities(data: list[np.ndarray], params: MixtureParameters) -> tuple[np.ndarray, np.ndarray]:
    """``(log h (N, K), log p (N,))`` of every datapoint (3.51), in log space."""
    with np.errstate(divide="ignore"):
        joint = np.log(params.priors)[None, :].repeat(data[0].shape[0], axis=0)
    for j, x in enumerate(data):
        u = precision_cholesky(params.covariances[j], f"covariances[frame {j}]")
        joint += log_density(x, params.means[j], u)
    log_p = log_sum_exp(joint, axis=1)
    return joint - log_p[:, None], log_p


def maximization(
    data: list[np.ndarray], resp: np.ndarray, regs: list[np.ndarray]
) -> MixtureParameters:
    """M-step (3.36–3.38, 3.52–3.54) with ``regs[j] (d_j,)`` added to every diagonal."""
    weights = resp.sum(axis=0)  # (K,)
    # A component that lost all its points keeps a tiny weight instead of dividing by 0.
    safe = np.maximum(weights, 1e-300)
    priors = weights / weights.sum()
    means, covariances = [], []
    sqrt_resp = np.sqrt(resp.T)[:, :, None]  # (K, N, 1)
    for x, reg in zip(data, regs):
        mu = (resp.T @ x) / safe[:, None]
        centred = (x[None, :, :] - mu[:, None, :]) * sqrt_resp
        sigma = np.swapaxes(centred, 1, 2) @ centred / safe[:, None, None]
        sigma[:, np.arange(x.shape[1]), np.arange(x.shape[1])] += reg
        means.append(mu)
        covariances.append(sigma)
    return MixtureParameters(priors, means, covariances)


def fit_em(
    data: list[np.ndarray],
    initial: MixtureParameters,
    regs: list[np.ndarray],
    *,
    max_iter: int = 100,
    min_iter: int = 5,
    tol: float = 1e-6,
    n_iter: int | None = None,
) -> EMResult:
    """Run EM from ``initial``.

    Stops when the relative gain of the mean log-likelihood,
    ``(L_i - L_{i-1}) / |L_{i-1}|``, is below ``tol`` after at least ``min_iter``
    M-steps, or after ``max_iter`` M-steps. With ``n_iter`` it performs exactly that many
    M-steps (no convergence test): from given parameters the run is reproducible bit for
    bit.

    ``data`` must be centred per dimension by the caller if it is far from the origin
    (the model classes do it); the covariance update subtracts the component mean first,
    so there is no cancellation either way.
    """
    for key, value in (("max_iter", max_iter), ("min_iter", min_iter)):
        if int(value) != value or value < 0:
            raise InputError(key, "a non-negative integer", repr(value))
    if n_iter is not None and (int(n_iter) != n_iter or n_iter < 0):
        raise InputError("n_iter", "a non-negative integer or None", repr(n_iter))
    params = initial
    result = EMResult(params)
    steps = n_iter if n_iter is not None else max_iter
    for step in range(steps + 1):
        log_resp, log_p = log_responsibilities(data, params)
        result.log_likelihood.append(float(log_p.mean()))
        if n_iter is None and step >= max(min_iter, 1):
            previous, current = result.log_likelihood[-2:]
            if (current - previous) / max(abs(previous), 1e-300) < tol:
                result.converged = True
                break
        if step == steps:
            break
        params = maximization(data, np.exp(log_resp), regs)
        result.n_iter += 1
    result.parameters = params
    return result


def n_free_parameters(local_dims: list[int], n_components: int) -> int:
    """Free parameters of a mixture in P frames: ``K-1`` priors, and per component and
    frame ``d`` mean entries and ``d(d+1)/2`` covariance entries (for BIC)."""
    per_component = sum(d + d * (d + 1) // 2 for d in local_dims)
    return n_components - 1 + n_components * per_component
