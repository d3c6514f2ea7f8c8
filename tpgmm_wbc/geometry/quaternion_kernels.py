"""Unchecked quaternion kernels for per-tick and inner-loop code.

The same operations as :mod:`tpgmm_wbc.geometry.quaternion` (which implements its validated
API with these), without any validation: no shape, finiteness or unit-norm checks, no
broadcasting checks. Pass float arrays that are already known to be right, e.g. after one
check at a boundary, and call these in loops or on every control tick.

Conventions are the module's: quaternions ``[w, x, y, z]`` (scalar first), Hamilton
product, active rotations; a quaternion argument has shape ``(..., 4)``, a (half) rotation
vector ``(..., 3)``; every kernel is batched over the leading axes, which broadcast with
numpy's rules. Equation numbers are the thesis's (ch. 3.2.1).
"""

from __future__ import annotations

import math

import numpy as np

from ..compiled import kernel

__all__ = [
    "conj",
    "exp",
    "hminus",
    "hplus",
    "integrate",
    "log",
    "mul",
    "nearest_sign",
    "tangent_covariance",
    "tangent_covariance_into",
    "to_matrix",
    "unit_attractor_into",
]

# Below this norm of the vector part (log) or of the rotation vector (exp), the Taylor
# branches are used: they avoid 0/0 and are exact to double precision there.
_SMALL = 1e-4

# hplus(a)[i, j] = _HPLUS_SIGN[i, j] * a[_HPLUS_INDEX[i, j]], hminus likewise (3.20, 3.21).
_HPLUS_INDEX = np.array([[0, 1, 2, 3], [1, 0, 3, 2], [2, 3, 0, 1], [3, 2, 1, 0]])
_HPLUS_SIGN = np.array([[1.0, -1, -1, -1], [1, 1, -1, 1], [1, 1, 1, -1], [1, -1, 1, 1]])
_HMINUS_SIGN = np.array([[1.0, -1, -1, -1], [1, 1, 1, -1], [1, -1, 1, 1], [1, 1, -1, 1]])
_CONJ_SIGN = np.array([1.0, -1.0, -1.0, -1.0])


def mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` (3.18): ``(..., 4), (..., 4) -> (..., 4)``; any norms."""
    # hplus(a) @ b with hplus built by a gather and a sign table: a few numpy calls whatever
    # the batch size, so a single product (every control tick) costs microseconds.
    return np.matmul(hplus(a), b[..., None])[..., 0]


def hplus(a: np.ndarray) -> np.ndarray:
    """Left Hamilton operator (3.20), ``(..., 4) -> (..., 4, 4)``: ``hplus(a) @ b == mul(a, b)``."""
    return a[..., _HPLUS_INDEX] * _HPLUS_SIGN


def hminus(b: np.ndarray) -> np.ndarray:
    """Right Hamilton operator (3.21), ``(..., 4) -> (..., 4, 4)``: ``hminus(b) @ a == mul(a, b)``."""
    return b[..., _HPLUS_INDEX] * _HMINUS_SIGN


def conj(e: np.ndarray) -> np.ndarray:
    """Conjugate ``[w, -x, -y, -z]`` (3.28), ``(..., 4) -> (..., 4)``."""
    return e * _CONJ_SIGN


def log(e: np.ndarray) -> np.ndarray:
    """Logarithmic map (3.30) of unit quaternions, ``(..., 4) -> (..., 3)`` half rotation vectors.

    ``|log e| = theta / 2`` for a rotation by ``theta``; no sign is chosen (for ``w < 0`` the
    norm is in ``(pi/2, pi]``). The input is not checked for unit norm.
    """
    v = e[..., 0]
    u = e[..., 1:]
    s = np.sqrt(np.sum(u * u, axis=-1))
    # arctan2(s, v) equals arccos(v) for unit quaternions but keeps full precision near
    # v = +-1, where arccos is ill-conditioned.
    angle = np.arctan2(s, v)
    small = s < _SMALL
    if not small.any():  # the common case, without the branches below
        return (angle / s)[..., None] * u
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        scale = angle / s
        # Small |u|, v > 0: arctan(s/v)/s = (1/v)(1 - (s/v)^2/3 + (s/v)^4/5 - ...), exact here.
        r2 = (s / v) ** 2
        taylor = (1.0 - r2 / 3.0 + r2 * r2 / 5.0) / v
        # Small |u|, v < 0 (a rotation by nearly 2 pi): norm ~pi along u/|u|; 0 if u = 0 (3.30).
        far = np.where(s > 0, scale, 0.0)
    scale = np.where(small, np.where(v > 0, taylor, far), scale)
    return scale[..., None] * u


def exp(n: np.ndarray) -> np.ndarray:
    """Exponential map (3.31), ``(..., 3) -> (..., 4)``: ``[cos|n|, sin|n| n / |n|]``, ``exp(0) = 1``.

    ``n`` is a half rotation vector (rad): ``exp(theta/2 * axis)`` rotates by ``theta``.
    """
    r = np.sqrt(np.sum(n * n, axis=-1))
    out = np.empty(n.shape[:-1] + (4,))
    out[..., 0] = np.cos(r)
    small = r < _SMALL
    if not small.any():
        out[..., 1:] = (np.sin(r) / r)[..., None] * n
        return out
    r2 = r * r
    with np.errstate(divide="ignore", invalid="ignore"):
        # sin(r)/r; Taylor to r^4 below _SMALL (next term r^6/5040 < 1e-27).
        sinc = np.where(small, 1.0 - r2 / 6.0 + r2 * r2 / 120.0, np.sin(r) / r)
    out[..., 1:] = sinc[..., None] * n
    return out


def to_matrix(e: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` of unit quaternions ``(..., 4)`` (not checked)."""
    if e.shape == (4,):  # one quaternion (a control tick's target): one compiled call
        out = np.empty((3, 3))
        _to_matrix_into(e, out)
        return out
    w, x, y, z = e[..., 0], e[..., 1], e[..., 2], e[..., 3]
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    # Filled entry by entry: a control tick converts single quaternions, where stacking
    # nine scalars costs more than the arithmetic.
    out = np.empty(np.shape(w) + (3, 3))
    out[..., 0, 0], out[..., 0, 1], out[..., 0, 2] = 1 - 2 * (yy + zz), 2 * (xy - wz), 2 * (xz + wy)
    out[..., 1, 0], out[..., 1, 1], out[..., 1, 2] = 2 * (xy + wz), 1 - 2 * (xx + zz), 2 * (yz - wx)
    out[..., 2, 0], out[..., 2, 1], out[..., 2, 2] = 2 * (xz - wy), 2 * (yz + wx), 1 - 2 * (xx + yy)
    return out


@kernel
def _to_matrix_into(e: np.ndarray, out: np.ndarray) -> None:
    """:func:`to_matrix` of one quaternion ``(4,)`` into ``out`` ``(3, 3)``, the same arithmetic."""
    w, x, y, z = e[0], e[1], e[2], e[3]
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    out[0, 0], out[0, 1], out[0, 2] = 1 - 2 * (yy + zz), 2 * (xy - wz), 2 * (xz + wy)
    out[1, 0], out[1, 1], out[1, 2] = 2 * (xy + wz), 1 - 2 * (xx + zz), 2 * (yz - wx)
    out[2, 0], out[2, 1], out[2, 2] = 2 * (xz - wy), 2 * (yz + wx), 1 - 2 * (xx + yy)


def integrate(e: np.ndarray, omega: np.ndarray, dt: float) -> np.ndarray:
    """One step of (3.32), ``exp(dt/2 * omega) * e`` renormalised.

    ``e`` unit quaternions ``(..., 4)``, ``omega`` base-frame angular velocities (rad/s)
    ``(..., 3)``, ``dt`` (s) > 0; returns ``(..., 4)``.
    """
    q = mul(exp(0.5 * dt * omega), e)
    # Renormalise so that rounding does not accumulate over long rollouts.
    return q / np.sqrt(np.sum(q * q, axis=-1, keepdims=True))


def nearest_sign(e: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Of ``+e`` and ``-e`` ``(..., 4)``, the one nearest ``reference`` ``(..., 4)`` (``-e`` iff ``e . ref < 0``)."""
    return np.where(np.sum(e * reference, axis=-1, keepdims=True) < 0, -e, e)


