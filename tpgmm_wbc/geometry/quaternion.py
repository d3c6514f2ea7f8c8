"""Unit quaternions for orientations: products, Hamilton operators, log/exp maps.

Convention: ``[w, x, y, z]`` (scalar first), Hamilton product, active rotations. Every
function is vectorised over leading axes: a quaternion argument has shape ``(..., 4)``, a
rotation vector ``(..., 3)``, a rotation matrix ``(..., 3, 3)``; leading axes broadcast.
Equation numbers are the thesis's (ch. 3.2.1, 5.9):

- product (3.18), composition ``C_in_A = B_in_A * C_in_B`` (3.19);
- Hamilton operators ``a * b = hplus(a) @ b = hminus(b) @ a`` (3.20, 3.21);
- conjugate (3.28); angular velocity between two orientations ``2 log(e2 * conj(e1))``
  (3.29); log map (3.30) and exp map (3.31), which use *half* the rotation vector:
  ``exp(theta/2 * axis)`` is the rotation by ``theta`` about ``axis``;
- integration with a base-frame angular velocity ``exp(dt/2 omega) * e`` (3.32);
- the selector ``vec = [0_{3x1} I_3]`` (5.9).

Functions whose result only makes sense for unit quaternions (``log``, ``to_matrix``,
``integrate``, ...) check the unit norm at the boundary and raise :class:`QuaternionError`
naming the argument; ``multiply``, ``conjugate`` and the Hamilton operators are linear
algebra and accept any quaternion. The same operations without any checks, for inner loops
and control ticks after the inputs have been validated once, are the kernels of
:mod:`tpgmm_wbc.geometry.quaternion_kernels` (which this module calls).
"""

from __future__ import annotations

import math

import numpy as np

from ..checks import as_array, check_positive
from ..errors import InputError, QuaternionError, ShapeError
from . import quaternion_kernels as qk

#: Tolerance on ``| |q| - 1 |`` for a quaternion to count as unit.
UNIT_ATOL = 1e-6

#: Tolerance on ``max |R^T R - I|`` for a matrix to count as a rotation.
ROTATION_ATOL = 1e-6

#: The identity rotation ``[1, 0, 0, 0]`` (read-only).
IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])
IDENTITY.setflags(write=False)

# --------------------------------------------------------------------------- checks


def check_unit(q: object, name: str = "q", atol: float = UNIT_ATOL) -> np.ndarray:
    """Return ``q`` as a finite float array of shape ``(..., 4)`` with unit norms.

    Raises:
        ShapeError, NonFiniteError: from :func:`tpgmm_wbc.checks.as_array`.
        QuaternionError: if some ``| |q| - 1 | > atol``; the message gives the first
            offending index and its norm.
    """
    if type(q) is np.ndarray and q.shape == (4,) and q.dtype == np.float64:
        # One float quaternion (every control tick): the norm without numpy's reductions.
        # NaN or infinity fail the comparison and go the checked way below, which names them.
        w, x, y, z = q.tolist()
        if abs(math.sqrt(w * w + x * x + y * y + z * z) - 1.0) <= atol:
            return q
    array = as_array(q, name, (..., 4))
    deviation = np.abs(np.linalg.norm(array, axis=-1) - 1.0)
    if deviation.size and deviation.max() > atol:
        index = np.unravel_index(int(np.argmax(deviation > atol)), deviation.shape)
        norm = float(np.linalg.norm(array[index]))
        where = f" at index {tuple(int(i) for i in index)}" if index else ""
        raise QuaternionError(
            name,
            f"unit quaternions [w, x, y, z] (| |q| - 1 | <= {atol:g}); use quaternion.normalize",
            f"norm {norm:.9g}{where}",
        )
    return array


def check_continuous(sequence: object, name: str = "sequence", axis: int = 0) -> np.ndarray:
    """Return ``sequence`` (shape ``(..., 4)``, time along ``axis``) if it is sign-continuous.

    Sign-continuous means the dot product of every sample with the previous one along
    ``axis`` is non-negative (ch. 4.3.1): finite differences and Gaussians in the
    embedding space are meaningless across a jump from ``e`` to ``-e``.

    Raises:
        QuaternionError: naming the index of the first flip and suggesting
            :func:`make_continuous`.
    """
    array = as_array(sequence, name, (..., 4))
    moved = _time_first(array, name, axis)
    dots = np.sum(moved[1:] * moved[:-1], axis=-1)
    if dots.size and (dots < 0).any():
        first = np.argwhere(dots < 0)[0]
        index = (int(first[0]) + 1,) + tuple(int(i) for i in first[1:])
        raise QuaternionError(
            name,
            "a sign-continuous quaternion sequence (dot product of consecutive samples >= 0);"
            " fix it with tpgmm_wbc.geometry.quaternion.make_continuous",
            f"a sign flip at index {index[0] if len(index) == 1 else index}"
            f" (dot product with the previous sample {float(dots[tuple(first)]):.3g})",
        )
    return array


