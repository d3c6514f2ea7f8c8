"""Expectation-maximisation for a mixture observed in P frames (3.35–3.38, 3.51–3.54).

A GMM is the case ``P = 1``. The data of frame ``j`` is ``X_j (N, d_j)``; every datapoint
is seen in every frame and the frames share the responsibilities ``h_{t,k}`` (3.51), whose
log is ``log pi_k + sum_j log N(X_t^(j) | mu_k^(j), Sigma_k^(j))`` — computed in log space,
since a product of P densities in 15 dimensions underflows quickly.

The covariance regulariser ``r`` (per frame, per dimension) is, by default
(``reg_mode="prior"``), a prior: each covariance has the density
``p(Sigma) ∝ exp(-1/2 tr(Psi Sigma^-1))`` with ``Psi = (N / K) diag(r)``, and the M-step is
the exact MAP update ``Sigma_k = S_k + (N / (K N_k)) diag(r)`` — the plain
``S_k + diag(r)`` of pbdlib for a component of average weight ``N_k = N / K``, more for
rarely used components. EM therefore never decreases its objective, the mean
log-likelihood plus the log-prior per datapoint (``EMResult.objective``); the mean
log-likelihood alone (``EMResult.log_likelihood``) is non-decreasing for ``r = 0``.

``reg_mode="constant"`` adds ``diag(r)`` itself after every M-step, as pbdlib does, so its
fixed points are pbdlib's: ``Sigma_k = S_k + diag(r)`` with ``S_k`` the weighted scatter
under the responsibilities of the fixed point. That iteration maximises no fixed objective
(nothing guarantees it is monotone); its ``objective`` is the mean log-likelihood, which
the stopping test uses.

EM that stops at ``max_iter`` before the stopping test passes warns with a
:class:`ConvergenceWarning` (the result has ``converged=False``).
"""

from __future__ import annotations

import inspect
import warnings
from dataclasses import dataclass, field

import numpy as np

from ..checks import as_array
from ..errors import DegenerateDataError, InputError, ShapeError
from .gaussian import exp_normalised, log_sum_exp
from .initialization import kmeans, time_bins
from .mixture import EMData, MixtureParameters, as_em_data, maximization

# MixtureParameters, EMData and the M-step live in .mixture (shared with .initialization)
# and are part of this module's API too.
__all__ = [
    "INITS",
    "REG_MODES",
    "ConvergenceWarning",
    "EMData",
    "EMResult",
    "MixtureParameters",
    "check_components",
    "check_reg_mode",
    "check_regulariser",
    "check_training_data",
    "expectation",
    "fit_em",
    "fit_mixture",
    "log_responsibilities",
    "maximization",
    "n_free_parameters",
]


REG_MODES = ("prior", "constant")


class ConvergenceWarning(UserWarning):
    """EM stopped at ``max_iter`` M-steps before its stopping test passed.

    Attributes:
        n_iter: M-steps performed.
        log_likelihood_change: last change of the mean log-likelihood per datapoint
            (NaN if fewer than two E-steps ran).
        relative_change: last relative change of the objective, compared with ``tol``.
    """

    def __init__(self, message: str, n_iter: int, log_likelihood_change: float, relative_change: float):
        super().__init__(message)
        self.n_iter = n_iter
        self.log_likelihood_change = log_likelihood_change
        self.relative_change = relative_change


def _outside_stacklevel() -> int:
    """``stacklevel`` of the first caller outside ``tpgmm_wbc.learning``, so a warning
    points at the user's ``fit``, not at this module."""
    frame, level = inspect.currentframe().f_back, 1
    while frame is not None and frame.f_globals.get("__name__", "").startswith("tpgmm_wbc.learning."):
        frame, level = frame.f_back, level + 1
    return level


@dataclass
class EMResult:
    """Outcome of :func:`fit_em`.

    Attributes:
        parameters: the fitted mixture.
        log_likelihood: mean log-likelihood per datapoint, one entry per E-step; the last
            entry is that of ``parameters``.
        objective: what EM maximises: ``log_likelihood`` plus the regulariser's
            log-prior per datapoint (see the module docstring); non-decreasing.
        converged: whether the relative gain of ``objective`` fell below the tolerance
            (False when EM stopped at ``max_iter``, which warns, or ran a fixed ``n_iter``).
        n_iter: number of M-steps performed.
    """

    parameters: MixtureParameters
    log_likelihood: list[float] = field(default_factory=list)
    objective: list[float] = field(default_factory=list)
    converged: bool = False
    n_iter: int = 0


