"""TP-GMR for one input at a time: the per-tick reproduction of a learned skill.

:meth:`TPGMM.regress <tpgmm_wbc.tpgmm.TPGMM.regress>` serves any batch and checks every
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

import numpy as np

from .errors import InputError, NonFiniteError, ShapeError, SingularMatrixError
from .gmr import dims_complement
from .tpgmm import PRODUCT_REG, TPGMM

# Components with an activation below this fraction of the largest are left out of the
# moment matching (their contribution is below it, relative).
ACTIVE = 1e-12


class OnlineTPGMR:
    """Product of frames and GMR at one input, for a TP-GMM whose frames all have the
    same local dimension ``d`` and full column rank.

    Args:
        model: the learned TP-GMM.
        in_dims: input dimensions (e.g. ``(0,)`` for time).
        reg: ridge on the summed precision (as :data:`tpgmm_wbc.tpgmm.PRODUCT_REG`).

    Use :meth:`step` every tick.
    """

    def __init__(self, model: TPGMM, in_dims: object = (0,), reg: float = PRODUCT_REG):
        if len(set(model.local_dims)) != 1:
            raise InputError("model", "frames of one local dimension (use TPGMM.regress otherwise)", f"local dims {model.local_dims}")
        self.model = model
        self.dim = model.local_dims[0]
        self.in_idx, self.out_idx = dims_complement(in_dims, self.dim)
        self.reg = float(reg)
        # Components EM left with no weight never contribute (h = 0): drop them.
        active = model.priors > 0
        u = np.stack(model.prec_chol)[:, active]  # (P, K, d, d)
        self._precision = u @ np.swapaxes(u, -1, -2)
        self._p_mu = np.einsum("pkij,pkj->pki", self._precision, np.stack(model.means)[:, active])
        self._log_priors = np.log(model.priors[active])
        # Global dimensions reordered outputs first, inputs last: blocks become slices.
        self._order = np.concatenate([self.out_idx, self.in_idx])
        n_out, k = self.out_idx.size, int(active.sum())
        # Right-hand side of the solve for all components: [eta_O | Lambda_OI].
        self._rhs = np.zeros((k, n_out, 1 + self.in_idx.size))
        self._ridge = self.reg * np.eye(self.dim)

    def step(self, A_pinv: object, b: object, x_in: object) -> tuple[np.ndarray, np.ndarray]:
        """Reproduce at one tick.

        Args:
            A_pinv: left inverses of the frames' ``A_j``, ``(P, d, D)`` (``A_j^T`` for
                frames of poses, see :mod:`tpgmm_wbc.pose_frames`).
            b: the frames' origins ``(P, D)``.
            x_in: the input ``(|I|,)``, e.g. ``[t]``.

        Returns:
            ``(mean (O,), covariance (O, O))`` of the output dimensions given the input.
        """
        W = np.asarray(A_pinv, dtype=float)
        b = np.asarray(b, dtype=float)
        x = np.asarray(x_in, dtype=float).reshape(-1)
        p = self.model.n_frames
        if W.shape != (p, self.dim, W.shape[-1]) or b.shape != (p, W.shape[-1]) or x.shape != self.in_idx.shape:
            raise ShapeError(
                "A_pinv, b, x_in",
                f"({p}, {self.dim}, D), ({p}, D), ({self.in_idx.size},)",
                f"{W.shape}, {b.shape}, {x.shape}",
            )
        if not (np.isfinite(W).all() and np.isfinite(b).all() and np.isfinite(x).all()):
            raise InputError("A_pinv, b, x_in", "finite values")
        # Overflow (absurd task parameters) surfaces as the typed error below, not as
        # floating-point warnings.
        with np.errstate(over="ignore", invalid="ignore"):
            return self._reproduce(W[:, :, self._order], b, x)

    def _reproduce(self, W: np.ndarray, b: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # Information form of every frame's transformed component (see
        # TaskParameters.information): Lambda = W^T P W, eta = W^T (P mu + P W b).
        pw = self._precision @ W[:, None]  # (P, K, d, D)
        wt = np.swapaxes(W, -1, -2)[:, None]  # (P, 1, D, d)
        precision = (wt @ pw).sum(0)  # (K, D, D)
        local = self._p_mu + (pw @ b[:, None, self._order, None])[..., 0]  # (P, K, d)
        information = (wt @ local[..., None]).sum(0)[..., 0]  # (K, D)
        precision += self._ridge

        n_out = self.out_idx.size
        lam_oo = precision[:, :n_out, :n_out]
        lam_oi = precision[:, :n_out, n_out:]  # (K, O, I)
        rhs = self._rhs
        rhs[:, :, 0] = information[:, :n_out]
        rhs[:, :, 1:] = lam_oi
        try:
            sol = np.linalg.solve(lam_oo, rhs)
        except np.linalg.LinAlgError:
            raise SingularMatrixError("precision[out, out]", "an invertible output precision (reg > 0?)") from None
        y = sol[:, :, 0]  # Lambda_OO^-1 eta_O
        z = sol[:, :, 1:]  # Lambda_OO^-1 Lambda_OI, (K, O, I)
        # Marginal of the input by block elimination of Lambda mu = eta: precision s,
        # mean m, for the activations (3.43).
        s = precision[:, n_out:, n_out:] - np.swapaxes(lam_oi, -1, -2) @ z  # (K, I, I)
        rhs_i = information[:, n_out:] - np.einsum("koi,ko->ki", lam_oi, y)
        if x.size == 1:
            s = s[:, 0, 0]
            if (s <= 0).any():
                raise SingularMatrixError("input marginal", "a positive marginal precision of the input")
            diff = x[0] - rhs_i[:, 0] / s
            log_h = self._log_priors + 0.5 * np.log(s) - 0.5 * s * diff * diff
        else:
            sign, log_det = np.linalg.slogdet(s)
            if (sign <= 0).any():
                raise SingularMatrixError("input marginal", "a positive definite marginal precision of the input")
            diff = x - np.linalg.solve(s, rhs_i[..., None])[..., 0]
            log_h = self._log_priors + 0.5 * log_det - 0.5 * np.einsum("ki,kij,kj->k", diff, s, diff)
        if not np.isfinite(log_h).all():
            raise NonFiniteError("activations", "finite log-activations (task parameters too large?)", f"{log_h}")
        h = np.exp(log_h - log_h.max())
        # Only components that carry weight need their conditional covariance
        # Lambda_OO^-1 (3.42); below ACTIVE of the largest activation a component changes
        # the moments by less than that fraction.
        active = np.flatnonzero(h > ACTIVE)
        h = h[active] / h[active].sum()
        cond_cov = np.linalg.inv(lam_oo[active])
        means = y[active] - z[active] @ x  # conditional means (K, O), (3.41)
        mean = h @ means  # (3.44)
        spread = means - mean
        covariance = np.einsum("k,kij->ij", h, cond_cov) + (spread.T * h) @ spread  # (3.45, 3.46)
        if not (np.isfinite(mean).all() and np.isfinite(covariance).all()):
            raise NonFiniteError("output", "a finite mean and covariance (task parameters too large?)")
        return mean, covariance
