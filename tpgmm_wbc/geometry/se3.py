"""SE(3) and SO(3) helpers for the pose tasks (pure functions on ``[w, x, y, z, px, py, pz]``).

Conventions are mink's (its ``SE3`` class; Solà et al., "A micro Lie theory"): a pose is
stored as ``wxyz_xyz`` (7,), tangent vectors are ``[linear (3); angular (3)]``, ``log`` is the
SE(3) logarithm and ``jlog(T)`` the inverse right Jacobian ``Jr^-1(log T)``, so that
``log(T exp(xi)) ~ log(T) + jlog(T) xi`` for a small body twist ``xi``.

The closed forms are mink's, those of its compiled helpers: the same scalar coefficients,
series thresholds and branches, and for ``inverse_multiply``, ``inverse``, ``adjoint`` and
``pose_from_matrix`` the same operations in the same order. They are written on Python
floats, since a call handles one pose and numpy's per-call overhead would dominate. The
controller's pose errors and Jacobians are therefore mink's, to 1e-15 (the mink-equivalence
test compares them). Near ``theta = 0`` these are mink's conventions rather than the exact
maps: ``log`` has no rotation below ``|vec(q)| < 1e-10`` and ``jlog`` is the identity below
``theta^2 < 1e-10`` (it drops the translation coupling ``-rho^ / 2`` there).

Per call this costs a few microseconds (``benchmarks/bench_se3.py``): about 2.5 us for
``inverse_multiply`` and 7-8 us for ``log_jlog``, against 10-100 us with mink's pure-Python
``SE3``. Pinocchio's public ``Jlog6`` is faster but is not mink's: it differs by up to ~1e-5
for rotations of 1e-5..1e-3 rad (mink's series and Pinocchio's differ there), which
changed the sweeping scenario's metrics by up to 1e-8 (relative).

The controller's compiled tick uses :mod:`tpgmm_wbc.geometry.se3_kernels`, the same
operations in numba (the error bit for bit, jlog to rounding; tests/geometry/test_se3.py);
these functions stay the reference and serve every other caller.

Functions: ``pose_from_matrix(R, p)``, ``inverse_multiply(a, b) = a^-1 b``, ``log(T)`` (6,),
``jlog(T)`` (6, 6), ``log_jlog(T)`` (both, sharing the work), ``adjoint(T)`` (6, 6),
``inverse(T)``, ``pose_vector(p, e)``. Inputs are not validated (per-tick code): float arrays
of the documented shapes, unit quaternions.
"""

from __future__ import annotations

from math import atan2, cos, sin, sqrt

import numpy as np

__all__ = ["adjoint", "inverse", "inverse_multiply", "jlog", "log", "log_jlog", "pose_from_matrix", "pose_vector"]

# mink's threshold: no rotation below |vec(q)| < _EPS; series / identity below theta^2 < _EPS.
_EPS = 1e-10
_EYE6 = np.eye(6)


def _rotate(w: float, x: float, y: float, z: float, vx: float, vy: float, vz: float) -> tuple[float, float, float]:
    """``q v q^-1`` for a unit ``q = [w, x, y, z]``: ``v + w t + u x t`` with ``t = 2 u x v``."""
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return vx + w * tx + (y * tz - z * ty), vy + w * ty + (z * tx - x * tz), vz + w * tz + (x * ty - y * tx)