def expectation(
    data: list[np.ndarray] | EMData, params: MixtureParameters, regs: list[np.ndarray] | None = None
) -> tuple[np.ndarray, np.ndarray, float]:
    """E-step: responsibilities ``h (N, K)`` (3.51), ``log p (N,)`` of every datapoint,
    computed in log space (a product of P densities in 15-D underflows quickly), and the
    regulariser's log-prior."""
    joint, log_prior = as_em_data(data).log_joint(params, regs)
    peak = joint.max(axis=1, keepdims=True)
    peak[~np.isfinite(peak)] = 0.0
    resp = exp_normalised(joint - peak)
    total = resp.sum(axis=1, keepdims=True)
    resp /= total
    return resp, (peak + np.log(total))[:, 0], log_prior


def log_responsibilities(data: list[np.ndarray] | EMData, params: MixtureParameters) -> tuple[np.ndarray, np.ndarray]:
    """``(log h (N, K), log p (N,))`` (3.51), in log space."""
    joint, _ = as_em_data(data).log_joint(params)
    log_p = log_sum_exp(joint, axis=1)
    return joint - log_p[:, None], log_p


def fit_em(
    data: list[np.ndarray],
    initial: MixtureParameters,
    regs: list[np.ndarray],
    *,
    max_iter: int = 100,
    min_iter: int = 5,
    tol: float = 1e-6,
    n_iter: int | None = None,
    reg_mode: str = "prior",
) -> EMResult:
    """Run EM from ``initial``.

    Stops when the relative gain of the objective (mean log-likelihood plus log-prior),
    ``(L_i - L_{i-1}) / |L_{i-1}|``, is below ``tol`` after at least ``min_iter``
    M-steps, or after ``max_iter`` M-steps — with a :class:`ConvergenceWarning` giving the
    count and the last changes. With ``n_iter`` it performs exactly that many M-steps (no
    convergence test, no warning): from given parameters the run is reproducible bit for
    bit. ``reg_mode``: ``"prior"`` (MAP) or ``"constant"`` (pbdlib's), see the module
    docstring.

    ``data``: P arrays ``(N, d_j)`` (or :class:`EMData`), centred per dimension by
    the caller (the model classes do it).
    """
    for key, value in (("max_iter", max_iter), ("min_iter", min_iter)):
        if int(value) != value or value < 0:
            raise InputError(key, "a non-negative integer", repr(value))
    if n_iter is not None and (int(n_iter) != n_iter or n_iter < 0):
        raise InputError("n_iter", "a non-negative integer or None", repr(n_iter))
    check_reg_mode(reg_mode)
    data = as_em_data(data)  # features computed once for all iterations
    params = initial
    result = EMResult(params)
    steps = n_iter if n_iter is not None else max_iter
    prior_regs = regs if reg_mode == "prior" else None  # a constant regulariser has no log-prior
    for step in range(steps + 1):
        resp, log_p, log_prior = expectation(data, params, prior_regs)
        result.log_likelihood.append(float(log_p.mean()))
        result.objective.append(result.log_likelihood[-1] + log_prior / data.n_points)
        if n_iter is None and step >= max(min_iter, 1):
            previous, current = result.objective[-2:]
            if (current - previous) / max(abs(previous), 1e-300) < tol:
                result.converged = True
                break
        if step == steps:
            break
        params = data.moments(resp, regs, reg_mode)
        result.n_iter += 1
    result.parameters = params
    if n_iter is None and not result.converged:
        _warn_not_converged(result, tol)
    return result


def _warn_not_converged(result: EMResult, tol: float) -> None:
    ll, objective = result.log_likelihood, result.objective
    ll_change = ll[-1] - ll[-2] if len(ll) > 1 else float("nan")
    relative = (objective[-1] - objective[-2]) / max(abs(objective[-2]), 1e-300) if len(objective) > 1 else float("nan")
    message = (
        f"EM did not converge in {result.n_iter} iterations (max_iter): the last change of the mean "
        f"log-likelihood was {ll_change:.3g} (relative change of the objective {relative:.3g}, tol {tol:.3g}); "
        "increase max_iter (or tol), or check fit_result.log_likelihood"
    )
    warnings.warn(ConvergenceWarning(message, result.n_iter, ll_change, relative), stacklevel=_outside_stacklevel())


