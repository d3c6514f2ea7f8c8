"""A mixture seen in P frames: its parameters, the data layout of the EM steps, the M-step.

What EM (:mod:`tpgmm_wbc.learning.em`) and the initialisations
(:mod:`tpgmm_wbc.learning.initialization`) share: both estimate
:class:`MixtureParameters` from data weighted by responsibilities, soft ones in EM's
M-step and hard labels in an initialisation, with the same update (3.36–3.38,
3.52–3.54; the regulariser, a prior by default or a constant, is explained in
:mod:`tpgmm_wbc.learning.em`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .gaussian import LOG_2PI, precision_cholesky

__all__ = ["EMData", "MixtureParameters", "as_em_data", "maximization", "second_order_features"]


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

    def copy(self) -> MixtureParameters:
        return MixtureParameters(
            self.priors.copy(), [m.copy() for m in self.means], [c.copy() for c in self.covariances]
        )


class EMData:
    """The data of all P frames with their second-order features, computed once per fit.

    For frame ``j`` with ``X_j (N, d_j)``, ``features_j[n] = [x_i x_j for i <= j]``. Both
    EM steps then become one matrix product each over all frames at once: the quadratic
    forms ``x^T P_k x`` are ``features @ c_k`` with ``c_k`` the upper triangle of
    ``P_k`` (off-diagonal entries doubled), and the weighted second moments of the
    M-step are ``h^T features``. Data should be centred (the model classes do it), which
    keeps ``E[x x^T] - mu mu^T`` and ``x^T P x - 2 mu^T P x + mu^T P mu`` accurate in
    double precision.

    Args:
        data: P arrays ``(N, d_j)``.
    """

    def __init__(self, data: list[np.ndarray]):
        self.dims = [x.shape[1] for x in data]
        self.triu = [np.triu_indices(d) for d in self.dims]
        # One block [X_1 .. X_P | F_1 .. F_P]: the M-step's moments in one product.
        sizes = self.dims + [d * (d + 1) // 2 for d in self.dims]
        bounds = np.cumsum([0, *sizes])
        n_frames = len(data)
        self.x_slices = [slice(bounds[j], bounds[j + 1]) for j in range(n_frames)]
        self.f_slices = [slice(bounds[n_frames + j], bounds[n_frames + j + 1]) for j in range(n_frames)]
        self.doubling = [np.where(r == c, 1.0, 2.0) for r, c in self.triu]
        # Filled column by column of the (N, F) block, i.e. stored as its transpose (F, N):
        # every write is then one contiguous row (BLAS takes either layout).
        columns = np.empty((bounds[-1], data[0].shape[0]))
        for x, xs, fs in zip(data, self.x_slices, self.f_slices):
            columns[xs] = x.T
            second_order_features(columns[xs].T, out=columns[fs].T)  # x^T already contiguous: no second copy
        self.stacked = columns.T  # (N, F)

    @property
    def n_points(self) -> int:
        return self.stacked.shape[0]

    def frame(self, j: int) -> np.ndarray:
        """``X_j (N, d_j)``."""
        return self.stacked[:, self.x_slices[j]]

    def log_joint(self, params: MixtureParameters, regs: list[np.ndarray] | None = None) -> tuple[np.ndarray, float]:
        """``log pi_k + sum_j log N(X_j | mu_k^(j), Sigma_k^(j))``, ``(N, K)`` (3.51), and
        the regulariser's log-prior ``-1/2 sum_jk tr(Psi_j Sigma_jk^-1)`` (0 without
        ``regs``)."""
        log_prior = 0.0
        coefficients = np.zeros((params.n_components, self.stacked.shape[1]))
        constant = np.zeros(params.n_components)
        for j, (r, c) in enumerate(self.triu):
            u = precision_cholesky(params.covariances[j], f"covariances[frame {j}]")
            precision = u @ np.swapaxes(u, -1, -2)
            p_mu = np.einsum("kij,kj->ki", precision, params.means[j])
            coefficients[:, self.f_slices[j]] = -0.5 * precision[:, r, c] * self.doubling[j]
            coefficients[:, self.x_slices[j]] = p_mu
            log_det_prec = np.log(np.diagonal(u, axis1=-2, axis2=-1)).sum(-1)
            if regs is not None:
                # tr(Psi Sigma^-1) with diag(Sigma^-1) = row norms of U squared.
                scale = self.n_points / params.n_components
                log_prior -= 0.5 * scale * float(np.einsum("kij,kij,i->", u, u, regs[j]))
            constant += log_det_prec - 0.5 * (np.einsum("ki,ki->k", p_mu, params.means[j]) + self.dims[j] * LOG_2PI)
        with np.errstate(divide="ignore"):
            constant += np.log(params.priors)
        return self.stacked @ coefficients.T + constant, log_prior

    def moments(self, resp: np.ndarray, regs: list[np.ndarray], reg_mode: str = "prior") -> MixtureParameters:
        """M-step (3.36–3.38, 3.52–3.54) with the regulariser on the diagonal of every
        covariance: ``(N / (K N_k)) regs[j]`` for ``reg_mode="prior"`` (the MAP update),
        ``regs[j]`` itself for ``"constant"`` (pbdlib's); see :mod:`tpgmm_wbc.learning.em`."""
        weights = resp.sum(axis=0)  # (K,)
        # A component that lost all its points keeps a tiny weight instead of dividing by 0.
        safe = np.maximum(weights, 1e-300)
        averages = (resp.T @ self.stacked) / safe[:, None]
        if reg_mode == "constant":
            prior_weight = np.ones_like(safe)
        else:
            prior_weight = self.n_points / (resp.shape[1] * safe)  # (K,)
        means, covariances = [], []
        for j, (r, c) in enumerate(self.triu):
            mean = averages[:, self.x_slices[j]]
            second = averages[:, self.f_slices[j]]
            cov = np.empty((resp.shape[1], self.dims[j], self.dims[j]))
            cov[:, r, c] = second
            cov[:, c, r] = second
            cov -= mean[:, :, None] * mean[:, None, :]
            diag = np.arange(self.dims[j])
            cov[:, diag, diag] += prior_weight[:, None] * regs[j]
            means.append(mean)
            covariances.append(cov)
        return MixtureParameters(weights / weights.sum(), means, covariances)


def second_order_features(x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """``[x_i x_j for i <= j]`` of every row of ``x (N, d)``, ``(N, d (d + 1) / 2)``, in the
    order of ``np.triu_indices(d)``; written into ``out`` if given.

    Row ``i`` of the upper triangle is one broadcast product ``x_i * x[:, i:]`` (``d``
    products instead of two gathers of ``d (d + 1) / 2`` columns each,
    :func:`second_order_features_reference`; the same numbers), computed on the transposes
    so that each is contiguous; an ``out`` stored column-major (the transpose of a C array,
    as :class:`EMData` passes it) is written row by row.
    """
    n, d = x.shape
    out_t = np.empty((d * (d + 1) // 2, n)) if out is None else out.T
    x_t = np.ascontiguousarray(x.T)
    start = 0
    for i in range(d):
        np.multiply(x_t[i], x_t[i:], out=out_t[start : start + d - i])
        start += d - i
    return out_t.T


def second_order_features_reference(x: np.ndarray) -> np.ndarray:
    """:func:`second_order_features` by fancy indexing, ``(N, d (d + 1) / 2)``: the reference."""
    r, c = np.triu_indices(x.shape[1])
    return x[:, r] * x[:, c]


def as_em_data(data: list[np.ndarray] | EMData) -> EMData:
    """``data`` itself if it is an :class:`EMData`, else ``EMData(list(data))`` (P arrays ``(N, d_j)``)."""
    return data if isinstance(data, EMData) else EMData(list(data))


def maximization(
    data: list[np.ndarray] | EMData, resp: np.ndarray, regs: list[np.ndarray], reg_mode: str = "prior"
) -> MixtureParameters:
    """M-step (3.36–3.38, 3.52–3.54); see :meth:`EMData.moments`."""
    return as_em_data(data).moments(resp, regs, reg_mode)