def pose_from_matrix(rotation: np.ndarray, position: np.ndarray) -> np.ndarray:
    """``wxyz_xyz`` (7,) of a rotation (3, 3) and a position (3,) m (Shepperd's method, normalised)."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rotation.ravel().tolist()
    trace = r00 + r11 + r22
    if trace > 0.0:
        s = sqrt(trace + 1.0) * 2.0
        w, x, y, z = 0.25 * s, (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s
    elif r00 > r11 and r00 > r22:
        s = sqrt(1.0 + r00 - r11 - r22) * 2.0
        w, x, y, z = (r21 - r12) / s, 0.25 * s, (r01 + r10) / s, (r02 + r20) / s
    elif r11 > r22:
        s = sqrt(1.0 + r11 - r00 - r22) * 2.0
        w, x, y, z = (r02 - r20) / s, (r01 + r10) / s, 0.25 * s, (r12 + r21) / s
    else:
        s = sqrt(1.0 + r22 - r00 - r11) * 2.0
        w, x, y, z = (r10 - r01) / s, (r02 + r20) / s, (r12 + r21) / s, 0.25 * s
    norm = sqrt(w * w + x * x + y * y + z * z)
    if norm > 0.0:
        inv = 1.0 / norm
        w, x, y, z = w * inv, x * inv, y * inv, z * inv
    px, py, pz = position.tolist()
    return np.array((w, x, y, z, px, py, pz))


def inverse_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a^-1 b`` (7,) of two poses ``wxyz_xyz``."""
    aw, ax, ay, az, apx, apy, apz = a.tolist()
    bw, bx, by, bz, bpx, bpy, bpz = b.tolist()
    ax, ay, az = -ax, -ay, -az  # a^-1 = (conj(q_a), -conj(q_a) p_a)
    ix, iy, iz = _rotate(aw, ax, ay, az, -apx, -apy, -apz)
    rx, ry, rz = _rotate(aw, ax, ay, az, bpx, bpy, bpz)
    return np.array(
        (
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            rx + ix,
            ry + iy,
            rz + iz,
        )
    )


def inverse(pose: np.ndarray) -> np.ndarray:
    """Inverse pose ``wxyz_xyz``."""
    w, x, y, z, px, py, pz = pose.tolist()
    ix, iy, iz = _rotate(w, -x, -y, -z, -px, -py, -pz)
    return np.array((w, -x, -y, -z, ix, iy, iz))


def _log_parts(pose: np.ndarray) -> tuple[float, float, float, float, float, float]:
    """``[rho; omega]`` of the SE(3) log, as floats."""
    w, x, y, z, px, py, pz = pose.tolist()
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
    return px - 0.5 * cx + c * dx, py - 0.5 * cy + c * dy, pz - 0.5 * cz + c * dz, ox, oy, oz


def log(pose: np.ndarray) -> np.ndarray:
    """SE(3) logarithm (6,) ``[linear; angular]`` of a pose ``wxyz_xyz`` (the shortest rotation: sign-free)."""
    return np.array(_log_parts(pose))


def jlog(pose: np.ndarray) -> np.ndarray:
    """Inverse right Jacobian (6, 6) of the SE(3) logarithm at ``pose``: ``Jl^-1(-log T)`` (Solà's eq. 179b)."""
    return _jlog(*_log_parts(pose))


