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

With fixed frames (:meth:`OnlineTPGMR.fix_frames`) and a scalar input, a tick is one call of
a compiled kernel (:func:`tpgmm_wbc.learning.online_kernel.moving_step`); the numpy code
(``compiled=False``, and :meth:`OnlineTPGMR.step`) is its reference and decides wherever the
kernel does not.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import InputError, NonFiniteError, ShapeError, SingularMatrixError
from .gaussian import FAR_FIELD, far_log_weights
from .gmr import dims_complement
from .online_kernel import moving_step
from .tpgmm import PRODUCT_REG, TPGMM

# Components with an activation below this fraction of the largest are left out of the
# moment matching (their contribution is below it, relative).
ACTIVE = 1e-12

# step_moving's own arithmetic serves inputs within this squared Mahalanobis distance
# (1000 standard deviations) of some component's input marginal; farther out the conditional
# means cancel (y - z x with |z x| >> the result) and it would differ from step's by more
# than rounding, so those inputs, like the far field (FAR_FIELD), go through step's path.
NEAR = 1e6

# The diagonal of the border of step_moving's Cholesky factorisation: larger than the squared
# norm of any whitened information or column of Lambda_OO^-1/2 of a product in double
# precision (1e100 = (1e50)^2), small enough that its factor's entries stay normal numbers.
BORDER = 1e100


