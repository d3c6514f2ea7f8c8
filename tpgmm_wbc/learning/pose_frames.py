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

import math

import numpy as np

from ..checks import as_array
from ..compiled import kernel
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


@kernel
def pose_frame_into(
    p: np.ndarray, q: np.ndarray, offset: int, position: np.ndarray, out: np.ndarray, b: np.ndarray, transposed: bool
) -> None:
    """One frame's ``A`` (4.2–4.5) and ``b``, compiled, with the global dimensions permuted.

    Args:
        p: ``(n, 3)`` origins of the frame's pose blocks, metres; q: ``(n, 4)`` unit
            quaternions (not checked).
        offset: 1 with a leading time coordinate, else 0.
        position: ``(D,)`` where each global dimension lands (``argsort`` of the order).
        out: ``(D, D)``, written: ``A[order]`` (rows permuted), or with ``transposed`` its
            transpose ``A^T[:, order] = A^+[:, order]``, the left inverse as
            :class:`~tpgmm_wbc.learning.online.OnlineTPGMR` takes it.
        b: ``(D,)``, written: ``b[order]``.

    ``R(q)`` in the homogeneous form of :class:`PoseFrameBuilder`'s table (every entry a
    quadratic form in ``q``), ``Hplus(q)`` linear (3.20).
    """
    D = out.shape[0]
    for r in range(D):
        b[r] = 0.0
        for c in range(D):
            out[r, c] = 0.0
    block = np.empty((7, 7))
    if offset:
        if transposed:
            out[0, position[0]] = 1.0
        else:
            out[position[0], 0] = 1.0
    for i in range(p.shape[0]):
        w, x, y, z = q[i, 0], q[i, 1], q[i, 2], q[i, 3]
        for r in range(7):
            for c in range(7):
                block[r, c] = 0.0
        block[0, 0] = w * w + x * x - y * y - z * z
        block[0, 1] = 2.0 * (x * y) - 2.0 * (w * z)
        block[0, 2] = 2.0 * (x * z) + 2.0 * (w * y)
        block[1, 0] = 2.0 * (x * y) + 2.0 * (w * z)
        block[1, 1] = w * w - x * x + y * y - z * z
        block[1, 2] = 2.0 * (y * z) - 2.0 * (w * x)
        block[2, 0] = 2.0 * (x * z) - 2.0 * (w * y)
        block[2, 1] = 2.0 * (y * z) + 2.0 * (w * x)
        block[2, 2] = w * w - x * x - y * y + z * z
        # Hplus(q) = [[w, -x, -y, -z], [x, w, -z, y], [y, z, w, -x], [z, -y, x, w]]
        block[3, 3], block[3, 4], block[3, 5], block[3, 6] = w, -x, -y, -z
        block[4, 3], block[4, 4], block[4, 5], block[4, 6] = x, w, -z, y
        block[5, 3], block[5, 4], block[5, 5], block[5, 6] = y, z, w, -x
        block[6, 3], block[6, 4], block[6, 5], block[6, 6] = z, -y, x, w
        s = offset + 7 * i
        for r in range(7):
            for c in range(7):
                if (r < 3) == (c < 3):  # the two diagonal blocks
                    if transposed:
                        out[s + c, position[s + r]] = block[r, c]
                    else:
                        out[position[s + r], s + c] = block[r, c]
        for a in range(3):
            b[position[s + a]] = p[i, a]


@kernel
def pose_frames_into(
    p: np.ndarray,
    q: np.ndarray,
    offset: int,
    position: np.ndarray,
    out: np.ndarray,
    b: np.ndarray,
    transposed: bool,
    tolerance: float,
) -> bool:
    """:func:`pose_frame_into` of ``F`` frames: ``p (F, n, 3)``, ``q (F, n, 4)``, ``out (F, D, D)``,
    ``b (F, D)``. Returns whether every position is finite and every ``|q|^2`` within
    ``tolerance`` of 1 (the frames are built either way)."""
    valid = True
    for f in range(p.shape[0]):
        for i in range(p.shape[1]):
            for a in range(3):
                valid &= math.isfinite(p[f, i, a])
            squared = (
                q[f, i, 0] * q[f, i, 0] + q[f, i, 1] * q[f, i, 1] + q[f, i, 2] * q[f, i, 2] + q[f, i, 3] * q[f, i, 3]
            )
            valid &= abs(squared - 1.0) < tolerance
        pose_frame_into(p[f], q[f], offset, position, out[f], b[f], transposed)
    return valid


class PoseFrameBuilder:
    """Builds the ``A`` and ``b`` of several pose frames at once, for the control tick.

    The entries of ``A`` are linear in ``[1, q_i q_i^T, q_i]`` (``R(q)`` is a quadratic
    form in ``q``, ``Hplus(q)`` is linear), so all frames come out of one matrix product
    with a table computed here once (the numpy reference), or of one compiled call
    (:func:`pose_frames_into`, the default) writing the same entries. Equivalent to
    :func:`pose_task_parameters`, without its per-call validation beyond finiteness and unit
    norms.

    Args:
        n_blocks: poses per frame (2 for the bimanual model).
        with_time: whether the data start with an untransformed time coordinate.
        order: optional permutation of the global dimensions: ``A``'s rows and ``b``'s
            entries come out in this order, ``A[order]`` and ``b[order]`` (e.g.
            :attr:`tpgmm_wbc.learning.online.OnlineTPGMR.order`).
        compiled: :meth:`build_checked` by :func:`pose_frame_into`; False: by the table
            (its numpy reference).
    """

    def __init__(self, n_blocks: int, with_time: bool = True, order: object | None = None, compiled: bool = True):
        self.n_blocks = int(n_blocks)
        self.compiled = bool(compiled)
        offset = int(with_time)
        self.offset = offset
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
        # Where each global dimension lands after the reordering (pose_frame_into's position).
        self.position = np.ascontiguousarray(np.argsort(self.order))
        # b's entries: where each position coordinate lands after the reordering.
        self._b_index = self.position[self._b_index]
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
        if self.compiled and p.shape[0] > 0:  # the kernel checks while it builds
            A, b = np.empty((p.shape[0], self.dim, self.dim)), np.empty((p.shape[0], self.dim))
            p, q = np.ascontiguousarray(p), np.ascontiguousarray(q)
            if not pose_frames_into(p, q, self.offset, self.position, A, b, False, 2 * UNIT_ATOL):
                raise InputError("positions, orientations", "finite positions and unit quaternions")
            return A, b
        norms = np.einsum("pni,pni->pn", q, q)
        if not (np.isfinite(p).all() and np.abs(norms - 1.0).max() < 2 * UNIT_ATOL):
            raise InputError("positions, orientations", "finite positions and unit quaternions")
        return self.build_checked(p, q)

    def build_checked(self, p: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`build` of checked arguments (float arrays ``(P, n, 3)``, ``(P, n, 4)``,
        finite, unit quaternions): the per-tick path."""
        if not self.compiled:
            return self.build_checked_reference(p, q)
        A, b = np.empty((p.shape[0], self.dim, self.dim)), np.empty((p.shape[0], self.dim))
        pose_frames_into(
            np.ascontiguousarray(p), np.ascontiguousarray(q), self.offset, self.position, A, b, False, np.inf
        )
        return A, b

    def build_checked_reference(self, p: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`build_checked` by one product with the table (the numpy reference)."""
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
