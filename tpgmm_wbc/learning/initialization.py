"""Initial mixture parameters for EM: equal time bins, or seeded k-means.

Both work on data seen in P frames (a GMM is ``P = 1``) and return
:class:`~tpgmm_wbc.learning.mixture.MixtureParameters` with the regulariser already on every diagonal
(the M-step of :func:`~tpgmm_wbc.learning.mixture.maximization` on hard labels, with EM's
``reg_mode``).
"""

from __future__ import annotations

import warnings

import numpy as np

from ..errors import DegenerateDataError, InputError
from .mixture import EMData, MixtureParameters, maximization


def _frames(data: list[np.ndarray] | EMData) -> list[np.ndarray]:
    """The P arrays ``(N, d_j)`` of ``data``."""
    return [data.frame(j) for j in range(len(data.dims))] if isinstance(data, EMData) else data


def _from_labels(
    data: list[np.ndarray] | EMData,
    labels: np.ndarray,
    n_components: int,
    regs: list[np.ndarray],
    what: str,
    reg_mode: str = "prior",
) -> MixtureParameters:
    counts = np.bincount(labels, minlength=n_components)
    if (counts < 2).any():
        k = int(np.argmin(counts))
        raise DegenerateDataError(
            "data", f"at least 2 points in every initial {what}", f"{counts[k]} in {what} {k} (use fewer components)"
        )
    resp = np.zeros((labels.size, n_components))
    resp[np.arange(labels.size), labels] = 1.0
    return maximization(data, resp, regs, reg_mode)


def time_bins(
    data: list[np.ndarray] | EMData,
    n_components: int,
    regs: list[np.ndarray],
    time_dim: int = 0,
    reg_mode: str = "prior",
) -> MixtureParameters:
    """Split the input axis by value into K equal intervals, one component each.

    As Calinon's ``init_tensorGMM_timeBased``: component k gets the points whose
    ``data[0][:, time_dim]`` lies in the k-th of K equal intervals of its range, with the
    mean and covariance of those points in every frame. Deterministic. ``data``: P arrays
    ``(N, d_j)``, or their :class:`~tpgmm_wbc.learning.mixture.EMData` (what a fit prepares once).
    """
    first = _frames(data)[0]
    if not 0 <= time_dim < first.shape[1]:
        raise InputError("time_dim", f"an index in [0, {first.shape[1]})", repr(time_dim))
    t = first[:, time_dim]
    low, high = float(t.min()), float(t.max())
    if high <= low:
        raise DegenerateDataError(f"data[:, {time_dim}]", "a time axis that is not constant")
    labels = np.minimum(((t - low) / (high - low) * n_components).astype(int), n_components - 1)
    return _from_labels(data, labels, n_components, regs, "time bin", reg_mode)


def kmeans(
    data: list[np.ndarray] | EMData, n_components: int, regs: list[np.ndarray], seed: int = 0, reg_mode: str = "prior"
) -> MixtureParameters:
    """k-means++ on the concatenated local data of all frames (scipy's ``kmeans2``),
    seeded: the same seed gives the same initialisation. ``data`` as :func:`time_bins`."""
    from scipy.cluster.vq import kmeans2  # imported when used: scipy.cluster costs ~0.4 s to import

    stacked = np.concatenate(_frames(data), axis=1)
    # Scale each column so no unit dominates the Euclidean distance.
    scale = stacked.std(axis=0)
    scale[scale == 0] = 1.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # scipy warns on an empty cluster; we check below
        _, labels = kmeans2(stacked / scale, n_components, minit="++", seed=np.random.default_rng(seed))
    return _from_labels(data, labels, n_components, regs, "k-means cluster", reg_mode)