def _information(
    precision: np.ndarray, p_mu: np.ndarray, W: np.ndarray, b: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The frames' product in information form: ``Lambda = sum_j W_j^T P_jk W_j`` (B, K, D, D)
    and ``eta = sum_j W_j^T (P_jk mu_jk + P_jk W_j b_j)`` (B, K, D), from the local
    precisions ``P`` (B, F, K, d, d), ``P mu`` (B, F, K, d), the frames' left inverses ``W``
    (B, F, d, D) and origins ``b`` (B, F, D), both in the same global order."""
    pw = precision @ W[:, :, None]  # (B, F, K, d, D)
    wt = np.swapaxes(W, -1, -2)[:, :, None]  # (B, F, 1, D, d)
    local = p_mu + (pw @ b[:, :, None, :, None])[..., 0]  # (B, F, K, d)
    return (wt @ pw).sum(1), (wt @ local[..., None]).sum(1)[..., 0]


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
        compiled: :meth:`step_moving` by the compiled kernel
            (:func:`tpgmm_wbc.learning.online_kernel.moving_step`) where it applies (a scalar
            input, moving frames with ``D = d``); False: by its numpy reference.

    Use :meth:`step` every tick; or, when the last frames do not move (e.g. an object
    frame), :meth:`fix_frames` once and :meth:`step_moving` every tick, which takes only the
    moving frames and reuses the fixed frames' share of the product (the same numbers,
    fewer and larger array operations; :meth:`step` is its reference).
    """

    def __init__(
        self,
        model: TPGMM | Sequence[TPGMM],
        in_dims: object = (0,),
        reg: float = PRODUCT_REG,
        compiled: bool = True,
    ):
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
        # step_moving's bordered matrix [[Lambda, E], [E^T, C]]: E's identity block and C set
        # once (see _reproduce_moving).
        size = self.dim + 1 + n_out
        self._bordered = np.zeros((len(models), k, size, size))
        self._bordered[..., self.dim + 1 :, :n_out] = np.eye(n_out)
        self._bordered[..., self.dim :, self.dim :] = BORDER * np.eye(1 + n_out)
        self._fixed: tuple[np.ndarray, np.ndarray, np.ndarray, tuple[np.ndarray, np.ndarray]] | None = None
        self.compiled = bool(compiled)
        self._identity = np.arange(self.dim)  # the kernel's columns for frames already in order
        self._kernel_terms: tuple[np.ndarray, ...] | None = None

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
        W, b, x = self._batched_arguments(A_pinv, b, x_in, self.n_frames, None)
        # Overflow (absurd task parameters) surfaces as the typed error below, not as
        # floating-point warnings.
        with np.errstate(over="ignore", invalid="ignore"):
            mean, covariance = self._reproduce(W[..., self._order], b, x)
        return (mean, covariance) if self.batched else (mean[0], covariance[0])

    def _batched_arguments(
        self, A_pinv: object, b: object, x_in: object, frames: int, D: int | None, check_finite: bool = True
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(W (B, frames, d, D), b (B, frames, D), x (B, |I|))`` of :meth:`step`'s arguments
        for ``frames`` frames (``D`` None: any global dimension), checked for shape and (unless
        ``check_finite`` is False) finiteness (``B = 1`` for one model)."""
        W = np.asarray(A_pinv, dtype=float)
        b = np.asarray(b, dtype=float)
        x = np.asarray(x_in, dtype=float)
        n = self._log_priors.shape[0]
        lead = (n,) if self.batched else ()
        given = W.shape[-1] if W.ndim else 0
        if not self.batched:  # one input (|I|,), in any shape holding |I| values
            x = x.reshape(-1)
        elif x.size == n * self.in_idx.size:  # one input per model
            x = x.reshape(n, -1)
        width = given if D is None else D
        if (
            W.shape != lead + (frames, self.dim, width)
            or b.shape != lead + (frames, width)
            or x.shape != lead + self.in_idx.shape
        ):
            batch = f"{n}, " if self.batched else ""
            size = "D" if D is None else D
            raise ShapeError(
                "A_pinv, b, x_in",
                f"({batch}{frames}, {self.dim}, {size}), ({batch}{frames}, {size}), ({batch}{self.in_idx.size},)",
                f"{W.shape}, {b.shape}, {x.shape}",
            )
        if check_finite and not (np.isfinite(W).all() and np.isfinite(b).all() and np.isfinite(x).all()):
            raise InputError("A_pinv, b, x_in", "finite values")
        return (W, b, x) if self.batched else (W[None], b[None], x[None])

    # -------------------------------------------------- fixed frames: the per-tick fast path
    def fix_frames(self, A_pinv: object, b: object) -> None:
        """Fix the last ``F`` frames (``1 <= F <= P``) for :meth:`step_moving`.

        Args:
            A_pinv: their left inverses ``(F, d, D)``, or ``(B, F, d, D)`` for a batch.
            b: their origins ``(F, D)``, or ``(B, F, D)``.

        Their information-form terms ``W^T P W`` and ``W^T (P mu + P W b)`` (see
        :meth:`step`) are summed here once.
        """
        W = np.asarray(A_pinv, dtype=float)
        b = np.asarray(b, dtype=float)
        n = self._log_priors.shape[0]
        W, b = (W, b) if self.batched else (W[None], b[None])
        D = W.shape[-1] if W.ndim else 0
        if W.ndim != 4 or not (1 <= W.shape[1] <= self.n_frames) or W.shape != (n, W.shape[1], self.dim, D):
            batch = f"{n}, " if self.batched else ""
            raise ShapeError("A_pinv", f"({batch}F, {self.dim}, D) with 1 <= F <= {self.n_frames}", f"{W.shape}")
        if b.shape != W.shape[:2] + (D,):
            raise ShapeError("b", f"{W.shape[:2] + (D,)} like A_pinv", f"{b.shape}")
        if not (np.isfinite(W).all() and np.isfinite(b).all()):
            raise InputError("A_pinv, b", "finite values")
        W, b = W[..., self._order], b[..., self._order]
        fixed = W.shape[1]
        precision = self._precision[:, self.n_frames - fixed :]
        p_mu = self._p_mu[:, self.n_frames - fixed :]
        lam, eta = _information(precision, p_mu, W, b)
        lam += self._ridge
        # The moving frames' local precisions stacked by rows, (B, M, K d, d): P_k W for all
        # K in one product per frame.
        moving = self._precision[:, : self.n_frames - fixed]
        rows = moving.reshape(n, self.n_frames - fixed, moving.shape[2] * self.dim, self.dim)
        self._fixed = (lam, eta, rows, (W, b))
        # The kernel's operands, C-contiguous once here rather than per tick.
        self._kernel_terms = tuple(
            np.ascontiguousarray(a)
            for a in (lam, eta, moving, self._p_mu[:, : self.n_frames - fixed], self._log_priors)
        )

    def step_moving(self, A_pinv: object, b: object, x_in: object) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`step` with the frames fixed by :meth:`fix_frames` and the first ``M = P - F``
        given here: ``A_pinv (M, d, D)``, ``b (M, D)`` (``(B, M, d, D)``, ``(B, M, D)`` for a
        batch; ``M = 0`` allowed), ``x_in`` as :meth:`step`. Same returns and errors.

        Vector inputs, inputs beyond :data:`NEAR` of every component, or a product that is
        singular or not finite go through :meth:`step`'s path (which handles or reports them).
        """
        if self._fixed is None:
            raise InputError("fix_frames", "a call before step_moving")
        _, _, rows, (W_fixed, _) = self._fixed
        D = W_fixed.shape[-1]
        compiled = self.compiled and self.kernel_applies(D)
        # The kernel checks finiteness itself (and reorders the dimensions while it reads).
        W, b, x = self._batched_arguments(A_pinv, b, x_in, rows.shape[1], D, check_finite=not compiled)
        out = None
        if compiled:
            status, out = self._compiled_step(W, b, x, self._order)
            if status == 2:
                raise InputError("A_pinv, b, x_in", "finite values")
        if out is None:
            out = self.step_moving_checked(W[..., self._order], b[..., self._order], x)
        mean, covariance = out
        return (mean, covariance) if self.batched else (mean[0], covariance[0])

    def _compiled_step(
        self, W: np.ndarray, b: np.ndarray, x: np.ndarray, columns: np.ndarray
    ) -> tuple[int, tuple[np.ndarray, np.ndarray] | None]:
        """``(status, (mean, covariance) or None)`` of
        :func:`~tpgmm_wbc.learning.online_kernel.moving_step` (status 0: done, 1: the reference
        path must decide, 2: arguments not finite), ``W``, ``b`` with their dimensions read in
        the order ``columns``."""
        contiguous = np.ascontiguousarray  # the kernel is compiled for C-contiguous arrays
        n, n_out = x.shape[0], self.out_idx.size
        mean, covariance = np.empty((n, n_out)), np.empty((n, n_out, n_out))
        status = moving_step(
            *self._kernel_terms,
            contiguous(W),
            contiguous(b),
            contiguous(x),
            columns,
            NEAR,
            ACTIVE,
            BORDER,
            mean,
            covariance,
        )
        return status, ((mean, covariance) if status == 0 else None)

    def step_moving_checked(self, W: np.ndarray, b: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`step_moving` of checked arguments, for a per-tick caller that builds them:
        always batched (``W (B, M, d, D)``, ``b (B, M, D)``, ``x (B, |I|)``; ``B = 1`` for one
        model), finite, with the global dimensions in the order :attr:`order` (outputs first).
        Returns ``(mean (B, O), covariance (B, O, O))``."""
        lam_fixed, eta_fixed, rows, (W_fixed, b_fixed) = self._fixed
        with np.errstate(over="ignore", invalid="ignore"):
            if self.compiled and self.kernel_applies(W.shape[-1]):
                out = self._compiled_step(W, b, x, self._identity)[1]
            else:
                out = self._reproduce_moving(W, b, x, lam_fixed, eta_fixed, rows)
            if out is None:  # far inputs, or not finite: the reference path handles or reports them
                b_all = np.concatenate([b, b_fixed], 1)[..., np.argsort(self._order)]  # _reproduce orders b itself
                out = self._reproduce(np.concatenate([W, W_fixed], 1), b_all, x)
        return out

    def kernel_applies(self, D: int) -> bool:
        """Whether :func:`~tpgmm_wbc.learning.online_kernel.moving_step` serves moving frames
        of global dimension ``D``: a scalar input and ``D = d``."""
        return self.in_idx.size == 1 and D == self.dim

    def moving_terms(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The operands of :func:`~tpgmm_wbc.learning.online_kernel.moving_step` set by
        :meth:`fix_frames`, for a compiled caller: the fixed frames' ``Lambda (B, K, D, D)``
        (ridge included) and ``eta (B, K, D)``, the moving frames' local precisions
        ``(B, M, K, d, d)`` and ``P mu (B, M, K, d)``, and the log-priors ``(B, K)``; global
        dimensions in the order :attr:`order`, C-contiguous. Not to be modified."""
        if self._kernel_terms is None:
            raise InputError("fix_frames", "a call before step_moving")
        return self._kernel_terms

    @property
    def order(self) -> np.ndarray:
        """The global dimensions as :meth:`step_moving_checked` takes them: outputs, then inputs."""
        return self._order

    def _reproduce_moving(self, W, b, x, lam_fixed, eta_fixed, rows):
        """:meth:`_reproduce` for a scalar input near the data, given the fixed frames' terms
        (ridge included); ``W`` and ``b`` of the moving frames with the dimensions reordered
        outputs first, as :meth:`_reproduce` takes them. None where that path must decide (a
        vector input, an input beyond :data:`NEAR` of every component, a singular or
        non-finite product).

        :meth:`_reproduce`'s quantities in fewer array operations: ``P_k W`` of all K is one
        product per frame, and one Cholesky factorisation (no LU solve, no inverse) gives the
        input marginals of all components and their conditional means and covariances; the
        results agree to rounding (tests/learning/test_fast_paths.py)."""
        n, k, d = self._log_priors.shape[0], self._log_priors.shape[1], self.dim
        n_out, D = self.out_idx.size, W.shape[-1]
        if self.in_idx.size != 1 or D != d:
            return None
        bordered = self._bordered
        precision, information = bordered[..., :D, :D], bordered[..., D, :D]  # written in place
        precision[...], information[...] = lam_fixed, eta_fixed
        for j in range(W.shape[1]):  # moving frames: Lambda = W^T (P W), eta = W^T (P mu + P W b)
            w = W[:, j]  # (B, d, D)
            pw = (rows[:, j] @ w).reshape(n, k, d, D)  # P_k W of all K in one product
            local = self._p_mu[:, j] + (pw @ b[:, j, None, :, None])[..., 0]
            precision += np.swapaxes(pw, -1, -2) @ w[:, None]  # (P_k W)^T W = W^T P_k W
            information += local @ w
        # One Cholesky factorisation of the bordered matrix [[Lambda, E], [E^T, C]] with
        # E = [eta | I_O; 0] and C = BORDER I gives L (Lambda = L L^T) and, as its last rows,
        # (L^-1 E)^T: the whitened information u = L^-1 eta and V^T, V = L_OO^-1 (numpy reads
        # the lower triangle only). BORDER exceeds every |L^-1 E_i|^2 of a representable
        # product; where it would not, the factorisation fails and step's path decides.
        try:
            lower = np.linalg.cholesky(bordered)
        except np.linalg.LinAlgError:
            return None
        l_ii, l_io = lower[..., n_out, n_out], lower[..., n_out, :n_out]
        u = lower[..., D, :D]
        v_t = lower[..., D + 1 :, :n_out]  # V^T, (B, K, O, O)
        # Input marginal (3.43): precision s = Lambda_II - Lambda_IO Lambda_OO^-1 Lambda_OI = l_II^2,
        # mean (eta_I - Lambda_IO Lambda_OO^-1 eta_O) / s = u_I / l_II, so s (x - mean)^2 = (l_II x - u_I)^2.
        s = l_ii * l_ii
        quad = l_ii * x[:, :1] - u[..., n_out]
        quad *= quad
        if not quad.min(axis=1).max() <= NEAR:
            return None
        log_h = self._log_priors + 0.5 * (np.log(s) - quad)
        h = np.exp(log_h - log_h.max(axis=1, keepdims=True))
        h = np.where(h > ACTIVE, h, 0.0)  # as _reproduce: below ACTIVE a component has no weight
        h /= h.sum(axis=1, keepdims=True)
        # Conditional means Lambda_OO^-1 (eta_O - Lambda_OI x) = V^T (u_O - l_IO x) (3.41); the
        # covariance (3.46) sum_k h_k (V_k^T V_k + d_k d_k^T), d_k = mu_k - mu, as Z Z^T with
        # Z = [sqrt(h_k) [V_k^T | d_k] for all k] (O, K (O + 1)).
        means = (v_t @ (u[..., :n_out] - l_io * x[:, :1, None])[..., None])[..., 0]  # (B, K, O)
        mean = np.einsum("bk,bko->bo", h, means)  # (3.45)
        z = np.concatenate([v_t, (means - mean[:, None])[..., None]], axis=-1)  # (B, K, O, O + 1)
        z *= np.sqrt(h)[..., None, None]
        z = z.transpose(0, 2, 1, 3).reshape(n, n_out, k * (n_out + 1))
        covariance = z @ np.swapaxes(z, -1, -2)
        covariance += np.swapaxes(covariance, -1, -2)
        covariance *= 0.5
        if not np.isfinite(mean.sum() + covariance.sum()):
            return None
        return mean, covariance

    def _reproduce(self, W: np.ndarray, b: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # Shapes: B models, P frames, K components, local d, global D, O outputs, I inputs.
        # Information form of every frame's transformed component (see
        # TaskParameters.information): Lambda = W^T P W, eta = W^T (P mu + P W b).
        precision, information = _information(self._precision, self._p_mu, W, b[..., self._order])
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
