"""Tests of tpgmm_wbc.learning.attractor: DS-GMR attractors (4.7, 4.9) and spring–dampers (4.6, 4.8)."""

import numpy as np
import pytest

from tpgmm_wbc.errors import (
    DegenerateDataError,
    InputError,
    NonFiniteError,
    QuaternionError,
    ShapeError,
    SingularMatrixError,
)
from tpgmm_wbc.geometry import quaternion as Q
from tpgmm_wbc.learning import attractor as A

DURATION = 8.0  # s, as the thesis's demonstrations


def demonstration(rate_hz, duration=DURATION):
    """A smooth synthetic end-effector pose: positions over ~30 cm, orientations over ~106 deg.

    Speeds up to 0.37 m/s and 1.9 rad/s; the rotation axis keeps changing.
    """
    dt = 1.0 / rate_hz
    t = np.arange(round(duration * rate_hz) + 1) * dt
    x = np.stack(
        [
            0.4 + 0.15 * np.sin(2 * np.pi * 0.25 * t),
            -0.1 + 0.1 * np.cos(2 * np.pi * 0.4 * t + 0.3),
            0.9 + 0.08 * np.sin(2 * np.pi * 0.3 * t) ** 2,
        ],
        axis=1,
    )
    n = np.stack(
        [0.5 * np.sin(2 * np.pi * 0.2 * t), 0.3 * np.sin(2 * np.pi * 0.35 * t + 1), 0.4 * np.cos(2 * np.pi * 0.15 * t)],
        axis=1,
    )
    e = Q.multiply(Q.exp(n), Q.normalize([0.9, 0.1, -0.3, 0.2]))
    return dt, x, e


def reproduce_position(x, dt, kp, kv):
    demo = A.position_attractor_from_demonstration(x, dt, kp, kv)
    positions, _ = A.rollout_position(demo.attractor, demo.value[0], demo.velocity[0], dt, kp, kv)
    return np.linalg.norm(positions - x, axis=1).max()


def reproduce_orientation(e, dt, ko, kw):
    demo = A.orientation_attractor_from_demonstration(e, dt, ko, kw)
    orientations, _ = A.rollout_orientation(demo.attractor, demo.value[0], demo.velocity[0], dt, ko, kw)
    return np.degrees(Q.angle_between(orientations, e)).max()


# --------------------------------------------------------------- reproduction
# Maximum errors measured at 200 Hz over 8 s: position 0.20 mm (left-arm gains) and
# 0.30 mm (right-arm gains, softer), orientation 0.063 deg. They are the error of
# semi-implicit Euler, first order in dt (100 Hz: 0.40 / 0.61 mm, 0.125 deg; 1 kHz:
# 0.040 / 0.061 mm, 0.0126 deg); the thresholds below leave a margin of 1.6-2.5 and the
# convergence test checks the order.


@pytest.mark.parametrize("kp, kv", [(A.LEFT_ARM_KP, A.LEFT_ARM_KV), (A.RIGHT_ARM_KP, A.RIGHT_ARM_KV)])
def test_position_attractor_reproduces_demonstration(kp, kv):
    dt, x, _ = demonstration(200)
    assert reproduce_position(x, dt, kp, kv) < 0.5e-3  # m


def test_orientation_attractor_reproduces_demonstration():
    dt, _, e = demonstration(200)
    assert reproduce_orientation(e, dt, A.ORIENTATION_KO, A.ORIENTATION_KW) < 0.15  # deg


def test_reproduction_error_is_first_order_integration_error():
    # Halving dt halves the error: it is the integrator's, not a modelling error.
    errors = {}
    for rate in (100, 200):
        dt, x, e = demonstration(rate)
        errors[rate] = (
            reproduce_position(x, dt, A.LEFT_ARM_KP, A.LEFT_ARM_KV),
            reproduce_orientation(e, dt, A.ORIENTATION_KO, A.ORIENTATION_KW),
        )
    for coarse, fine in zip(errors[100], errors[200]):
        assert 1.8 < coarse / fine < 2.2


def test_reproduction_with_full_gain_matrices():
    rng = np.random.default_rng(3)
    rotation = Q.to_matrix(Q.normalize(rng.normal(size=4)))
    stiffness = rotation @ np.diag([200.0, 300.0, 450.0]) @ rotation.T
    damping = rotation @ np.diag([30.0, 35.0, 42.0]) @ rotation.T
    dt, x, e = demonstration(200)
    assert reproduce_position(x, dt, stiffness, damping) < 0.5e-3
    assert reproduce_orientation(e, dt, stiffness, damping) < 0.15


