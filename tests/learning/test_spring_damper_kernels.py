"""The compiled spring–damper steps equal the numpy reference (attractor._position_step,
attractor._orientation_step), on random states and on the small-angle branches of the
quaternion log and exp."""

import numpy as np
import pytest

from tpgmm_wbc.geometry import quaternion as Q
from tpgmm_wbc.learning import attractor as A
from tpgmm_wbc.learning import spring_damper_kernels as kernels

RNG = np.random.default_rng(7)


def _gain(rng) -> np.ndarray:
    a = rng.normal(size=(3, 3))
    return a @ a.T + 3.0 * np.eye(3)


@pytest.mark.parametrize("seed", range(20))
def test_position_step_equals_the_reference(seed):
    rng = np.random.default_rng(seed)
    x, v, target = rng.normal(size=(3, 3))
    Kp, Kv, dt = _gain(rng), _gain(rng), rng.uniform(1e-4, 1e-2)
    ref_x, ref_v = A._position_step(x, v, target, dt, Kp, Kv)
    out_x, out_v = np.empty(3), np.empty(3)
    kernels.position_step(x, v, target, dt, Kp, Kv, out_x, out_v)
    np.testing.assert_allclose(out_x, ref_x, rtol=0, atol=1e-15)
    np.testing.assert_allclose(out_v, ref_v, rtol=0, atol=1e-14)


# Errors (target against state) of ordinary size, tiny (log's series branch), zero, and a
# target nearly opposite in sign (the error's scalar part negative before the flip).
@pytest.mark.parametrize("error_angle", [1.0, 0.3, 1e-5, 1e-9, 0.0, -1.0])
@pytest.mark.parametrize("speed", [0.0, 1e-6, 2.0])
def test_orientation_step_equals_the_reference(error_angle, speed):
    rng = RNG
    e = Q.normalize(rng.normal(size=4))
    axis = rng.normal(size=3)
    delta = Q.exp(0.5 * abs(error_angle) * axis / np.linalg.norm(axis))
    target = Q.multiply(delta, e) * (-1.0 if error_angle < 0 else 1.0)
    w = speed * rng.normal(size=3)
    Ko, Kw, dt = _gain(rng), _gain(rng), 2e-3
    ref_e, ref_w = A._orientation_step(e, w, target, dt, Ko, Kw)
    out_e, out_w = np.empty(4), np.empty(3)
    kernels.orientation_step(e, w, target, dt, Ko, Kw, out_e, out_w)
    np.testing.assert_allclose(out_w, ref_w, rtol=0, atol=1e-13)
    np.testing.assert_allclose(out_e, ref_e, rtol=0, atol=1e-15)
    assert abs(np.linalg.norm(out_e) - 1.0) < 1e-15


def test_the_classes_advance_through_the_kernels_like_the_reference():
    """Five hundred ticks of both spring–dampers: the compiled per-tick path stays on the
    numpy rollout (no drift from a wrong branch or a state written in place)."""
    rng = np.random.default_rng(3)
    Kp, Kv = A.LEFT_ARM_KP * np.eye(3), A.LEFT_ARM_KV * np.eye(3)
    targets = np.cumsum(rng.normal(0, 1e-3, (500, 3)), axis=0)
    position = A.PositionSpringDamper(Kp, Kv, np.zeros(3))
    x, v = np.zeros(3), np.zeros(3)
    for target in targets:
        got_x, got_v = position.advance(target, 2e-3)
        x, v = A._position_step(x, v, target, 2e-3, Kp, Kv)
        np.testing.assert_allclose(got_x, x, rtol=0, atol=1e-14)
        np.testing.assert_allclose(got_v, v, rtol=0, atol=1e-13)
    quats = Q.exp(np.cumsum(rng.normal(0, 2e-3, (500, 3)), axis=0))
    orientation = A.OrientationSpringDamper(Kp, Kv, Q.IDENTITY)
    e, w = Q.IDENTITY.copy(), np.zeros(3)
    for target in quats:
        got_e, got_w = orientation.advance(target, 2e-3)
        e, w = A._orientation_step(e, w, target, 2e-3, Kp, Kv)
        np.testing.assert_allclose(got_e, e, rtol=0, atol=1e-14)
        np.testing.assert_allclose(got_w, w, rtol=0, atol=1e-12)