def _time_first(array: np.ndarray, name: str, axis: int) -> np.ndarray:
    """``array`` with its time axis moved first; the last axis (components) may not be it."""
    if array.ndim < 2:
        raise ShapeError(name, "a sequence of quaternions, shape (T, ..., 4)", f"shape {array.shape}")
    axis = int(axis)
    if not -array.ndim <= axis < array.ndim or axis % array.ndim == array.ndim - 1:
        raise InputError("axis", f"a time axis of {name} other than the last (component) axis", str(axis))
    return np.moveaxis(array, axis, 0)


def _broadcast(a: np.ndarray, b: np.ndarray, names: str, tail_a: int = 1, tail_b: int = 1) -> None:
    """Raise :class:`ShapeError` unless the leading (batch) axes of ``a`` and ``b`` broadcast."""
    try:
        np.broadcast_shapes(a.shape[: a.ndim - tail_a], b.shape[: b.ndim - tail_b])
    except ValueError:
        raise ShapeError(names, "broadcast-compatible leading axes", f"shapes {a.shape} and {b.shape}") from None


# ------------------------------------------------------------------------ algebra


def multiply(a: object, b: object) -> np.ndarray:
    """Hamilton product ``a * b`` (3.18), shape ``(..., 4)``; inputs need not be unit.

    For orientations, ``multiply(B_in_A, C_in_B) = C_in_A`` (3.19): the left factor is
    applied last, in the base frame.
    """
    a = as_array(a, "a", (..., 4))
    b = as_array(b, "b", (..., 4))
    _broadcast(a, b, "a, b")
    return qk.mul(a, b)


def conjugate(e: object) -> np.ndarray:
    """Conjugate ``[w, -x, -y, -z]`` (3.28), shape ``(..., 4)``; the inverse of a unit quaternion."""
    return qk.conj(as_array(e, "e", (..., 4)))


def hplus(a: object) -> np.ndarray:
    """Left Hamilton operator (3.20): ``hplus(a) @ b == multiply(a, b)``; shape ``(..., 4, 4)``."""
    return qk.hplus(as_array(a, "a", (..., 4)))


def hminus(b: object) -> np.ndarray:
    """Right Hamilton operator (3.21): ``hminus(b) @ a == multiply(a, b)``; shape ``(..., 4, 4)``.

    ``hplus(a)`` and ``hminus(b)`` commute for all ``a, b`` (associativity of the product).
    """
    return qk.hminus(as_array(b, "b", (..., 4)))


def vec(x: object, matrix: bool = False) -> np.ndarray:
    """Apply the selector ``[0_{3x1} I_3]`` (5.9).

    Args:
        x: a quaternion ``(..., 4)``, or with ``matrix=True`` a 4x4 matrix ``(..., 4, 4)``.
        matrix: treat ``x`` as matrices (a ``(4, 4)`` array is otherwise four quaternions).

    Returns:
        the vector part ``(..., 3)``, or the "star" form ``M_star = [0 I_3] @ M`` of
        shape ``(..., 3, 4)`` (e.g. ``vec(hminus(b), matrix=True)``, used in table 5.1).
    """
    if matrix:
        return as_array(x, "x", (..., 4, 4))[..., 1:, :]
    return as_array(x, "x", (..., 4))[..., 1:]


def normalize(q: object, name: str = "q") -> np.ndarray:
    """Return ``q / |q|``, shape ``(..., 4)``.

    Raises:
        QuaternionError: if some ``|q|`` is (numerically) zero, naming the first index.
    """
    array = as_array(q, name, (..., 4))
    norm = np.linalg.norm(array, axis=-1, keepdims=True)
    if norm.size and norm.min() < 1e-12:
        index = np.unravel_index(int(np.argmin(norm[..., 0])), norm.shape[:-1])
        where = f" at index {tuple(int(i) for i in index)}" if index else ""
        raise QuaternionError(name, "non-zero quaternions", f"norm {float(norm[index][0]):.3g}{where}")
    return array / norm


# -------------------------------------------------------------------- log and exp