def log_jlog(pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(log(pose), jlog(pose))``, sharing the work (what a pose task needs every tick)."""
    parts = _log_parts(pose)
    return np.array(parts), _jlog(*parts)


def _jlog(rx: float, ry: float, rz: float, ox: float, oy: float, oz: float) -> np.ndarray:
    inner = ox * ox + oy * oy + oz * oz
    if inner < _EPS:
        return _EYE6.copy()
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
    # Q(-rho, -omega) (Solà's eq. 180) through a^ b^ = b a^T - (a.b) I, with s = omega.rho and
    # m = omega x rho:  Q = -1/2 rho^ + B (rho omega^T + omega rho^T) + C (m omega^T - omega m^T)
    #   + (B + C) s omega^ - 2 s D omega omega^T + (2 s D |omega|^2 - 2 s B) I
    t4 = t2 * t2
    B = (theta - st) / (t2 * theta)
    C = (1.0 - 0.5 * t2 - ct) / t4
    D = (2.0 * theta - 3.0 * st + theta * ct) / (2.0 * t4 * theta)
    s = ox * rx + oy * ry + oz * rz
    mx, my, mz = oy * rz - oz * ry, oz * rx - ox * rz, ox * ry - oy * rx
    e = 2.0 * s * D
    d = e * inner - 2.0 * s * B
    k = (B + C) * s
    vx, vy, vz = k * ox - 0.5 * rx, k * oy - 0.5 * ry, k * oz - 0.5 * rz  # Q's skew part: skew(v)
    sxy = B * (rx * oy + ox * ry) - e * ox * oy
    sxz = B * (rx * oz + ox * rz) - e * ox * oz
    syz = B * (ry * oz + oy * rz) - e * oy * oz
    axy, axz, ayz = C * (mx * oy - ox * my), C * (mx * oz - ox * mz), C * (my * oz - oy * mz)
    q00, q01, q02 = 2.0 * B * rx * ox - e * ox * ox + d, sxy + axy - vz, sxz + axz + vy
    q10, q11, q12 = sxy - axy + vz, 2.0 * B * ry * oy - e * oy * oy + d, syz + ayz - vx
    q20, q21, q22 = sxz - axz - vy, syz - ayz + vx, 2.0 * B * rz * oz - e * oz * oz + d
    # Z = -J (Q J), the upper-right block (mink's order of the products)
    p00, p01, p02 = (
        q00 * j00 + q01 * j10 + q02 * j20,
        q00 * j01 + q01 * j11 + q02 * j21,
        q00 * j02 + q01 * j12 + q02 * j22,
    )
    p10, p11, p12 = (
        q10 * j00 + q11 * j10 + q12 * j20,
        q10 * j01 + q11 * j11 + q12 * j21,
        q10 * j02 + q11 * j12 + q12 * j22,
    )
    p20, p21, p22 = (
        q20 * j00 + q21 * j10 + q22 * j20,
        q20 * j01 + q21 * j11 + q22 * j21,
        q20 * j02 + q21 * j12 + q22 * j22,
    )
    z00, z01, z02 = (
        -(j00 * p00 + j01 * p10 + j02 * p20),
        -(j00 * p01 + j01 * p11 + j02 * p21),
        -(j00 * p02 + j01 * p12 + j02 * p22),
    )
    z10, z11, z12 = (
        -(j10 * p00 + j11 * p10 + j12 * p20),
        -(j10 * p01 + j11 * p11 + j12 * p21),
        -(j10 * p02 + j11 * p12 + j12 * p22),
    )
    z20, z21, z22 = (
        -(j20 * p00 + j21 * p10 + j22 * p20),
        -(j20 * p01 + j21 * p11 + j22 * p21),
        -(j20 * p02 + j21 * p12 + j22 * p22),
    )
    return np.array(
        (
            j00,
            j01,
            j02,
            z00,
            z01,
            z02,
            j10,
            j11,
            j12,
            z10,
            z11,
            z12,
            j20,
            j21,
            j22,
            z20,
            z21,
            z22,
            0.0,
            0.0,
            0.0,
            j00,
            j01,
            j02,
            0.0,
            0.0,
            0.0,
            j10,
            j11,
            j12,
            0.0,
            0.0,
            0.0,
            j20,
            j21,
            j22,
        )
    ).reshape(6, 6)


def adjoint(pose: np.ndarray) -> np.ndarray:
    """Adjoint (6, 6) of a pose, acting on ``[linear; angular]`` twists: ``[[R, p^ R], [0, R]]``."""
    w, x, y, z, px, py, pz = pose.tolist()
    xx, yy, zz, xy, xz, yz, wx, wy, wz = x * x, y * y, z * z, x * y, x * z, y * z, w * x, w * y, w * z
    r00, r01, r02 = 1.0 - 2.0 * (yy + zz), 2.0 * (xy - wz), 2.0 * (xz + wy)
    r10, r11, r12 = 2.0 * (xy + wz), 1.0 - 2.0 * (xx + zz), 2.0 * (yz - wx)
    r20, r21, r22 = 2.0 * (xz - wy), 2.0 * (yz + wx), 1.0 - 2.0 * (xx + yy)
    return np.array(
        (
            r00,
            r01,
            r02,
            py * r20 - pz * r10,
            py * r21 - pz * r11,
            py * r22 - pz * r12,
            r10,
            r11,
            r12,
            pz * r00 - px * r20,
            pz * r01 - px * r21,
            pz * r02 - px * r22,
            r20,
            r21,
            r22,
            px * r10 - py * r00,
            px * r11 - py * r01,
            px * r12 - py * r02,
            0.0,
            0.0,
            0.0,
            r00,
            r01,
            r02,
            0.0,
            0.0,
            0.0,
            r10,
            r11,
            r12,
            0.0,
            0.0,
            0.0,
            r20,
            r21,
            r22,
        )
    ).reshape(6, 6)


def pose_vector(position: np.ndarray, quaternion: np.ndarray) -> np.ndarray:
    """``wxyz_xyz`` (7,) from a position (3,) and a unit quaternion ``[w, x, y, z]`` (4,)."""
    out = np.empty(7)
    out[:4] = quaternion
    out[4:] = position
    return out
