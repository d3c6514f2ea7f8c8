"""Compiled (numba) SE(3) kernels for per-tick code: the relative pose, its log and jlog.

The same closed forms as :mod:`tpgmm_wbc.geometry.se3` (mink's: the same scalar
coefficients, thresholds, branches and order of operations), so that the pose error is the
reference's to the last bit and ``jlog`` to rounding. Conventions: a pose is ``wxyz_xyz``
(7,), tangent vectors ``[linear (3); angular (3)]``, ``jlog(T)`` the inverse right Jacobian
``Jr^-1(log T)`` with ``log(T exp(xi)) ~ log(T) + jlog(T) xi`` for a small body twist ``xi``.

Near ``theta = 0`` these keep mink's (and the reference module's) conventions: no rotation
below ``|vec(q)| < 1e-10`` and ``jlog`` the identity below ``theta^2 < 1e-10``. Pinocchio's
``Jlog6`` keeps a translation coupling there (docs/performance.md): it is not a substitute.

Inputs are not validated: float64 arrays of the documented shapes, unit quaternions. The
outputs are written into preallocated arrays (no allocation per tick).
"""

from __future__ import annotations

from math import atan2, cos, sin, sqrt

import numpy as np

from ..compiled import kernel

__all__ = ["inverse_multiply_into", "log_jlog_into"]

# mink's threshold: no rotation below |vec(q)| < _EPS; series / identity below theta^2 < _EPS.
_EPS = 1e-10


@kernel(inline="always")
def _rotate(w, x, y, z, vx, vy, vz):
    """``q v q^-1`` for a unit ``q = [w, x, y, z]``: ``v + w t + u x t`` with ``t = 2 u x v``."""
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return vx + w * tx + (y * tz - z * ty), vy + w * ty + (z * tx - x * tz), vz + w * tz + (x * ty - y * tx)


