"""Task parameters ``{A_j, b_j}``: one candidate frame (or candidate projection) of a TP-GMM.

A frame maps local coordinates ``X`` (``d`` dimensions) to global ones ``xi`` (``D``
dimensions): ``xi = A X + b`` (3.47, 3.48, 3.55). For a coordinate system ``A`` is a
rotation and ``b`` an origin; chapters 5 and 6 of the thesis use operators built from
Jacobians, where ``A`` is ``D x d`` with ``d != D`` and may be rank-deficient.

A frame holds one pair ``(A, b)`` or one pair per time step (a leading axis ``T``).
"""

from __future__ import annotations

import numpy as np

from ..checks import as_array
from ..errors import ShapeError, SingularMatrixError

# Singular values of A below RCOND * (largest singular value) count as zero.
RCOND = 1e-10


class TaskParameters:
    """One frame ``{A, b}`` for one or ``T`` time steps.

    Args:
        A: ``(D, d)`` or ``(T, D, d)``.
        b: ``(D,)`` or ``(T, D)``.
        A_pinv: optional left inverse of ``A``, ``(d, D)`` or ``(T, d, D)``. Passing it
            asserts that ``A`` has full column rank (e.g. ``A.T`` for an orthogonal ``A``)
            and saves a singular value decomposition; otherwise it is computed.
        name: used in error messages.

    Attributes:
        full_column_rank: whether every ``A_t`` has rank ``d``. Then local coordinates
            are unique (3.50) and transformed precisions have the closed form
            ``A^+T Sigma^-1 A^+``.
    """

    def __init__(self, A: object, b: object, A_pinv: object | None = None, name: str = "frame"):
        self.name = name
        self.A = as_array(A, f"{name}.A")
        if self.A.ndim not in (2, 3):
            raise ShapeError(f"{name}.A", "shape (D, d) or (T, D, d)", f"shape {self.A.shape}")
        lead = self.A.shape[:-2]
        self.b = as_array(b, f"{name}.b", (*lead, self.A.shape[-2]))
        # (U, 1/s or 0, V^T, kept) of A, when A_pinv is computed here.
        self._svd: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
        if A_pinv is not None:
            self.A_pinv = as_array(A_pinv, f"{name}.A_pinv", (*lead, self.A.shape[-1], self.A.shape[-2]))
            self.full_column_rank = True
        else:
            u, s, vt = np.linalg.svd(self.A, full_matrices=False)
            keep = s > RCOND * s[..., :1]
            s_inv = np.where(keep, 1.0 / np.where(keep, s, 1.0), 0.0)
            self._svd = (u, s_inv, vt, keep)
            self.A_pinv = np.swapaxes(vt, -1, -2) @ (s_inv[..., :, None] * np.swapaxes(u, -1, -2))
            self.full_column_rank = bool(keep.shape[-1] == self.A.shape[-1] and keep.all())

    @property
    def pinv_given(self) -> bool:
        """Whether ``A_pinv`` was supplied (rather than computed from an SVD of ``A``)."""
        return self._svd is None

    @property
    def global_dim(self) -> int:
        """``D``, the dimension of global coordinates."""
        return self.A.shape[-2]

    @property
    def local_dim(self) -> int:
        """``d``, the dimension of this frame's local coordinates."""
        return self.A.shape[-1]

    @property
    def n_steps(self) -> int | None:
        """``T`` for per-step task parameters, ``None`` for a single pair."""
        return self.A.shape[0] if self.A.ndim == 3 else None

    def to_local(self, xi: object) -> np.ndarray:
        """Local coordinates ``X = A^-1 (xi - b)`` (3.50) of global data ``xi``.

        Args:
            xi: ``(T, D)`` for per-step parameters (one point per step), or ``(N, D)``
                for a single pair.

        For a non-square ``A`` of full column rank this is the least-squares solution
        ``A^+ (xi - b)``.

        Raises:
            SingularMatrixError: if ``A`` is rank-deficient, so that local coordinates
                are not unique (give local data directly instead).
        """
        if not self.full_column_rank:
            raise SingularMatrixError(
                f"{self.name}.A",
                f"full column rank {self.local_dim} to compute local data by (3.50) "
                "(pass local data directly for rank-deficient operators)",
            )
        n = self.n_steps
        xi = as_array(xi, "xi", (n, self.global_dim) if n is not None else (None, self.global_dim))
        return np.einsum("...ij,...j->...i", self.A_pinv, xi - self.b)

    def transform(
        self, mean: np.ndarray, covariance: np.ndarray, paired: bool = False
    ) -> tuple[np.ndarray, np.ndarray]:
        """Global ``N(A mu + b, A Sigma A^T)`` of local Gaussians (3.55).

        Args:
            mean: ``(*M, d)``; covariance: ``(*M, d, d)``.

        Returns:
            ``(*F, *M, D)`` and ``(*F, *M, D, D)`` where ``*F`` is ``(T,)`` for per-step
            parameters and empty otherwise. With ``paired=True`` the first axis of ``M``
            is the step axis instead (one local Gaussian per step): ``(*M, D)``.
        """
        A, b = self._broadcast(self._extra_axes(mean, paired))
        return (
            np.einsum("...ij,...j->...i", A, mean) + b,
            A @ covariance @ np.swapaxes(A, -1, -2),
        )

    def information(
        self,
        mean: np.ndarray,
        covariance: np.ndarray | None = None,
        prec_chol: np.ndarray | None = None,
        paired: bool = False,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Information form ``(Lambda, eta)`` of the transformed Gaussians (3.55).

        ``Lambda`` is the pseudo-inverse of ``A Sigma A^T``: it carries no information in
        directions ``A`` cannot reach, so rank-deficient frames enter a product (3.56)
        without inventing certainty. For full column rank,
        ``Lambda = A^+T Sigma^-1 A^+`` and ``eta = A^+T Sigma^-1 (mu + A^+ b)``.
        Otherwise, with ``A = U_r S_r V_r^T`` (rank ``r``),
        ``Lambda = U_r S_r^-1 (V_r^T Sigma V_r)^-1 S_r^-1 U_r^T``, the precision of the
        marginal of ``Sigma`` on the reachable directions.

        Args:
            mean: local means ``(*M, d)``.
            covariance: local covariances ``(*M, d, d)``; or instead
            prec_chol: their precision Cholesky factors (used when ``A`` has full column
                rank: no factorisation at reproduction time).
            paired: as in :meth:`transform`.

        Returns:
            ``Lambda (*F, *M, D, D)`` and ``eta (*F, *M, D)``.
        """
        extra = self._extra_axes(mean, paired)
        A, b = self._broadcast(extra)
        if self.full_column_rank:
            pinv = self._expand(self.A_pinv, extra)
            if prec_chol is None:
                from .gaussian import precision_cholesky

                prec_chol = precision_cholesky(covariance, f"{self.name} covariance")
            # W = U^T A^+ so that Lambda = W^T W.
            w = np.swapaxes(prec_chol, -1, -2) @ pinv
            precision = np.swapaxes(w, -1, -2) @ w
            local = mean + np.einsum("...ij,...j->...i", pinv, b)
            whitened = np.einsum("...ji,...j->...i", prec_chol, local)
            information = np.einsum("...ji,...j->...i", w, whitened)
            return precision, information
        if covariance is None:
            raise SingularMatrixError(f"{self.name}.A", "full column rank when only precision factors are given")
        u, s_inv, vt, keep = (self._expand(x, extra) for x in self._svd)
        v = np.swapaxes(vt, -1, -2)
        projected = vt @ covariance @ v
        # Decouple the unreachable directions before inverting; their rows of
        # S^-1 U^T are zero, so they leave Lambda untouched.
        mask = keep[..., :, None] & keep[..., None, :]
        projected = np.where(mask, projected, 0.0) + np.where(keep, 0.0, 1.0)[..., None] * np.eye(keep.shape[-1])
        m = s_inv[..., :, None] * np.swapaxes(u, -1, -2)
        precision = np.swapaxes(m, -1, -2) @ np.linalg.solve(projected, m)
        precision = 0.5 * (precision + np.swapaxes(precision, -1, -2))
        global_mean = np.einsum("...ij,...j->...i", A, mean) + b
        return precision, np.einsum("...ij,...j->...i", precision, global_mean)

    def _extra_axes(self, mean: np.ndarray, paired: bool) -> int:
        if paired and self.n_steps is not None:
            if mean.ndim < 2 or mean.shape[0] != self.n_steps:
                raise ShapeError("mean", f"a leading axis of {self.n_steps} steps", f"shape {mean.shape}")
            return mean.ndim - 2
        return mean.ndim - 1

    def _expand(self, array: np.ndarray, extra: int) -> np.ndarray:
        """Insert ``extra`` singleton axes after the step axis so per-step parameters
        broadcast against ``(*M, ...)`` batches of local Gaussians."""
        core = 2 if array.ndim - (1 if self.n_steps is not None else 0) == 2 else 1
        lead = array.shape[: array.ndim - core]
        return array.reshape(*lead, *([1] * extra), *array.shape[array.ndim - core :])

    def _broadcast(self, extra: int) -> tuple[np.ndarray, np.ndarray]:
        return self._expand(self.A, extra), self._expand(self.b, extra)

    def select(self, rows: np.ndarray, cols: np.ndarray) -> TaskParameters:
        """The sub-frame ``{A[rows, cols], b[rows]}`` (e.g. the output block for GMR)."""
        A = self.A[..., rows, :][..., :, cols]
        pinv = self.A_pinv[..., cols, :][..., :, rows] if self.pinv_given else None
        return TaskParameters(A, self.b[..., rows], pinv, name=f"{self.name}[out]")

    def __repr__(self) -> str:
        steps = f", T={self.n_steps}" if self.n_steps is not None else ""
        return f"TaskParameters({self.name!r}, D={self.global_dim}, d={self.local_dim}{steps})"