def test_attractor_is_consistent_with_spring_damper():
    # (4.7) and (4.9) invert (4.6) and (4.8) exactly, pointwise, for any state.
    rng = np.random.default_rng(4)
    x, v, a = rng.normal(size=(3, 1000, 3))
    K = np.array([[300.0, 20, 0], [20, 250, 10], [0, 10, 400]])
    D = np.array([[35.0, 1, 0], [0, 30, 2], [0, 0, 40]])
    x_hat = A.position_attractor(x, v, a, K, D)
    np.testing.assert_allclose(A.position_acceleration(x, v, x_hat, K, D), a, atol=1e-10)
    e = Q.normalize(rng.normal(size=(1000, 4)))
    e_hat = A.orientation_attractor(e, v, a, K, D)
    np.testing.assert_allclose(A.orientation_acceleration(e, v, e_hat, K, D), a, atol=1e-10)
    # The spring pulls along the shortest rotation: the sign of the attractor is irrelevant.
    np.testing.assert_allclose(A.orientation_acceleration(e, v, -e_hat, K, D), a, atol=1e-10)


def test_demonstration_at_rest_gives_attractor_equal_to_it():
    # Zero velocity everywhere: exp of zero vectors, no NaN, the attractor is the pose.
    e = np.tile(Q.normalize([0.2, 0.5, -0.1, 0.8]), (100, 1))
    x = np.tile([0.3, 0.2, 1.0], (100, 1))
    orientation = A.orientation_attractor_from_demonstration(e, 0.01, A.ORIENTATION_KO, A.ORIENTATION_KW)
    position = A.position_attractor_from_demonstration(x, 0.01, A.LEFT_ARM_KP, A.LEFT_ARM_KV)
    np.testing.assert_allclose(orientation.attractor, e, atol=1e-14)
    np.testing.assert_allclose(position.attractor, x, atol=1e-14)


# ---------------------------------------------------------------- derivatives


def test_smooth_derivatives_of_a_sinusoid():
    dt = 0.005
    t = np.arange(1601) * dt
    x = np.stack([np.sin(2.0 * t), np.cos(3.0 * t)], axis=1)
    for window in (None, 0.05):
        smooth, v, a = A.smooth_derivatives(x, dt, window=window)
        np.testing.assert_allclose(smooth, x, atol=1e-6)
        np.testing.assert_allclose(v, np.stack([2 * np.cos(2 * t), -3 * np.sin(3 * t)], 1), atol=2e-3)
        exact = np.stack([-4 * np.sin(2 * t), -9 * np.cos(3 * t)], 1)
        np.testing.assert_allclose(a[10:-10], exact[10:-10], atol=5e-4)
        np.testing.assert_allclose(a, exact, atol=0.05)  # Savitzky-Golay edge fits: ~0.2 % of the peak


def test_angular_velocity_is_exact_for_constant_rate():
    omega = np.array([0.4, -1.1, 0.7])
    dt = 0.01
    e = Q.multiply(Q.exp(0.5 * np.arange(300)[:, None] * dt * omega), Q.normalize([1.0, 2, 3, 4]))
    _, w, wd = A.angular_derivatives(e, dt, window=None)
    np.testing.assert_allclose(w, np.broadcast_to(omega, w.shape), atol=1e-10)
    np.testing.assert_allclose(wd, 0.0, atol=1e-8)


def test_angular_velocity_about_a_fixed_axis():
    dt = 0.005
    t = np.arange(801) * dt
    axis = np.array([2.0, -1.0, 2.0]) / 3.0
    e = Q.exp(0.5 * np.sin(t)[:, None] * axis)  # rotation angle sin(t) about a fixed axis
    for window in (None, 0.05):
        _, w, wd = A.angular_derivatives(e, dt, window=window)
        np.testing.assert_allclose(w, np.cos(t)[:, None] * axis, atol=1e-5)
        np.testing.assert_allclose(wd[10:-10], -np.sin(t[10:-10])[:, None] * axis, atol=5e-5)
        # Within half a smoothing window of the ends, the Savitzky-Golay edge fit costs accuracy.
        np.testing.assert_allclose(wd, -np.sin(t)[:, None] * axis, atol=1e-3)


def test_smoothing_reduces_noise_in_the_attractor():
    dt, x, _ = demonstration(200, duration=4.0)
    noisy = x + np.random.default_rng(5).normal(scale=1e-4, size=x.shape)  # 0.1 mm
    clean = A.position_attractor_from_demonstration(x, dt, A.LEFT_ARM_KP, A.LEFT_ARM_KV).attractor
    raw = A.position_attractor_from_demonstration(noisy, dt, A.LEFT_ARM_KP, A.LEFT_ARM_KV, window=None).attractor
    smoothed = A.position_attractor_from_demonstration(noisy, dt, A.LEFT_ARM_KP, A.LEFT_ARM_KV, window=0.1).attractor
    assert np.abs(smoothed - clean).std() < 0.5 * np.abs(raw - clean).std()