def check_reg_mode(reg_mode: object) -> str:
    """``reg_mode`` if it is one of :data:`REG_MODES`, else :class:`InputError`."""
    if not isinstance(reg_mode, str) or reg_mode not in REG_MODES:
        raise InputError("reg_mode", f"one of {REG_MODES}", repr(reg_mode))
    return reg_mode


def n_free_parameters(local_dims: list[int], n_components: int) -> int:
    """Free parameters of a mixture in P frames: ``K-1`` priors, and per component and
    frame ``d`` mean entries and ``d(d+1)/2`` covariance entries (for BIC)."""
    per_component = sum(d + d * (d + 1) // 2 for d in local_dims)
    return n_components - 1 + n_components * per_component


# ------------------------------------------------------------ fitting entry point
INITS = ("time", "kmeans")


def check_components(n_components: object) -> int:
    """``n_components`` as a positive int, else :class:`InputError`."""
    if isinstance(n_components, bool) or int(n_components) != n_components or n_components < 1:
        raise InputError("n_components", "a positive integer", repr(n_components))
    return int(n_components)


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


def fit_mixture(
    data: list[object],
    names: list[str],
    n_components: object,
    init: str | MixtureParameters,
    regs: list[object],
    *,
    time_dim: int = 0,
    seed: int = 0,
    max_iter: int = 100,
    min_iter: int = 5,
    tol: float = 1e-6,
    n_iter: int | None = None,
    allow_constant: bool = False,
    reg_mode: str = "prior",
) -> EMResult:
    """Validate training data, initialise and run EM; what ``GMM.fit`` and
    ``TPGMM.fit`` share.

    Args:
        data: P arrays ``(N, d_j)`` (named ``names[j]`` in errors).
        init: ``"time"``, ``"kmeans"`` or starting parameters (in data coordinates).
        regs: one regulariser per frame (scalar or ``(d_j,)``).
        reg_mode: ``"prior"`` or ``"constant"`` (see the module docstring), used by the
            initialisation and every M-step.

    EM runs on data centred per frame (covariances are shift-invariant; the means shift
    back), so the returned parameters are in the data's coordinates.
    """
    arrays = [as_array(x, name, (None, None)) for x, name in zip(data, names)]
    n = arrays[0].shape[0]
    for x, name in zip(arrays, names):
        if x.shape[0] != n:
            raise ShapeError(name, f"{n} datapoints like {names[0]}", f"{x.shape[0]}")
    k = check_components(n_components)
    check_reg_mode(reg_mode)
    for x, name in zip(arrays, names):
        check_training_data(x, k, name, allow_constant)
    if len(regs) != len(arrays):
        raise ShapeError("reg", f"one regulariser per frame ({len(arrays)})", f"{len(regs)}")
    reg_name = "reg" if len(regs) == 1 else "reg[{}]"
    checked = [check_regulariser(r, x.shape[1], reg_name.format(j)) for j, (r, x) in enumerate(zip(regs, arrays))]
    offsets = [x.mean(axis=0) for x in arrays]
    centred = EMData([x - o for x, o in zip(arrays, offsets)])  # features once, for the initialisation and EM
    if isinstance(init, MixtureParameters):
        dims = [x.shape[1] for x in arrays]
        if init.n_components != k or [m.shape[1] for m in init.means] != dims:
            raise ShapeError(
                "init",
                f"a model with K={k} and dimensions {dims}",
                f"K={init.n_components}, dimensions {[m.shape[1] for m in init.means]}",
            )
        start = MixtureParameters(
            init.priors.copy(), [m - o for m, o in zip(init.means, offsets)], [c.copy() for c in init.covariances]
        )
    elif init == "time":
        start = time_bins(centred, k, checked, time_dim, reg_mode)
    elif init == "kmeans":
        start = kmeans(centred, k, checked, seed, reg_mode)
    else:
        raise InputError("init", f"one of {INITS} or a model of the same kind", repr(init))
    result = fit_em(
        centred, start, checked, max_iter=max_iter, min_iter=min_iter, tol=tol, n_iter=n_iter, reg_mode=reg_mode
    )
    p = result.parameters
    result.parameters = MixtureParameters(p.priors, [m + o for m, o in zip(p.means, offsets)], p.covariances)
    return result
