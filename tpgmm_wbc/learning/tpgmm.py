"""Task-parameterized Gaussian mixture model (3.47–3.57).

A TP-GMM holds, for each of K components, one Gaussian per frame, in that frame's local
coordinates. Learning (3.51–3.54) needs the demonstrations seen from every frame; the
reproduction for new task parameters transforms each frame's Gaussians to global
coordinates (3.55) and multiplies them (3.56) — or, for the controller, keeps the frames
apart (:meth:`TPGMM.regress_per_frame`), so that each becomes its own QP objective.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..checks import as_array
from ..errors import InputError, ShapeError
from .em import EMResult, MixtureParameters, fit_mixture, log_responsibilities, n_free_parameters
from .gaussian import from_information, precision_cholesky
from .gmr import GMRResult, dims_complement, gmr
from .product_kernel import LocalPrecisions, regress_moving
from .task_parameters import TaskParameters

# Default ridge on the summed precision of a product: a zero-mean prior of standard
# deviation 1/sqrt(PRODUCT_REG) ~ 3e4 data units, negligible wherever a frame carries
# information and what keeps the product defined where none does.
PRODUCT_REG = 1e-9


@dataclass
class FrameOutputs:
    """GMR outputs of a per-frame regression, in global coordinates.

    Attributes:
        mean: ``(N, O)`` the product of the frames' outputs.
        covariance: ``(N, O, O)``.
        frame_means: P arrays ``(N, O)``: each frame's output ``A_O mu_j + b_O``.
        frame_covariances: P arrays ``(N, O, O)``: ``A_O Sigma_j A_O^T`` (singular for
            a rank-deficient frame).
        frame_precisions: P arrays ``(N, O, O)``: their pseudo-inverses, i.e. the QP
            weight each frame proposes.
        local: the per-frame :class:`~tpgmm_wbc.learning.gmr.GMRResult` in local coordinates.
    """

    mean: np.ndarray
    covariance: np.ndarray
    frame_means: list[np.ndarray]
    frame_covariances: list[np.ndarray]
    frame_precisions: list[np.ndarray]
    local: list[GMRResult]


class TPGMM:
    """K components seen in P frames.

    Args:
        priors: ``(K,)``.
        means: P arrays ``(K, d_j)``, local means of each frame.
        covariances: P arrays ``(K, d_j, d_j)``.
    """

    def __init__(self, priors: object, means: Sequence[object], covariances: Sequence[object]):
        if len(means) == 0 or len(means) != len(covariances):
            raise ShapeError("covariances", f"one array per frame, as means ({len(means)})", f"{len(covariances)}")
        self.priors = as_array(priors, "priors", (None,))
        k = self.priors.shape[0]
        if (self.priors < 0).any() or not np.isclose(self.priors.sum(), 1.0):
            raise InputError("priors", "non-negative values summing to 1", f"sum {self.priors.sum():.6g}")
        self.means = [as_array(m, f"means[{j}]", (k, None)) for j, m in enumerate(means)]
        self.covariances = [
            as_array(c, f"covariances[{j}]", (k, m.shape[1], m.shape[1]))
            for j, (m, c) in enumerate(zip(self.means, covariances))
        ]
        # Cached once: every reproduction reuses these factors.
        self.prec_chol = [precision_cholesky(c, f"covariances[{j}]") for j, c in enumerate(self.covariances)]
        self._kernel_data: LocalPrecisions | None = None  # built on the first compiled regression
        self.fit_result: EMResult | None = None

    @property
    def n_components(self) -> int:
        return self.priors.shape[0]

    @property
    def n_frames(self) -> int:
        return len(self.means)

    @property
    def local_dims(self) -> list[int]:
        return [m.shape[1] for m in self.means]

    # ------------------------------------------------------------------ learning
    @classmethod
    def fit(
        cls,
        local_data: Sequence[object],
        n_components: int,
        *,
        init: str | TPGMM = "time",
        reg: object = 1e-8,
        time_dim: int = 0,
        seed: int = 0,
        max_iter: int = 100,
        min_iter: int = 5,
        tol: float = 1e-6,
        n_iter: int | None = None,
        allow_constant: bool = False,
        reg_mode: str = "prior",
    ) -> TPGMM:
        """Fit by EM (3.51–3.54) on data already expressed in every frame.

        Args:
            local_data: P arrays ``(N, d_j)``: datapoint ``t`` as seen from frame ``j``
                (from (3.50) via :func:`local_data`, or projected otherwise, as in ch. 6).
            reg: per-frame regulariser: a scalar for all, or a list of P scalars or
                ``(d_j,)`` vectors.
            reg_mode: ``"prior"`` (default) or ``"constant"``, as :meth:`tpgmm_wbc.learning.gmm.GMM.fit`.
            init: ``"time"`` (equal bins of frame 0's ``time_dim``), ``"kmeans"`` or a
                :class:`TPGMM` to start from.
            Other arguments as :meth:`tpgmm_wbc.learning.gmm.GMM.fit`.
        """
        if len(local_data) == 0:
            raise ShapeError("local_data", "at least one frame", "none")
        n_frames = len(local_data)
        regs = list(reg) if isinstance(reg, (list, tuple)) else [reg] * n_frames
        start = MixtureParameters(init.priors, init.means, init.covariances) if isinstance(init, TPGMM) else init
        result = fit_mixture(
            list(local_data),
            [f"local_data[{j}]" for j in range(n_frames)],
            n_components,
            start,
            regs,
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
        model = cls(p.priors, p.means, p.covariances)
        model.fit_result = result
        return model

    def log_likelihood(self, local_data: Sequence[object]) -> float:
        """Mean over datapoints of ``log sum_k pi_k prod_j N(X^(j) | mu_k^(j), Sigma_k^(j))``."""
        data = self._check_local(local_data)
        params = MixtureParameters(self.priors, self.means, self.covariances)
        return float(log_responsibilities(data, params)[1].mean())

    def bic(self, local_data: Sequence[object]) -> float:
        """``-2 L + n_params log N`` on the data seen in all frames (lower is better)."""
        data = self._check_local(local_data)
        n = data[0].shape[0]
        return -2.0 * self.log_likelihood(data) * n + n_free_parameters(self.local_dims, self.n_components) * np.log(n)

    # ------------------------------------------------------------ reproduction
    def transform(self, frames: Sequence[TaskParameters]) -> list[tuple[np.ndarray, np.ndarray]]:
        """Each frame's Gaussians in global coordinates (3.55):
        ``[(means (*F, K, D), covariances (*F, K, D, D)) for each frame]``."""
        frames = self._check_frames(frames)
        return [f.transform(m, c) for f, m, c in zip(frames, self.means, self.covariances)]

    def product(self, frames: Sequence[TaskParameters], reg: float = PRODUCT_REG) -> tuple[np.ndarray, np.ndarray]:
        """Product over frames of the transformed Gaussians (3.56), per component.

        Computed in information form, ``Lambda_k = sum_j pinv(A_j Sigma_k^(j) A_j^T) +
        reg I`` (see :meth:`TaskParameters.information`), so rank-deficient frames are
        allowed. Returns ``(means (*F, K, D), covariances (*F, K, D, D))``.
        """
        frames = self._check_frames(frames)
        precision, information = 0.0, 0.0
        for f, m, c, u in zip(frames, self.means, self.covariances, self.prec_chol):
            lam, eta = f.information(m, c, prec_chol=u)
            precision = precision + lam
            information = information + eta
        return from_information(precision, information, reg, name="product precision")

    def regress(
        self,
        frames: Sequence[TaskParameters],
        x_in: object,
        in_dims: object = (0,),
        reg: float = PRODUCT_REG,
        compiled: bool = True,
    ) -> GMRResult:
        """Product of the frames, then GMR at ``x_in (N, |I|)``.

        With per-step frames (``T`` steps) input ``n`` is paired with step ``n`` (``N = T``).
        Per-step frames of full column rank with a scalar input are computed by the compiled
        kernel of :mod:`~tpgmm_wbc.learning.product_kernel` (the same numbers to rounding;
        the result's component means and covariances are formed on first access); the
        numpy path (:meth:`regress_reference`, or ``compiled=False``) handles everything
        else and takes over where the kernel flags a step (far field, failed factorisation,
        non-finite result).
        """
        if compiled:
            result = self._regress_compiled(frames, x_in, in_dims, reg)
            if result is not None:
                return result
        return self.regress_reference(frames, x_in, in_dims, reg)

    def regress_reference(
        self, frames: Sequence[TaskParameters], x_in: object, in_dims: object = (0,), reg: float = PRODUCT_REG
    ) -> GMRResult:
        """:meth:`regress` in numpy: the batched product (3.56), then :func:`gmr`."""
        means, covs = self.product(frames, reg)
        x = self._check_inputs(frames, x_in)
        priors = self.priors if means.ndim == 3 else np.broadcast_to(self.priors, means.shape[:-1])
        return gmr(priors, means, covs, x, in_dims)

    def _regress_compiled(
        self, frames: Sequence[TaskParameters], x_in: object, in_dims: object, reg: float
    ) -> GMRResult | None:
        """The kernel's answer, or ``None`` where the numpy path must answer (or raise)."""
        frames = list(frames)
        if not frames or getattr(frames[0], "n_steps", None) is None:  # fixed frames: numpy (checks there)
            return None
        frames = self._check_frames(frames)
        if not all(f.full_column_rank for f in frames):
            return None
        in_idx = np.atleast_1d(np.asarray(in_dims))
        dim = frames[0].global_dim
        if in_idx.shape != (1,) or in_idx.dtype.kind not in "iu" or not 0 <= in_idx[0] < dim or dim < 2:
            return None
        if not (isinstance(reg, (int, float)) and np.isfinite(reg) and reg > 0):
            return None
        x = np.asarray(x_in)
        steps = frames[0].n_steps
        if x.dtype.kind not in "iuf" or x.shape not in ((steps,), (steps, 1)):
            return None
        x = np.ascontiguousarray(x.reshape(steps), dtype=float)
        if self._kernel_data is None:
            self._kernel_data = LocalPrecisions(self.priors, self.means, self.prec_chol)
        data = self._kernel_data
        answer = regress_moving(data, frames, x, int(in_idx[0]), float(reg))
        if answer is None:
            return None
        mean, covariance, activations = answer
        in_dim = int(in_idx[0])
        return GMRResult(
            mean,
            covariance,
            activations,
            None,
            components=lambda: regress_moving(data, frames, x, in_dim, float(reg), full=True)[3:],
        )

    def regress_per_frame(
        self, frames: Sequence[TaskParameters], x_in: object, in_dims: object = (0,), reg: float = PRODUCT_REG
    ) -> FrameOutputs:
        """GMR in each frame, then the product of the frames' outputs.

        The input dimensions must be the same indices in global and local coordinates and
        every ``A_j`` block-diagonal between them and the rest (as ``blkdiag(1, A^O)`` in
        (3.57)). Each frame's output ``N(A_O mu_j + b_O, A_O Sigma_j A_O^T)`` is kept
        (with its precision) in the result: the controller gives each its own objective.
        """
        frames = self._check_frames(frames)
        x = self._check_inputs(frames, x_in)
        dim = frames[0].global_dim
        in_g, out_g = dims_complement(in_dims, dim)
        outputs = FrameOutputs(None, None, [], [], [], [])
        precision, information = 0.0, 0.0
        for j, (f, m, c) in enumerate(zip(frames, self.means, self.covariances)):
            in_l, out_l = dims_complement(in_g, f.local_dim, f"in_dims (frame {j})")
            block = f.A[..., in_g[:, None], in_l]
            if (
                np.abs(f.A[..., in_g[:, None], out_l]).max(initial=0) > 1e-12
                or np.abs(f.A[..., out_g[:, None], in_l]).max(initial=0) > 1e-12
            ):
                raise InputError(f"frames[{j}].A", "block-diagonal between input and output dimensions, as (3.57)")
            local_x = np.linalg.solve(block, (x - f.b[..., in_g])[..., None])[..., 0]
            local = gmr(self.priors, m, c, local_x, in_l)
            out_frame = f.select(out_g, out_l)
            lam, eta = out_frame.information(local.mean, local.covariance, paired=True)
            mean, cov = out_frame.transform(local.mean, local.covariance, paired=True)
            outputs.local.append(local)
            outputs.frame_means.append(mean)
            outputs.frame_covariances.append(cov)
            outputs.frame_precisions.append(lam)
            precision = precision + lam
            information = information + eta
        outputs.mean, outputs.covariance = from_information(precision, information, reg, name="product precision")
        return outputs

    # ---------------------------------------------------------------- checks
    def _check_local(self, local_data: Sequence[object]) -> list[np.ndarray]:
        if len(local_data) != self.n_frames:
            raise ShapeError("local_data", f"{self.n_frames} frames", f"{len(local_data)}")
        return [as_array(x, f"local_data[{j}]", (None, d)) for j, (x, d) in enumerate(zip(local_data, self.local_dims))]

    def _check_frames(self, frames: Sequence[TaskParameters]) -> list[TaskParameters]:
        frames = list(frames)
        if len(frames) != self.n_frames:
            raise ShapeError("frames", f"{self.n_frames} task parameters, one per frame of the model", f"{len(frames)}")
        dim = frames[0].global_dim if frames and isinstance(frames[0], TaskParameters) else None
        steps = frames[0].n_steps if dim is not None else None
        for j, (f, d) in enumerate(zip(frames, self.local_dims)):
            if not isinstance(f, TaskParameters):
                raise InputError(f"frames[{j}]", "a TaskParameters", type(f).__name__)
            if f.local_dim != d:
                raise ShapeError(f"frames[{j}].A", f"{d} columns (the frame's local dimension)", f"{f.local_dim}")
            if f.global_dim != dim:
                raise ShapeError(f"frames[{j}].A", f"{dim} rows like frames[0]", f"{f.global_dim}")
            if f.n_steps != steps:
                raise ShapeError(f"frames[{j}]", f"{steps} steps like frames[0]", f"{f.n_steps}")
        return frames

    @staticmethod
    def _check_inputs(frames: Sequence[TaskParameters], x_in: object) -> np.ndarray:
        x = as_array(x_in, "x_in")
        if x.ndim == 1:
            x = x[:, None]
        steps = frames[0].n_steps
        if steps is not None and x.shape[0] != steps:
            raise ShapeError("x_in", f"one input per step of the task parameters ({steps})", f"{x.shape[0]}")
        return x


def local_data(data: object, frames: Sequence[TaskParameters]) -> list[np.ndarray]:
    """Demonstration data ``xi (T, D)`` seen from each per-step frame (3.50)."""
    x = as_array(data, "data", (None, None))
    out = []
    for j, f in enumerate(frames):
        if f.n_steps != x.shape[0]:
            raise ShapeError(f"frames[{j}]", f"{x.shape[0]} steps, one per datapoint", f"{f.n_steps}")
        out.append(f.to_local(x))
    return out
