"""Task parameters of coordinate systems for poses: positions and unit quaternions.

For data made of ``n`` poses ``[x_1, e_1, ..., x_n, e_n]`` (each 3 + 4), optionally after
a time coordinate, a frame with origin ``p_i`` and orientation ``q_i`` for block ``i`` is
(4.2–4.5, 4.3.2)

    A = blkdiag(1, R(q_1), Hplus(q_1), ..., R(q_n), Hplus(q_n)),
    b = [0, p_1, 0_4, ..., p_n, 0_4],

so that a local pose ``(x, e)`` maps to ``(R x + p, q * e)``. ``A`` is orthogonal for unit
``q_i`` (``Hplus(q)^T Hplus(q) = |q|^2 I``), hence ``A^+ = A^T``: no decomposition is
needed, which keeps the per-tick update of a frame cheap.

The bimanual frame "the other hand" of (4.3.2) uses the right hand's pose for the left
hand's block and vice versa; the object frame uses the object's pose for both blocks.
"""

from __future__ import annotations

import numpy as np

from ..checks import as_array
from ..errors import InputError, ShapeError
from ..geometry import quaternion_kernels as qk
from ..geometry.quaternion import UNIT_ATOL, check_unit
from .task_parameters import TaskParameters


def pose_task_parameters(
    positions: object, orientations: object, with_time: bool = True, name: str = "frame"
) -> TaskParameters:
    """Frame for ``n`` pose blocks, static or per step.

    Args:
        positions: frame origins ``(n, 3)`` or per step ``(T, n, 3)``, metres, in the
            global (base) frame.
        orientations: unit quaternions ``[w, x, y, z]`` ``(n, 4)`` or ``(T, n, 4)``.
        with_time: prepend the untransformed time coordinate (3.57).
        name: for error messages.

    Returns:
        :class:`TaskParameters` with ``D = d = with_time + 7 n`` and ``A_pinv = A^T``.
    """
    p = as_array(positions, f"{name}.positions")
    if p.ndim not in (2, 3) or p.shape[-1] != 3:
        raise ShapeError(f"{name}.positions", "shape (n, 3) or (T, n, 3)", f"shape {p.shape}")
    q = check_unit(orientations, f"{name}.orientations")
    if q.shape[:-1] != p.shape[:-1]:
        raise ShapeError(f"{name}.orientations", f"shape {(*p.shape[:-1], 4)} matching positions", f"shape {q.shape}")
    n = p.shape[-2]
    lead = p.shape[:-2]
    offset = int(with_time)
    dim = offset + 7 * n
    A = np.zeros((*lead, dim, dim))
    b = np.zeros((*lead, dim))
    if with_time:
        A[..., 0, 0] = 1.0
    rotations = qk.to_matrix(q)  # (..., n, 3, 3)
    hamilton = qk.hplus(q)  # (..., n, 4, 4)
    for i in range(n):
        s = offset + 7 * i
        A[..., s : s + 3, s : s + 3] = rotations[..., i, :, :]
        A[..., s + 3 : s + 7, s + 3 : s + 7] = hamilton[..., i, :, :]
        b[..., s : s + 3] = p[..., i, :]
    return TaskParameters(A, b, np.swapaxes(A, -1, -2), name=name)


def _rotation_table() -> np.ndarray:
    """``T (16, 9)`` with ``R(q).ravel() = (q q^T).ravel() @ T`` for unit ``q``.

    Uses the homogeneous form of the rotation matrix (every entry a quadratic form in
    ``q``), e.g. ``R_00 = w^2 + x^2 - y^2 - z^2`` and ``R_01 = 2 (x y - w z)``.
    """
    w, x, y, z = range(4)
    entries = [
        {(w, w): 1, (x, x): 1, (y, y): -1, (z, z): -1},
        {(x, y): 2, (w, z): -2},
        {(x, z): 2, (w, y): 2},
        {(x, y): 2, (w, z): 2},
        {(w, w): 1, (x, x): -1, (y, y): 1, (z, z): -1},
        {(y, z): 2, (w, x): -2},
        {(x, z): 2, (w, y): -2},
        {(y, z): 2, (w, x): 2},
        {(w, w): 1, (x, x): -1, (y, y): -1, (z, z): 1},
    ]
    table = np.zeros((16, 9))
    for column, terms in enumerate(entries):
        for (a, b), value in terms.items():
            table[4 * a + b, column] = value
    return table