# -------------------------------------------------------------- spring–dampers


def test_classes_step_like_the_pure_functions():
    rng = np.random.default_rng(6)
    targets = rng.normal(size=(50, 3)) * 0.1
    e_targets = Q.normalize(rng.normal(size=(50, 4)))
    p = A.PositionSpringDamper(A.RIGHT_ARM_KP, A.RIGHT_ARM_KV, [0.1, 0.2, 0.3])
    o = A.OrientationSpringDamper(A.ORIENTATION_KO, A.ORIENTATION_KW, Q.IDENTITY)
    x, v, e, w = np.array([0.1, 0.2, 0.3]), np.zeros(3), np.array(Q.IDENTITY), np.zeros(3)
    for target, e_target in zip(targets, e_targets):
        np.testing.assert_allclose(p.acceleration(target), A.position_acceleration(x, v, target, 250, 35), atol=1e-12)
        x, v = A.position_step(x, v, target, 0.002, A.RIGHT_ARM_KP, A.RIGHT_ARM_KV)
        e, w = A.orientation_step(e, w, e_target, 0.002, A.ORIENTATION_KO, A.ORIENTATION_KW)
        np.testing.assert_allclose(p.step(target, 0.002), (x, v), atol=1e-12)
        np.testing.assert_allclose(o.step(e_target, 0.002)[0], e, atol=1e-12)
        np.testing.assert_allclose(o.angular_velocity, w, atol=1e-12)


def test_spring_dampers_settle_on_a_fixed_attractor():
    p = A.PositionSpringDamper(A.LEFT_ARM_KP, A.LEFT_ARM_KV, [0.0, 0.0, 0.0])
    target_e = Q.exp([0.4, -0.6, 0.3])  # a 1.6 rad rotation away
    o = A.OrientationSpringDamper(A.ORIENTATION_KO, A.ORIENTATION_KW, Q.IDENTITY)
    for _ in range(1000):  # 2 s at 500 Hz, ~6 time constants
        p.step([0.1, -0.2, 0.3], 0.002)
        o.step(-target_e, 0.002)  # either sign of the attractor
    np.testing.assert_allclose(p.position, [0.1, -0.2, 0.3], atol=1e-5)
    assert Q.angle_between(o.orientation, target_e) < 1e-4


def test_rollout_ignores_the_sign_of_the_attractor():
    dt, _, e = demonstration(100, duration=2.0)
    demo = A.orientation_attractor_from_demonstration(e, dt, A.ORIENTATION_KO, A.ORIENTATION_KW)
    flipped = demo.attractor * np.where(np.arange(len(e)) % 3 == 0, -1.0, 1.0)[:, None]
    args = (demo.value[0], demo.velocity[0], dt, A.ORIENTATION_KO, A.ORIENTATION_KW)
    np.testing.assert_allclose(
        A.rollout_orientation(flipped, *args)[0], A.rollout_orientation(demo.attractor, *args)[0], atol=1e-12
    )


def test_check_stable():
    assert A.check_stable(A.LEFT_ARM_KP, A.LEFT_ARM_KV, 0.01) <= 1.0
    with pytest.raises(InputError, match="^dt:"):
        A.check_stable(A.LEFT_ARM_KP, A.LEFT_ARM_KV, 0.1)
    with pytest.raises(InputError, match="^dt:"):
        A.rollout_position(np.zeros((5, 3)), np.zeros(3), np.zeros(3), 0.1, A.LEFT_ARM_KP, A.LEFT_ARM_KV)
    with pytest.raises(InputError, match="^dt:"):
        A.PositionSpringDamper(A.LEFT_ARM_KP, A.LEFT_ARM_KV, np.zeros(3)).step(np.zeros(3), 0.1)


# ------------------------------------------------------------------ bad input


def flipped_demo(index=37):
    _, _, e = demonstration(100, duration=1.0)
    e = e.copy()
    e[index:] *= -1
    return e


def test_sign_flipped_demonstration_is_rejected_with_its_index():
    for call in (
        lambda e: A.orientation_attractor_from_demonstration(e, 0.01, 250, 35),
        lambda e: A.angular_derivatives(e, 0.01),
    ):
        with pytest.raises(QuaternionError) as info:
            call(flipped_demo(37))
        assert info.value.name == "e"
        assert "index 37" in str(info.value) and "make_continuous" in str(info.value)
    # The suggested fix works.
    A.orientation_attractor_from_demonstration(Q.make_continuous(flipped_demo(37)), 0.01, 250, 35)


