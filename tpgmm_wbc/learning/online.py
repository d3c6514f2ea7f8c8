"""TP-GMR for one input at a time: the per-tick reproduction of a learned skill.

:meth:`TPGMM.regress <tpgmm_wbc.learning.tpgmm.TPGMM.regress>` serves any batch and checks every
argument; a control loop instead asks, every tick, for the product of the frames (3.56)
at the current task parameters and GMR (3.41–3.46) at the current input. This class
validates the model once and precomputes what does not change (each component's local
precision ``P_jk`` and ``P_jk mu_jk``), so that a tick is a handful of small array
operations.

The GMR is done in information form. With the summed precision ``Lambda_k`` and
information ``eta_k`` of component k (3.56) split into input ``I`` and output ``O``
blocks, solves with ``Lambda_OO`` give

- the conditional covariance ``Sigma_O|I = Lambda_OO^-1`` (3.42),
- the conditional mean ``Lambda_OO^-1 (eta_O - Lambda_OI x_I)`` (3.41),
- the marginal of the input, precision ``Lambda_II - Lambda_IO Lambda_OO^-1 Lambda_OI``,
  for the activations (3.43),

which equals conditioning the moment form of the product. Only components with a
non-negligible activation (see :data:`ACTIVE`) have their ``Lambda_OO`` inverted.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import InputError, NonFiniteError, ShapeError, SingularMatrixError
from .gaussian import FAR_FIELD, far_log_weights
from .gmr import dims_complement
from .tpgmm import PRODUCT_REG, TPGMM

# Components with an activation below this fraction of the largest are left out of the
# moment matching (their contribution is below it, relative).
ACTIVE = 1e-12


class OnlineTPGMR:
    """Product of frames and GMR at one input, for a TP-GMM whose frames all have the
    same local dimension ``d`` and full column rank.

    Args:
        model: the learned TP-GMM, or a sequence of ``B`` of them with the same number of
            frames, local dimension and components with weight (e.g. the two arms'
            marginals of one bimanual model): they are then reproduced together, in one
            set of array operations, each with its own frames and input.
        in_dims: input dimensions (e.g. ``(0,)`` for time).
        reg: ridge on the summed precision (as :data:`tpgmm_wbc.learning.tpgmm.PRODUCT_REG`).

    Use :meth:`step` every tick.
    """

    def __init__(self, model: TPGMM | Sequence[TPGMM], in_dims: object = (0,), reg: float = PRODUCT_REG):
        self.batched = not isinstance(model, TPGMM)
        models = list(model) if self.batched else [model]
        if not models or not all(isinstance(m, TPGMM) for m in models):
            raise InputError("model", "a TPGMM or a non-empty sequence of them", repr(model))
        first = models[0]

        def structure(m: TPGMM) -> tuple[int, int, int]:  # frames, local dimension, weighted components
            return m.n_frames, m.local_dims[0], int((m.priors > 0).sum())

        for i, m in enumerate(models):
            if len(set(m.local_dims)) != 1:
                raise InputError(
                    "model", "frames of one local dimension (use TPGMM.regress otherwise)", f"local dims {m.local_dims}"
                )
            if structure(m) != structure(first):
                raise InputError(
                    f"model[{i}]",
                    "the same frames, local dimension and number of weighted components as model[0]",
                    "{} frames of dimension {}, {} components".format(*structure(m)),
                )
        self.model = model
        self.n_frames = first.n_frames
        self.dim = first.local_dims[0]
        self.in_idx, self.out_idx = dims_complement(in_dims, self.dim)
        self.reg = float(reg)
        # Components EM left with no weight never contribute (h = 0): drop them.
        precision, p_mu, log_priors = [], [], []
        for m in models:
            active = m.priors > 0
            u = np.stack(m.prec_chol)[:, active]  # (P, K, d, d)
            precision.append(u @ np.swapaxes(u, -1, -2))
            p_mu.append(np.einsum("pkij,pkj->pki", precision[-1], np.stack(m.means)[:, active]))
            log_priors.append(np.log(m.priors[active]))
        self._precision = np.stack(precision)  # (B, P, K, d, d)
        self._p_mu = np.stack(p_mu)  # (B, P, K, d)
        self._log_priors = np.stack(log_priors)  # (B, K)
        # Global dimensions reordered outputs first, inputs last: blocks become slices.
        self._order = np.concatenate([self.out_idx, self.in_idx])
        n_out, k = self.out_idx.size, self._log_priors.shape[1]
        # Right-hand side of the solve for all components: [eta_O | Lambda_OI].
        self._rhs = np.zeros((len(models), k, n_out, 1 + self.in_idx.size))
        self._ridge = self.reg * np.eye(self.dim)

    def step(self, A_pinv: object, b: object, x_in: object) -> tuple[np.ndarray, np.ndarray]:
        """Reproduce at one tick.

        Args:
            A_pinv: left inverses of the frames' ``A_j``, ``(P, d, D)`` (``A_j^T`` for
                frames of poses, see :mod:`tpgmm_wbc.learning.pose_frames`); ``(B, P, d, D)`` for a
                batch of models.
            b: the frames' origins ``(P, D)``, or ``(B, P, D)``.
            x_in: the input ``(|I|,)``, e.g. ``[t]``, or ``(B, |I|)``.

        Returns:
            ``(mean (O,), covariance (O, O))`` of the output dimensions given the input;
            ``(B, O)`` and ``(B, O, O)`` for a batch.
        """
        W = np.asarray(A_pinv, dtype=float)
        b = np.asarray(b, dtype=float)
        x = np.asarray(x_in, dtype=float)
        p, n = self.n_frames, self._log_priors.shape[0]
        lead = (n,) if self.batched else ()
        D = W.shape[-1] if W.ndim else 0
        if not self.batched:  # one input (|I|,), in any shape holding |I| values
            x = x.reshape(-1)
        elif x.size == n * self.in_idx.size:  # one input per model
            x = x.reshape(n, -1)
        if W.shape != lead + (p, self.dim, D) or b.shape != lead + (p, D) or x.shape != lead + self.in_idx.shape:
            batch = f"{n}, " if self.batched else ""
            raise ShapeError(
                "A_pinv, b, x_in",
                f"({batch}{p}, {self.dim}, D), ({batch}{p}, D), ({batch}{self.in_idx.size},)",
                f"{W.shape}, {b.shape}, {x.shape}",
            )
        if not (np.isfinite(W).all() and np.isfinite(b).all() and np.isfinite(x).all()):
            raise InputError("A_pinv, b, x_in", "finite values")
        if not self.batched:
            W, b, x = W[None], b[None], x[None]
        # Overflow (absurd task parameters) surfaces as the typed error below, not as
        # floating-point warnings.
        with np.errstate(over="ignore", invalid="ignore"):
            mean, covariance = self._reproduce(W[..., self._order], b, x)
        return (mean, covariance) if self.batched else (mean[0], covariance[0])

    def _reproduce(self, W: np.ndarray, b: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # Shapes: B models, P frames, K components, local d, global D, O outputs, I inputs.
        # Information form of every frame's transformed component (see
        # TaskParameters.information): Lambda = W^T P W, eta = W^T (P mu + P W b).
        pw = self._precision @ W[:, :, None]  # (B, P, K, d, D)
        wt = np.swapaxes(W, -1, -2)[:, :, None]  # (B, P, 1, D, d)
        precision = (wt @ pw).sum(1)  # (B, K, D, D)
        local = self._p_mu + (pw @ b[:, :, None, self._order, None])[..., 0]  # (B, P, K, d)
        information = (wt @ local[..., None]).sum(1)[..., 0]  # (B, K, D)
        precision += self._ridge

        n_out = self.out_idx.size
        lam_oo = precision[..., :n_out, :n_out]
        lam_oi = precision[..., :n_out, n_out:]  # (B, K, O, I)
        rhs = self._rhs
        rhs[..., 0] = information[..., :n_out]
        rhs[..., 1:] = lam_oi
        try:
            sol = np.linalg.solve(lam_oo, rhs)
        except np.linalg.LinAlgError:
            raise SingularMatrixError("precision[out, out]", "an invertible output precision (reg > 0?)") from None
        y = sol[..., 0]  # Lambda_OO^-1 eta_O, (B, K, O)
        z = sol[..., 1:]  # Lambda_OO^-1 Lambda_OI, (B, K, O, I)
        # Marginal of the input by block elimination of Lambda mu = eta: precision s,
        # mean m, for the activations (3.43).
        s = precision[..., n_out:, n_out:] - np.swapaxes(lam_oi, -1, -2) @ z  # (B, K, I, I)
        rhs_i = information[..., n_out:] - np.einsum("bkoi,bko->bki", lam_oi, y)
        if x.shape[-1] == 1:
            s = s[..., 0, 0]
            if (s <= 0).any():
                raise SingularMatrixError("input marginal", "a positive marginal precision of the input")
            log_const = self._log_priors + 0.5 * np.log(s)
            diff = x[:, :1] - rhs_i[..., 0] / s
            quad = s * diff * diff
        else:
            sign, log_det = np.linalg.slogdet(s)
            if (sign <= 0).any():
                raise SingularMatrixError("input marginal", "a positive definite marginal precision of the input")
            log_const = self._log_priors + 0.5 * log_det
            diff = x[:, None] - np.linalg.solve(s, rhs_i[..., None])[..., 0]
            quad = np.einsum("bki,bkij,bkj->bk", diff, s, diff)
        log_h = log_const - 0.5 * quad
        nearest = quad.min(axis=1)
        any_far = not nearest.max() <= FAR_FIELD  # far from every component, or overflowed (NaN)
        if any_far:
            far = ~(nearest <= FAR_FIELD)
            log_h[far] = self._far_log_activations(x[far], s[far], rhs_i[far], log_const[far])
            if not np.isfinite(log_h.max(axis=1)).all():
                raise NonFiniteError("activations", "finite log-activations (task parameters too large?)", f"{log_h}")
        h = np.exp(log_h - log_h.max(axis=1, keepdims=True))
        # Only components that carry weight need their conditional covariance
        # Lambda_OO^-1 (3.42); below ACTIVE of the largest activation a component changes
        # the moments by less than that fraction. One set for the whole batch (the union),
        # the others' weights set to zero.
        active = np.flatnonzero((h > ACTIVE).any(axis=0))
        h = np.where(h[:, active] > ACTIVE, h[:, active], 0.0)
        h /= h.sum(axis=1, keepdims=True)
        cond_cov = np.linalg.inv(lam_oo[:, active])  # (B, k, O, O)
        means = y[:, active] - (z[:, active] @ x[:, None, :, None])[..., 0]  # conditional means (B, k, O), (3.41)
        if any_far:  # far inputs: a component of no weight may have overflowed (0 * inf)
            means = np.where(h[..., None] > 0.0, means, 0.0)
        mean = np.einsum("bk,bko->bo", h, means)  # (3.45)
        spread = means - mean[:, None]
        within = np.einsum("bk,bkij->bij", h, cond_cov)
        if any_far:  # weight the spread first: a far component's spread squared may overflow
            spread *= np.sqrt(h)[..., None]
            covariance = within + np.einsum("bki,bkj->bij", spread, spread)
        else:
            covariance = within + np.einsum("bk,bki,bkj->bij", h, spread, spread)
        covariance = 0.5 * (covariance + np.swapaxes(covariance, -1, -2))  # (3.46)
        if not (np.isfinite(mean).all() and np.isfinite(covariance).all()):
            if np.isfinite(y).all() and np.isfinite(z).all() and not np.isfinite(means).all():
                raise NonFiniteError(
                    "x_in",
                    "an input at which the conditional means are representable in double precision",
                    f"{x.tolist()}",
                )
            raise NonFiniteError("output", "a finite mean and covariance (task parameters too large?)")
        return mean, covariance

    def _far_log_activations(self, x, s, rhs_i, log_const):
        """(3.43) for the rows of inputs far from every component's input marginal
        (precision ``s``, mean ``s^-1 rhs_i``), by
        :func:`~tpgmm_wbc.learning.gaussian.far_log_weights`."""
        scale = np.maximum(np.abs(x).max(axis=1), 1.0)
        u = x / scale[:, None]
        if x.shape[-1] == 1:
            m = rhs_i[..., 0] / s  # (R, K)
            a, b, c = s * u * u, s * u * m, s * m * m
        else:
            m = np.linalg.solve(s, rhs_i[..., None])[..., 0]  # (R, K, I)
            su = np.einsum("rkij,rj->rki", s, u)
            a = np.einsum("rki,ri->rk", su, u)
            b = np.einsum("rki,rki->rk", su, m)
            c = np.einsum("rki,rkij,rkj->rk", m, s, m)
        return far_log_weights(log_const, scale, a, b, c)