def log(e: object) -> np.ndarray:
    """Logarithmic map (3.30): ``log([v, u]) = arccos(v) u / |u|``, ``0`` if ``u = 0``.

    Args:
        e: unit quaternions, shape ``(..., 4)``.

    Returns:
        half rotation vectors, shape ``(..., 3)`` (``|log e| = theta / 2`` for a rotation
        by ``theta``). No sign is chosen: for ``v < 0`` the result has norm in
        ``(pi/2, pi]``; apply :func:`nearest_sign` (or ``shortest=True`` in
        :func:`angular_velocity_between`) first to get the shortest rotation.
    """
    return qk.log(check_unit(e, "e"))


def exp(n: object) -> np.ndarray:
    """Exponential map (3.31): ``exp(n) = [cos|n|, sin|n| n / |n|]``, ``exp(0) = [1, 0, 0, 0]``.

    Args:
        n: half rotation vectors (rad), shape ``(..., 3)``; any norm (bijective with
            :func:`log` for ``|n| < pi``).

    Returns:
        unit quaternions, shape ``(..., 4)``.
    """
    return qk.exp(as_array(n, "n", (..., 3)))


# ------------------------------------------------------------ rotation matrices


def to_matrix(e: object) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` of unit quaternions ``(..., 4)``.

    ``to_matrix(multiply(a, b)) == to_matrix(a) @ to_matrix(b)``; ``e`` and ``-e`` give
    the same matrix.
    """
    return qk.to_matrix(check_unit(e, "e"))


def from_matrix(matrix: object, atol: float = ROTATION_ATOL) -> np.ndarray:
    """Unit quaternions ``(..., 4)`` of rotation matrices ``(..., 3, 3)``, sign with ``w >= 0``.

    Closed form (Shepperd's method): of the four algebraically equivalent expressions,
    each sample uses the one with the largest square root, so no branch divides by a
    small number.

    Raises:
        InputError: if a matrix is not a rotation (``max |R^T R - I| > atol`` or
            ``det R <= 0``), naming the first offending index.
    """
    R = as_array(matrix, "matrix", (..., 3, 3))
    if R.size == 0:
        return np.zeros(R.shape[:-2] + (4,))
    error = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max(axis=(-1, -2))
    bad = (error > atol) | (np.linalg.det(R) <= 0)
    if bad.any():
        index = tuple(int(i) for i in np.argwhere(bad)[0])
        where = f" at index {index}" if index else ""
        raise InputError(
            "matrix",
            f"rotation matrices (max |R^T R - I| <= {atol:g}, det R > 0)",
            f"orthogonality error {float(error[index]):.3g}, det {float(np.linalg.det(R[index])):.3g}{where}",
        )
    r00, r01, r02 = R[..., 0, 0], R[..., 0, 1], R[..., 0, 2]
    r10, r11, r12 = R[..., 1, 0], R[..., 1, 1], R[..., 1, 2]
    r20, r21, r22 = R[..., 2, 0], R[..., 2, 1], R[..., 2, 2]
    # t_k = 4 q_k^2 for k = w, x, y, z; the other components follow from the off-diagonals.
    t = np.stack([1 + r00 + r11 + r22, 1 + r00 - r11 - r22, 1 - r00 + r11 - r22, 1 - r00 - r11 + r22], -1)
    candidates = np.stack(
        [
            np.stack([t[..., 0], r21 - r12, r02 - r20, r10 - r01], -1),
            np.stack([r21 - r12, t[..., 1], r01 + r10, r02 + r20], -1),
            np.stack([r02 - r20, r01 + r10, t[..., 2], r12 + r21], -1),
            np.stack([r10 - r01, r02 + r20, r12 + r21, t[..., 3]], -1),
        ],
        axis=-2,
    )
    best = np.argmax(t, axis=-1)
    q = np.take_along_axis(candidates, best[..., None, None], axis=-2)[..., 0, :]
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0, -q, q)


# ------------------------------------------------------- velocities and signs


def integrate(e: object, omega: object, dt: float) -> np.ndarray:
    """One step of (3.32): ``exp(dt/2 * omega) * e``, renormalised.

    Args:
        e: unit quaternions, shape ``(..., 4)``.
        omega: angular velocities in the base frame (rad/s), shape ``(..., 3)``.
        dt: time step (s), > 0.

    Returns:
        unit quaternions, shape ``(..., 4)``; exact for ``omega`` constant over the step.
    """
    e = check_unit(e, "e")
    omega = as_array(omega, "omega", (..., 3))
    _broadcast(e, omega, "e, omega")
    dt = check_positive(dt, "dt")
    return qk.integrate(e, omega, dt)


def angular_velocity_between(e1: object, e2: object, dt: float = 1.0, shortest: bool = False) -> np.ndarray:
    """Constant base-frame angular velocity taking ``e1`` to ``e2`` in ``dt``: ``2 log(e2 * conj(e1)) / dt`` (3.29).

    Args:
        e1, e2: unit quaternions, shape ``(..., 4)`` (broadcast).
        dt: duration (s), > 0.
        shortest: if true, use the sign of ``e2`` nearest ``e1`` first, so the result is
            the shortest rotation (norm ``<= pi / dt``). The default follows (3.29)
            literally, which is already the shortest for sign-continuous pairs.

    Returns:
        angular velocities (rad/s), shape ``(..., 3)``; ``integrate(e1, result, dt) == e2``
        up to sign.
    """
    e1 = check_unit(e1, "e1")
    e2 = check_unit(e2, "e2")
    _broadcast(e1, e2, "e1, e2")
    dt = check_positive(dt, "dt")
    d = qk.mul(e2, qk.conj(e1))
    if shortest:
        d = np.where(d[..., :1] < 0, -d, d)
    return 2.0 * qk.log(d) / dt


def angle_between(e1: object, e2: object) -> np.ndarray:
    """Angle (rad, in ``[0, pi]``) of the rotation between orientations ``e1`` and ``e2``, shape ``(...)``.

    Independent of the signs of ``e1`` and ``e2``.
    """
    e1 = check_unit(e1, "e1")
    e2 = check_unit(e2, "e2")
    _broadcast(e1, e2, "e1, e2")
    d = qk.mul(e2, qk.conj(e1))
    return 2.0 * np.arctan2(np.linalg.norm(d[..., 1:], axis=-1), np.abs(d[..., 0]))


def make_continuous(sequence: object, axis: int = 0) -> np.ndarray:
    """Flip signs along the time ``axis`` so consecutive samples have non-negative dot products.

    A sample is flipped when its dot product with the (already corrected) previous sample
    is negative (ch. 4.3.1); the first sample is kept. The rotations are unchanged.

    Args:
        sequence: quaternions, shape ``(T, ..., 4)`` (or time along another ``axis``, e.g.
            ``-2`` for ``(..., T, 4)``); unit norm is not required.
        axis: the time axis; not the last (component) axis.

    Returns:
        the corrected sequence, same shape.
    """
    array = as_array(sequence, "sequence", (..., 4))
    moved = _time_first(array, "sequence", axis)
    # Flipping sample k flips the sign of its dot products with both neighbours, so the
    # correction of sample k is the product of the signs of all dot products up to k.
    step = np.where(np.sum(moved[1:] * moved[:-1], axis=-1) < 0, -1.0, 1.0)
    signs = np.concatenate([np.ones_like(step[:1]), np.cumprod(step, axis=0)], axis=0)
    return np.moveaxis(moved * signs[..., None], 0, axis)


def nearest_sign(e: object, reference: object) -> np.ndarray:
    """Of ``+e`` and ``-e``, the one nearest ``reference`` (ch. 4.3.1), shape ``(..., 4)``.

    Nearest in the Euclidean distance of R^4, i.e. ``-e`` when ``dot(e, reference) < 0``;
    unit norm is not required. Use it on measured orientations before comparing them with
    a learned (sign-continuous) reference.
    """
    e = as_array(e, "e", (..., 4))
    reference = as_array(reference, "reference", (..., 4))
    _broadcast(e, reference, "e, reference")
    return qk.nearest_sign(e, reference)


# ------------------------------------------------------------- covariances


def tangent_covariance(mean: object, covariance: object, axes: str = "world") -> np.ndarray:
    """Covariance (3, 3) rad^2 of rotation vectors from a Gaussian over quaternion components.

    A GMR output ``N(mu, Sigma)`` over quaternions is used through its normalised mean
    ``e = mu / |mu|``. To first order a perturbation ``d mu`` changes it by ``d e = d mu / |mu|``
    (its radial part vanishes below), which is the rotation

    - ``axes="world"``: ``d theta = 2 vec(d e * conj(e))``, base-frame axes (3.29, 3.32);
    - ``axes="local"``: ``d theta = 2 vec(conj(e) * d e)``, the axes of ``e`` (e.g. the
      target frame of an orientation task).

    Returns ``J Sigma J^T`` with that linear map ``J`` (3, 4).

    Args:
        mean: ``mu`` (4,), not necessarily unit.
        covariance: ``Sigma`` (4, 4).
        axes: ``"world"`` or ``"local"``.
    """
    mu = as_array(mean, "mean", (4,))
    sigma = as_array(covariance, "covariance", (4, 4))
    if axes not in ("world", "local"):
        raise InputError("axes", "'world' or 'local'", repr(axes))
    norm = float(np.linalg.norm(mu))
    if norm < 1e-12:
        raise QuaternionError("mean", "a non-zero quaternion mean", f"norm {norm:.3g}")
    return qk.tangent_covariance(mu, sigma, norm, axes)