@pytest.mark.parametrize(
    "call, error, name",
    [
        (lambda: A.position_attractor_from_demonstration(np.full((50, 3), np.nan), 0.01, 250, 35), NonFiniteError, "x"),
        (
            lambda: A.position_attractor_from_demonstration(
                np.pad(np.zeros((49, 3)), ((0, 1), (0, 0)), constant_values=np.inf), 0.01, 250, 35
            ),
            NonFiniteError,
            "x",
        ),
        (lambda: A.position_attractor_from_demonstration(np.zeros((50, 4)), 0.01, 250, 35), ShapeError, "x"),
        (lambda: A.position_attractor_from_demonstration(np.zeros(50), 0.01, 250, 35), ShapeError, "x"),
        (lambda: A.position_attractor_from_demonstration(np.zeros((4, 3)), 0.01, 250, 35), DegenerateDataError, "x"),
        (
            lambda: A.position_attractor_from_demonstration(np.zeros((3, 3)), 0.01, 250, 35, window=None),
            DegenerateDataError,
            "x",
        ),
        (lambda: A.position_attractor_from_demonstration(np.zeros((50, 3)), 0.0, 250, 35), InputError, "dt"),
        (lambda: A.position_attractor_from_demonstration(np.zeros((50, 3)), 0.01, -250, 35), InputError, "stiffness"),
        (
            lambda: A.position_attractor_from_demonstration(np.zeros((50, 3)), 0.01, np.zeros((3, 3)), 35),
            SingularMatrixError,
            "stiffness",
        ),
        (
            lambda: A.position_attractor_from_demonstration(np.zeros((50, 3)), 0.01, 250, np.eye(2)),
            ShapeError,
            "damping",
        ),
        (lambda: A.position_attractor_from_demonstration(np.zeros((50, 3)), 0.01, 250, -1.0), InputError, "damping"),
        (
            lambda: A.position_attractor_from_demonstration(np.zeros((50, 3)), 0.01, 250, np.nan),
            NonFiniteError,
            "damping",
        ),
        (lambda: A.smooth_derivatives(np.zeros((50, 3)), 0.01, polyorder=0), InputError, "polyorder"),
        (
            lambda: A.orientation_attractor_from_demonstration(np.tile([1.0, 0, 0, 0.1], (50, 1)), 0.01, 250, 35),
            QuaternionError,
            "e",
        ),
        (
            lambda: A.orientation_attractor_from_demonstration(np.tile([1.0, 0, np.nan, 0], (50, 1)), 0.01, 250, 35),
            NonFiniteError,
            "e",
        ),
        (
            lambda: A.orientation_attractor_from_demonstration(np.tile([1.0, 0, 0], (50, 1)), 0.01, 250, 35),
            ShapeError,
            "e",
        ),
        (
            lambda: A.orientation_attractor_from_demonstration(np.tile([1.0, 0, 0, 0], (50, 2, 1)), 0.01, 250, 35),
            ShapeError,
            "e",
        ),
        (
            lambda: A.orientation_attractor(Q.IDENTITY, np.zeros(3), np.zeros(4), 250, 35),
            ShapeError,
            "angular_acceleration",
        ),
        (
            lambda: A.position_attractor(np.zeros((5, 3)), np.zeros((4, 3)), np.zeros(3), 250, 35),
            ShapeError,
            "x, velocity, acceleration",
        ),
        (lambda: A.rollout_position(np.zeros((5, 3)), np.zeros(3), np.zeros(2), 0.01, 250, 35), ShapeError, "v0"),
        (
            lambda: A.rollout_position(np.zeros((5, 3)), [np.inf, 0, 0], np.zeros(3), 0.01, 250, 35),
            NonFiniteError,
            "x0",
        ),
        (
            lambda: A.rollout_orientation(np.tile(Q.IDENTITY, (5, 1)), [1.0, 0, 0, 0.5], np.zeros(3), 0.01, 250, 35),
            QuaternionError,
            "e0",
        ),
        (
            lambda: A.rollout_orientation(np.tile([2.0, 0, 0, 0], (5, 1)), Q.IDENTITY, np.zeros(3), 0.01, 250, 35),
            QuaternionError,
            "attractor",
        ),
        (
            lambda: A.orientation_step(Q.IDENTITY, np.zeros(3), [0.0, 0, 0, 0], 0.01, 250, 35),
            QuaternionError,
            "attractor",
        ),
        (lambda: A.position_step(np.zeros(3), np.zeros(3), [0, np.nan, 0], 0.01, 250, 35), NonFiniteError, "attractor"),
        (lambda: A.OrientationSpringDamper(250, 35, [1.0, 1.0, 0, 0]), QuaternionError, "orientation"),
        (lambda: A.PositionSpringDamper(250, 35, np.zeros(4)), ShapeError, "position"),
    ],
)
def test_bad_input_raises_typed_error_naming_it(call, error, name):
    with pytest.raises(error) as info:
        call()
    assert info.value.name == name
