"""Compiled per-tick steps of the hands' spring–dampers (4.6) and (4.8).

The same semi-implicit Euler steps as :func:`tpgmm_wbc.learning.attractor.position_step` and
:func:`~tpgmm_wbc.learning.attractor.orientation_step` (their numpy code is the reference;
tests/learning/test_spring_damper_kernels.py holds the two equal to 1e-15), for one state
of float64 arrays already checked: a skill steps two of each every control tick, where
numpy's per-call cost (about 20 numpy calls per orientation step) exceeded the arithmetic.

Quaternions ``[w, x, y, z]``, Hamilton product, base-frame angular velocities (rad/s), as
:mod:`tpgmm_wbc.geometry.quaternion_kernels`, whose small-angle branches are reproduced.
"""

from __future__ import annotations

import math

import numpy as np

from ..compiled import kernel

# As quaternion_kernels._SMALL: the Taylor branches of log and exp below this norm.
_SMALL = 1e-4


@kernel
def _mul(a0, a1, a2, a3, b0, b1, b2, b3):
    """Hamilton product (3.18) of two quaternions given by their components."""
    return (
        a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
        a1 * b0 + a0 * b1 - a3 * b2 + a2 * b3,
        a2 * b0 + a3 * b1 + a0 * b2 - a1 * b3,
        a3 * b0 - a2 * b1 + a1 * b2 + a0 * b3,
    )


@kernel
def _log_scale(v, s):
    """The factor ``|log e| / |u|`` of the logarithmic map (3.30) for ``e = [v, u]``, ``s = |u|``."""
    angle = math.atan2(s, v)
    if s >= _SMALL:
        return angle / s
    if v > 0.0:  # arctan(s/v)/s as a series, exact below _SMALL
        r2 = (s / v) ** 2
        return (1.0 - r2 / 3.0 + r2 * r2 / 5.0) / v
    return angle / s if s > 0.0 else 0.0  # a rotation by nearly 2 pi


@kernel
def _sinc(r):
    """``sin(r) / r`` of the exponential map (3.31), with its series below _SMALL."""
    if r < _SMALL:
        r2 = r * r
        return 1.0 - r2 / 6.0 + r2 * r2 / 120.0
    return math.sin(r) / r


@kernel
def position_step(x, v, target, dt, Kp, Kv, x_out, v_out):
    """One step of (4.6): ``v' = v + dt (Kp (x_hat - x) - Kv v)``, ``x' = x + dt v'``.

    ``x``, ``v``, ``target`` ``(3,)`` (m, m/s, m); ``Kp``, ``Kv`` ``(3, 3)``; writes ``x_out``,
    ``v_out`` ``(3,)`` (they may be ``x`` and ``v``)."""
    acc = np.empty(3)
    for i in range(3):
        a = 0.0
        for j in range(3):
            a += (target[j] - x[j]) * Kp[i, j]
        for j in range(3):
            a -= v[j] * Kv[i, j]
        acc[i] = a
    for i in range(3):
        v_out[i] = v[i] + dt * acc[i]
        x_out[i] = x[i] + dt * v_out[i]


@kernel
def orientation_step(e, w, target, dt, Ko, Kw, e_out, w_out):
    """One step of (4.8) on S^3: ``w' = w + dt (Ko 2 log(e_hat conj(e)) - Kw w)`` with the error
    quaternion's scalar part made non-negative, then ``e' = exp(dt/2 w') e`` renormalised (3.32).

    ``e``, ``target`` unit ``(4,)``; ``w`` ``(3,)`` rad/s; ``Ko``, ``Kw`` ``(3, 3)``; writes
    ``e_out`` ``(4,)``, ``w_out`` ``(3,)`` (they may be ``e`` and ``w``)."""
    q0, q1, q2, q3 = _mul(target[0], target[1], target[2], target[3], e[0], -e[1], -e[2], -e[3])
    if q0 < 0.0:
        q0, q1, q2, q3 = -q0, -q1, -q2, -q3
    scale = 2.0 * _log_scale(q0, math.sqrt(q1 * q1 + q2 * q2 + q3 * q3))
    r = (scale * q1, scale * q2, scale * q3)
    w_new = np.empty(3)
    for i in range(3):
        a = Ko[i, 0] * r[0] + Ko[i, 1] * r[1] + Ko[i, 2] * r[2]
        a -= w[0] * Kw[i, 0] + w[1] * Kw[i, 1] + w[2] * Kw[i, 2]
        w_new[i] = w[i] + dt * a
    h = 0.5 * dt
    n1, n2, n3 = h * w_new[0], h * w_new[1], h * w_new[2]
    norm = math.sqrt(n1 * n1 + n2 * n2 + n3 * n3)
    sinc = _sinc(norm)
    p0, p1, p2, p3 = _mul(math.cos(norm), sinc * n1, sinc * n2, sinc * n3, e[0], e[1], e[2], e[3])
    length = math.sqrt(p0 * p0 + p1 * p1 + p2 * p2 + p3 * p3)
    e_out[0], e_out[1], e_out[2], e_out[3] = p0 / length, p1 / length, p2 / length, p3 / length
    for i in range(3):
        w_out[i] = w_new[i]