class PoseFrameBuilder:
    """Builds the ``A`` and ``b`` of several pose frames at once, for the control tick.

    The entries of ``A`` are linear in ``[1, q_i q_i^T, q_i]`` (``R(q)`` is a quadratic
    form in ``q``, ``Hplus(q)`` is linear), so all frames come out of one matrix product
    with a table computed here once. Equivalent to :func:`pose_task_parameters`, without
    its per-call validation beyond finiteness and unit norms.

    Args:
        n_blocks: poses per frame (2 for the bimanual model).
        with_time: whether the data start with an untransformed time coordinate.
        order: optional permutation of the global dimensions: ``A``'s rows and ``b``'s
            entries come out in this order, ``A[order]`` and ``b[order]`` (e.g.
            :attr:`tpgmm_wbc.learning.online.OnlineTPGMR.order`).
    """

    def __init__(self, n_blocks: int, with_time: bool = True, order: object | None = None):
        self.n_blocks = int(n_blocks)
        offset = int(with_time)
        self.dim = offset + 7 * self.n_blocks
        dim = self.dim
        n_features = 1 + 20 * self.n_blocks
        table = np.zeros((n_features, dim, dim))
        if with_time:
            table[0, 0, 0] = 1.0
        rotation = _rotation_table().reshape(16, 3, 3)
        hplus_table = qk.hplus(np.eye(4))  # hplus is linear: hplus(q) = sum_a q_a hplus(e_a)
        self._b_index = []
        for i in range(self.n_blocks):
            s = offset + 7 * i
            f = 1 + 20 * i
            table[f : f + 16, s : s + 3, s : s + 3] = rotation
            table[f + 16 : f + 20, s + 3 : s + 7, s + 3 : s + 7] = hplus_table
            self._b_index.extend(range(s, s + 3))
        self.order = np.arange(dim) if order is None else np.asarray(order, dtype=int)
        if np.sort(self.order).tolist() != list(range(dim)):
            raise InputError("order", f"a permutation of range({dim})", repr(order))
        # b's entries: where each position coordinate lands after the reordering.
        self._b_index = np.argsort(self.order)[self._b_index]
        self._table = table[:, self.order].reshape(n_features, dim * dim)

    def build(self, positions: np.ndarray, orientations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``A (P, D, D)`` and ``b (P, D)`` of P frames.

        Args:
            positions: ``(P, n, 3)`` origins of each frame's blocks, metres.
            orientations: ``(P, n, 4)`` unit quaternions ``[w, x, y, z]``.

        Raises:
            ShapeError, InputError: on wrong shapes, non-finite values or non-unit
                quaternions (tolerance :data:`tpgmm_wbc.geometry.quaternion.UNIT_ATOL`).
        """
        p = np.asarray(positions, dtype=float)
        q = np.asarray(orientations, dtype=float)
        n = self.n_blocks
        if p.ndim != 3 or p.shape[1:] != (n, 3) or q.shape != (p.shape[0], n, 4):
            raise ShapeError("positions, orientations", f"(P, {n}, 3) and (P, {n}, 4)", f"{p.shape} and {q.shape}")
        norms = np.einsum("pni,pni->pn", q, q)
        if not (np.isfinite(p).all() and np.abs(norms - 1.0).max() < 2 * UNIT_ATOL):
            raise InputError("positions, orientations", "finite positions and unit quaternions")
        return self.build_checked(p, q)

    def build_checked(self, p: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`build` of checked arguments (float arrays ``(P, n, 3)``, ``(P, n, 4)``,
        finite, unit quaternions): the per-tick path."""
        n = self.n_blocks
        frames = p.shape[0]
        features = np.empty((frames, n, 20))
        features[:, :, :16] = (q[:, :, :, None] * q[:, :, None, :]).reshape(frames, n, 16)
        features[:, :, 16:] = q
        features = np.concatenate([np.ones((frames, 1)), features.reshape(frames, 20 * n)], axis=1)
        A = (features @ self._table).reshape(frames, self.dim, self.dim)
        b = np.zeros((frames, self.dim))
        b[:, self._b_index] = p.reshape(frames, 3 * n)
        return A, b