def tangent_covariance(mu: np.ndarray, sigma: np.ndarray, norm: float, axes: str) -> np.ndarray:
    """Rotation-vector covariance (3, 3) rad^2 of a Gaussian over quaternion components.

    Args:
        mu: the mean ``(4,)``, not necessarily unit; ``norm = |mu| > 0`` (not checked).
        sigma: its covariance ``(4, 4)``.
        norm: ``|mu|``.
        axes: ``"world"`` (base-frame axes) or anything else for ``"local"`` (the axes of
            ``mu / |mu|``); see :func:`tpgmm_wbc.geometry.quaternion.tangent_covariance`.
    """
    conj_mean = conj(mu / norm)
    operator = hminus(conj_mean) if axes == "world" else hplus(conj_mean)
    jacobian = 2.0 * operator[1:, :] / norm
    out = jacobian @ sigma @ jacobian.T
    return 0.5 * (out + out.T)


# ------------------------------------------------------------- compiled, for per-tick kernels


@kernel
def unit_attractor_into(mu: np.ndarray, reference: np.ndarray, unit: np.ndarray) -> float:
    """Compiled: ``mu (4,) / |mu|`` with the sign nearest ``reference (4,)`` (as
    :func:`nearest_sign`) into ``unit (4,)``; returns ``|mu|`` (0 or NaN: ``unit`` unset)."""
    norm = math.sqrt(mu[0] * mu[0] + mu[1] * mu[1] + mu[2] * mu[2] + mu[3] * mu[3])
    if not norm > 0.0:
        return norm
    dot = 0.0
    for i in range(4):
        unit[i] = mu[i] / norm
        dot += unit[i] * reference[i]
    if dot < 0.0:
        for i in range(4):
            unit[i] = -unit[i]
    return norm


@kernel
def tangent_covariance_into(mu: np.ndarray, sigma: np.ndarray, norm: float, out: np.ndarray) -> None:
    """Compiled :func:`tangent_covariance` with ``axes="world"``: ``mu (4,)``, ``sigma (4, 4)``
    (the lower triangle is read), ``norm = |mu| > 0``, into ``out (3, 3)``, symmetric.

    ``J = 2 Hminus(conj(mu / |mu|))[1:] / |mu|`` (3.21, 3.28), ``out = J sigma J^T``."""
    w, x, y, z = mu[0] / norm, mu[1] / norm, mu[2] / norm, mu[3] / norm
    jacobian = np.empty((3, 4))
    # rows 1..3 of Hminus([w, -x, -y, -z])
    jacobian[0, 0], jacobian[0, 1], jacobian[0, 2], jacobian[0, 3] = -x, w, -z, y
    jacobian[1, 0], jacobian[1, 1], jacobian[1, 2], jacobian[1, 3] = -y, z, w, -x
    jacobian[2, 0], jacobian[2, 1], jacobian[2, 2], jacobian[2, 3] = -z, -y, x, w
    for r in range(3):
        for c in range(4):
            jacobian[r, c] = 2.0 * jacobian[r, c] / norm
    js = np.empty((3, 4))
    for r in range(3):
        for c in range(4):
            acc = 0.0
            for m in range(4):
                acc += jacobian[r, m] * (sigma[m, c] if m >= c else sigma[c, m])
            js[r, c] = acc
    for r in range(3):
        for c in range(r + 1):
            acc = 0.0
            for m in range(4):
                acc += js[r, m] * jacobian[c, m]
            out[r, c] = acc
            out[c, r] = acc