@kernel
def inverse_multiply_into(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """``out = a^-1 b`` (7,) of two poses ``wxyz_xyz`` (7,) (``se3.inverse_multiply``'s operations)."""
    aw, ax, ay, az, apx, apy, apz = a[0], -a[1], -a[2], -a[3], a[4], a[5], a[6]
    bw, bx, by, bz, bpx, bpy, bpz = b[0], b[1], b[2], b[3], b[4], b[5], b[6]
    ix, iy, iz = _rotate(aw, ax, ay, az, -apx, -apy, -apz)
    rx, ry, rz = _rotate(aw, ax, ay, az, bpx, bpy, bpz)
    out[0] = aw * bw - ax * bx - ay * by - az * bz
    out[1] = aw * bx + ax * bw + ay * bz - az * by
    out[2] = aw * by - ax * bz + ay * bw + az * bx
    out[3] = aw * bz + ax * by - ay * bx + az * bw
    out[4] = rx + ix
    out[5] = ry + iy
    out[6] = rz + iz


@kernel
def log_jlog_into(pose: np.ndarray, error: np.ndarray, jlog: np.ndarray) -> None:
    """``error = log(pose)`` (6,) and ``jlog = jlog(pose)`` (6, 6) of a pose ``wxyz_xyz`` (7,).

    ``se3.log_jlog``'s operations: the shortest rotation (sign-free), ``rho = V^-1 p``, and
    ``jlog = [[J, -J Q J], [0, J]]`` with ``J = Jl^-1(-omega)`` and ``Q`` Solà's eq. 180.
    """
    w, x, y, z, px, py, pz = pose[0], pose[1], pose[2], pose[3], pose[4], pose[5], pose[6]
    if w < 0.0:  # the shortest rotation
        w, x, y, z = -w, -x, -y, -z
    n = sqrt(x * x + y * y + z * z)
    if n < _EPS:
        ox = oy = oz = 0.0
    else:
        inv = 1.0 / n
        angle = 2.0 * atan2(n, w)
        ox, oy, oz = angle * (x * inv), angle * (y * inv), angle * (z * inv)
    # rho = V^-1 p = p - 1/2 omega x p + c omega x (omega x p)
    theta = sqrt(ox * ox + oy * oy + oz * oz)
    t2 = theta * theta
    if t2 < _EPS:
        c = 1.0 / 12.0
    else:
        half = 0.5 * theta
        c = (1.0 - 0.5 * theta * cos(half) / sin(half)) / t2
    cx, cy, cz = oy * pz - oz * py, oz * px - ox * pz, ox * py - oy * px
    dx, dy, dz = oy * cz - oz * cy, oz * cx - ox * cz, ox * cy - oy * cx
    rx, ry, rz = px - 0.5 * cx + c * dx, py - 0.5 * cy + c * dy, pz - 0.5 * cz + c * dz
    error[0], error[1], error[2], error[3], error[4], error[5] = rx, ry, rz, ox, oy, oz

    inner = ox * ox + oy * oy + oz * oz
    if inner < _EPS:
        for i in range(6):
            for j in range(6):
                jlog[i, j] = 1.0 if i == j else 0.0
        return
    theta = sqrt(inner)
    t2 = theta * theta
    st, ct = sin(theta), cos(theta)
    # J = Jl^-1(-omega) = I + 1/2 omega^ + beta (omega omega^T - |omega|^2 I)
    beta = (1.0 / t2) * (1.0 - (theta * st / (2.0 * (1.0 - ct))))
    hx, hy, hz = 0.5 * ox, 0.5 * oy, 0.5 * oz
    bxy, bxz, byz = beta * (ox * oy), beta * (ox * oz), beta * (oy * oz)
    j00, j01, j02 = 1.0 + beta * (ox * ox - inner), bxy - hz, bxz + hy
    j10, j11, j12 = bxy + hz, 1.0 + beta * (oy * oy - inner), byz - hx
    j20, j21, j22 = bxz - hy, byz + hx, 1.0 + beta * (oz * oz - inner)
    # Q(-rho, -omega) (Solà's eq. 180), as in se3._jlog
    t4 = t2 * t2
    B = (theta - st) / (t2 * theta)
    C = (1.0 - 0.5 * t2 - ct) / t4
    D = (2.0 * theta - 3.0 * st + theta * ct) / (2.0 * t4 * theta)
    s = ox * rx + oy * ry + oz * rz
    mx, my, mz = oy * rz - oz * ry, oz * rx - ox * rz, ox * ry - oy * rx
    e = 2.0 * s * D
    d = e * inner - 2.0 * s * B
    k = (B + C) * s
    vx, vy, vz = k * ox - 0.5 * rx, k * oy - 0.5 * ry, k * oz - 0.5 * rz
    sxy = B * (rx * oy + ox * ry) - e * ox * oy
    sxz = B * (rx * oz + ox * rz) - e * ox * oz
    syz = B * (ry * oz + oy * rz) - e * oy * oz
    axy, axz, ayz = C * (mx * oy - ox * my), C * (mx * oz - ox * mz), C * (my * oz - oy * mz)
    q00, q01, q02 = 2.0 * B * rx * ox - e * ox * ox + d, sxy + axy - vz, sxz + axz + vy
    q10, q11, q12 = sxy - axy + vz, 2.0 * B * ry * oy - e * oy * oy + d, syz + ayz - vx
    q20, q21, q22 = sxz - axz - vy, syz - ayz + vx, 2.0 * B * rz * oz - e * oz * oz + d
    # Z = -J (Q J), the upper-right block (mink's order of the products)
    p00 = q00 * j00 + q01 * j10 + q02 * j20
    p01 = q00 * j01 + q01 * j11 + q02 * j21
    p02 = q00 * j02 + q01 * j12 + q02 * j22
    p10 = q10 * j00 + q11 * j10 + q12 * j20
    p11 = q10 * j01 + q11 * j11 + q12 * j21
    p12 = q10 * j02 + q11 * j12 + q12 * j22
    p20 = q20 * j00 + q21 * j10 + q22 * j20
    p21 = q20 * j01 + q21 * j11 + q22 * j21
    p22 = q20 * j02 + q21 * j12 + q22 * j22
    jlog[0, 3] = -(j00 * p00 + j01 * p10 + j02 * p20)
    jlog[0, 4] = -(j00 * p01 + j01 * p11 + j02 * p21)
    jlog[0, 5] = -(j00 * p02 + j01 * p12 + j02 * p22)
    jlog[1, 3] = -(j10 * p00 + j11 * p10 + j12 * p20)
    jlog[1, 4] = -(j10 * p01 + j11 * p11 + j12 * p21)
    jlog[1, 5] = -(j10 * p02 + j11 * p12 + j12 * p22)
    jlog[2, 3] = -(j20 * p00 + j21 * p10 + j22 * p20)
    jlog[2, 4] = -(j20 * p01 + j21 * p11 + j22 * p21)
    jlog[2, 5] = -(j20 * p02 + j21 * p12 + j22 * p22)
    jlog[0, 0], jlog[0, 1], jlog[0, 2] = j00, j01, j02
    jlog[1, 0], jlog[1, 1], jlog[1, 2] = j10, j11, j12
    jlog[2, 0], jlog[2, 1], jlog[2, 2] = j20, j21, j22
    jlog[3, 3], jlog[3, 4], jlog[3, 5] = j00, j01, j02
    jlog[4, 3], jlog[4, 4], jlog[4, 5] = j10, j11, j12
    jlog[5, 3], jlog[5, 4], jlog[5, 5] = j20, j21, j22
    for i in range(3, 6):
        for j in range(3):
            jlog[i, j] = 0.0
