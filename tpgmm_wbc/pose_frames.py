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

from .checks import as_array
from .errors import ShapeError
from .quaternion import _hplus, _to_matrix, check_unit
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
    rotations = _to_matrix(q)  # (..., n, 3, 3)
    hamilton = _hplus(q)  # (..., n, 4, 4)
    for i in range(n):
        s = offset + 7 * i
        A[..., s : s + 3, s : s + 3] = rotations[..., i, :, :]
        A[..., s + 3 : s + 7, s + 3 : s + 7] = hamilton[..., i, :, :]
        b[..., s : s + 3] = p[..., i, :]
    return TaskParameters(A, b, np.swapaxes(A, -1, -2), name=name)
