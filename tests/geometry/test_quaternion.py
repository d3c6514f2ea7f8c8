"""Tests of tpgmm_wbc.geometry.quaternion: identities over many random samples, edge cases, bad input."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tpgmm_wbc.errors import InputError, NonFiniteError, QuaternionError, ShapeError
from tpgmm_wbc.geometry import quaternion as Q

N = 5000


@pytest.fixture
def rng():
    return np.random.default_rng(20240611)


def random_unit(rng, n=N):
    return Q.normalize(rng.normal(size=(n, 4)))


def reference_product(a, b):
    """(3.18) written with dot and cross products, independent of the implementation."""
    a0, av, b0, bv = a[..., :1], a[..., 1:], b[..., :1], b[..., 1:]
    return np.concatenate([a0 * b0 - np.sum(av * bv, -1, keepdims=True), a0 * bv + b0 * av + np.cross(av, bv)], -1)


# ------------------------------------------------------------------------ algebra


def test_product_equals_hamilton_operators(rng):
    a, b = rng.normal(size=(2, N, 4))  # not unit: the algebra does not need it
    ab = Q.multiply(a, b)
    np.testing.assert_allclose(ab, reference_product(a, b), atol=1e-12)
    np.testing.assert_allclose(ab, (Q.hplus(a) @ b[..., None])[..., 0], atol=1e-12)
    np.testing.assert_allclose(ab, (Q.hminus(b) @ a[..., None])[..., 0], atol=1e-12)


def test_hamilton_operators_commute(rng):
    a, b = rng.normal(size=(2, N, 4))
    Hp, Hm = Q.hplus(a), Q.hminus(b)
    np.testing.assert_allclose(Hp @ Hm, Hm @ Hp, atol=1e-12)


def test_hamilton_operators_match_written_matrices():
    a0, a1, a2, a3 = 1.0, 2.0, 3.0, 4.0
    expected_plus = [[a0, -a1, -a2, -a3], [a1, a0, -a3, a2], [a2, a3, a0, -a1], [a3, -a2, a1, a0]]
    expected_minus = [[a0, -a1, -a2, -a3], [a1, a0, a3, -a2], [a2, -a3, a0, a1], [a3, a2, -a1, a0]]
    np.testing.assert_array_equal(Q.hplus([a0, a1, a2, a3]), expected_plus)
    np.testing.assert_array_equal(Q.hminus([a0, a1, a2, a3]), expected_minus)


def test_product_broadcasts_and_is_associative(rng):
    a = rng.normal(size=(7, 1, 4))
    b = rng.normal(size=(5, 4))
    c = rng.normal(size=(4,))
    assert Q.multiply(a, b).shape == (7, 5, 4)
    np.testing.assert_allclose(Q.multiply(Q.multiply(a, b), c), Q.multiply(a, Q.multiply(b, c)), atol=1e-12)


def test_conjugate(rng):
    a, b = rng.normal(size=(2, N, 4))
    np.testing.assert_array_equal(Q.conjugate(Q.conjugate(a)), a)
    norm2 = np.sum(a * a, -1)
    np.testing.assert_allclose(Q.multiply(a, Q.conjugate(a)), np.stack([norm2, *np.zeros((3, N))], -1), atol=1e-12)
    np.testing.assert_allclose(Q.conjugate(Q.multiply(a, b)), Q.multiply(Q.conjugate(b), Q.conjugate(a)), atol=1e-12)


def test_vec_selector(rng):
    q = rng.normal(size=(N, 4))
    selector = np.hstack([np.zeros((3, 1)), np.eye(3)])
    np.testing.assert_array_equal(Q.vec(q), q[:, 1:])
    M = Q.hminus(q)
    np.testing.assert_array_equal(Q.vec(M, matrix=True), selector @ M)
    assert Q.vec(M, matrix=True).shape == (N, 3, 4)


# -------------------------------------------------------------------- log and exp


def test_log_exp_inverse_below_pi(rng):
    direction = Q.normalize(np.hstack([np.zeros((N, 1)), rng.normal(size=(N, 3))]))[:, 1:]
    n = direction * rng.uniform(0.0, 0.999 * np.pi, size=(N, 1))
    e = Q.exp(n)
    np.testing.assert_allclose(np.linalg.norm(e, axis=-1), 1.0, atol=1e-14)
    np.testing.assert_allclose(Q.log(e), n, atol=1e-10)


def test_exp_log_on_unit_quaternions(rng):
    e = random_unit(rng)  # both hemispheres
    np.testing.assert_allclose(Q.exp(Q.log(e)), e, atol=1e-12)
    # -1 is the identity rotation: log gives 0 (3.30), exp(0) = +1, equal up to sign.
    np.testing.assert_array_equal(Q.exp(Q.log([-1.0, 0, 0, 0])), Q.IDENTITY)


def test_log_is_half_rotation_vector(rng):
    rotvec = rng.normal(size=(N, 3))
    rotvec *= (rng.uniform(0, np.pi, N) / np.linalg.norm(rotvec, axis=-1))[:, None]
    e = Rotation.from_rotvec(rotvec).as_quat()[:, [3, 0, 1, 2]]  # scipy is [x, y, z, w]
    e = Q.nearest_sign(e, Q.IDENTITY)
    np.testing.assert_allclose(2 * Q.log(e), rotvec, atol=1e-10)


def test_log_exp_degenerate_inputs_are_finite():
    np.testing.assert_array_equal(Q.log(Q.IDENTITY), np.zeros(3))
    np.testing.assert_array_equal(Q.log([-1.0, 0.0, 0.0, 0.0]), np.zeros(3))
    np.testing.assert_array_equal(Q.exp(np.zeros(3)), Q.IDENTITY)
    for scale in [1e-300, 1e-20, 1e-9, 1e-5, 0.99999e-4, 1.00001e-4, 1e-3]:
        n = scale * np.array([0.3, -0.5, 0.8])
        e = Q.exp(n)
        assert np.isfinite(e).all()
        np.testing.assert_allclose(np.linalg.norm(e), 1.0, atol=1e-15)
        np.testing.assert_allclose(Q.log(e), n, rtol=1e-12, atol=1e-300)
    # A batch mixing exact zeros, tiny and large vectors takes both branches at once.
    batch = np.array([[0.0, 0, 0], [1e-12, 0, 0], [0, 2.0, 0], [0, 0, 3.1]])
    np.testing.assert_allclose(Q.log(Q.exp(batch)), batch, atol=1e-12)
    # Nearly -1: a rotation by nearly 2 pi; the log is finite, of norm ~pi.
    near = Q.normalize([-1.0, 1e-9, 0, 0])
    assert np.isfinite(Q.log(near)).all() and np.linalg.norm(Q.log(near)) == pytest.approx(np.pi)


def test_exp_taylor_branch_is_continuous():
    direction = np.array([0.6, 0.0, -0.8])
    below, above = Q.exp(0.9999999e-4 * direction), Q.exp(1.0000001e-4 * direction)
    np.testing.assert_allclose(below, above, atol=1e-10)


# ------------------------------------------------------------ rotation matrices


def test_matrix_round_trip_and_scipy_agreement(rng):
    e = random_unit(rng)
    R = Q.to_matrix(e)
    np.testing.assert_allclose(np.swapaxes(R, -1, -2) @ R, np.broadcast_to(np.eye(3), R.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
    np.testing.assert_allclose(R, Rotation.from_quat(e[:, [1, 2, 3, 0]]).as_matrix(), atol=1e-12)
    back = Q.from_matrix(R)
    assert (back[:, 0] >= 0).all()
    np.testing.assert_allclose(back, Q.nearest_sign(e, back), atol=1e-12)


def test_from_matrix_near_half_turns(rng):
    # w ~ 0 (trace ~ -1): the branch that divides by sqrt(1 + trace) would fail here.
    axis = rng.normal(size=(N, 3))
    e = Q.normalize(np.hstack([rng.uniform(-1e-9, 1e-9, (N, 1)), axis]))
    np.testing.assert_allclose(np.abs(np.sum(Q.from_matrix(Q.to_matrix(e)) * e, -1)), 1.0, atol=1e-12)


def test_multiply_agrees_with_matrix_composition(rng):
    a, b = random_unit(rng), random_unit(rng)
    np.testing.assert_allclose(Q.to_matrix(Q.multiply(a, b)), Q.to_matrix(a) @ Q.to_matrix(b), atol=1e-12)
    # Rotating a vector: R v = vec(e * [0, v] * conj(e)).
    v = rng.normal(size=(N, 3))
    rotated = Q.vec(Q.multiply(Q.multiply(a, np.hstack([np.zeros((N, 1)), v])), Q.conjugate(a)))
    np.testing.assert_allclose((Q.to_matrix(a) @ v[..., None])[..., 0], rotated, atol=1e-12)


def test_matrix_functions_keep_leading_axes(rng):
    e = random_unit(rng, 24).reshape(2, 3, 4, 4)
    assert Q.to_matrix(e).shape == (2, 3, 4, 3, 3)
    assert Q.from_matrix(Q.to_matrix(e)).shape == (2, 3, 4, 4)


# ------------------------------------------------------- velocities and signs


def test_integration_of_constant_angular_velocity(rng):
    e0 = random_unit(rng, 500)
    omega = rng.uniform(-3.0, 3.0, size=(500, 3))  # rad/s, base frame
    steps, dt = 1000, 0.002
    e = e0
    for _ in range(steps):
        e = Q.integrate(e, omega, dt)
    closed_form = Q.multiply(Q.exp(0.5 * steps * dt * omega), e0)
    np.testing.assert_allclose(e, closed_form, atol=1e-11)


def test_angular_velocity_between_inverts_integration(rng):
    e1 = random_unit(rng)
    omega = rng.uniform(-2.0, 2.0, size=(N, 3))
    e2 = Q.integrate(e1, omega, 0.01)
    np.testing.assert_allclose(Q.angular_velocity_between(e1, e2, 0.01), omega, atol=1e-9)
    # With e2 of the other sign, (3.29) goes the long way round; shortest=True does not.
    np.testing.assert_allclose(Q.angular_velocity_between(e1, -e2, 0.01, shortest=True), omega, atol=1e-9)
    long_way = Q.angular_velocity_between(e1, -e2, 0.01)
    assert (np.linalg.norm(long_way, axis=-1) > np.pi / 0.01).all()
    np.testing.assert_allclose(np.abs(np.sum(Q.integrate(e1, long_way, 0.01) * e2, -1)), 1.0, atol=1e-9)


def test_angle_between(rng):
    e = random_unit(rng)
    theta = rng.uniform(0.0, np.pi, N)
    axis = Q.normalize(np.hstack([np.zeros((N, 1)), rng.normal(size=(N, 3))]))[:, 1:]
    rotated = Q.multiply(Q.exp(0.5 * theta[:, None] * axis), e)
    np.testing.assert_allclose(Q.angle_between(e, rotated), theta, atol=1e-7)
    np.testing.assert_allclose(Q.angle_between(e, -rotated), theta, atol=1e-7)


def smooth_sequence(rng, T=400):
    t = np.linspace(0.0, 4.0, T)[:, None]
    n = np.hstack([np.sin(1.3 * t), 0.7 * np.cos(0.9 * t), 0.4 * t]) * 0.9
    return Q.multiply(Q.exp(n), random_unit(rng, 1)[0])


def test_make_continuous_fixes_random_flips(rng):
    sequence = smooth_sequence(rng)
    assert np.all(np.sum(sequence[1:] * sequence[:-1], -1) > 0)
    flips = np.where(rng.random(len(sequence)) < 0.3, -1.0, 1.0)
    flips[0] = 1.0
    fixed = Q.make_continuous(sequence * flips[:, None])
    np.testing.assert_array_equal(fixed, sequence)
    np.testing.assert_array_equal(Q.make_continuous(fixed), fixed)
    Q.check_continuous(fixed)  # does not raise


def test_make_continuous_along_other_axes(rng):
    batch = np.stack([smooth_sequence(rng, 100) for _ in range(3)], axis=1)  # (T, B, 4)
    flips = np.where(rng.random(batch.shape[:2]) < 0.3, -1.0, 1.0)
    flips[0] = 1.0
    flipped = batch * flips[..., None]
    np.testing.assert_array_equal(Q.make_continuous(flipped), batch)
    time_second = np.swapaxes(flipped, 0, 1)  # (B, T, 4)
    np.testing.assert_array_equal(Q.make_continuous(time_second, axis=-2), np.swapaxes(batch, 0, 1))


def test_nearest_sign(rng):
    e, reference = random_unit(rng), random_unit(rng)
    chosen = Q.nearest_sign(e, reference)
    assert (np.sum(chosen * reference, -1) >= 0).all()
    np.testing.assert_array_equal(np.abs(chosen), np.abs(e))
    distance = np.linalg.norm(chosen - reference, axis=-1)
    assert (distance <= np.linalg.norm(-chosen - reference, axis=-1)).all()
    assert Q.nearest_sign(e, Q.IDENTITY).shape == (N, 4)


def test_normalize(rng):
    q = rng.normal(size=(N, 4)) * 7.0
    np.testing.assert_allclose(np.linalg.norm(Q.normalize(q), axis=-1), 1.0, atol=1e-15)


# ------------------------------------------------------------------- bad input

UNIT_FUNCTIONS = {
    "log": (lambda q: Q.log(q), "e"),
    "to_matrix": (lambda q: Q.to_matrix(q), "e"),
    "integrate": (lambda q: Q.integrate(q, np.zeros(3), 0.01), "e"),
    "angular_velocity_between": (lambda q: Q.angular_velocity_between(q, Q.IDENTITY), "e1"),
    "angle_between": (lambda q: Q.angle_between(Q.IDENTITY, q), "e2"),
    "check_unit": (lambda q: Q.check_unit(q, "my_quaternion"), "my_quaternion"),
}


@pytest.mark.parametrize("function", sorted(UNIT_FUNCTIONS))
def test_non_unit_quaternion_is_rejected(function):
    call, name = UNIT_FUNCTIONS[function]
    with pytest.raises(QuaternionError) as info:
        call(np.array([[1.0, 0, 0, 0], [1.0, 0.1, 0, 0]]))
    assert info.value.name == name
    assert "index (1,)" in str(info.value)
    assert isinstance(info.value, ValueError)


def test_unit_tolerance_is_respected():
    Q.log(np.array([1.0 + 5e-7, 0, 0, 0]))  # within 1e-6: accepted
    with pytest.raises(QuaternionError):
        Q.check_unit([1.0 + 5e-7, 0, 0, 0], "q", atol=1e-9)


ALL_FUNCTIONS = {
    "multiply": (lambda q: Q.multiply(q, Q.IDENTITY), "a"),
    "conjugate": (lambda q: Q.conjugate(q), "e"),
    "hplus": (lambda q: Q.hplus(q), "a"),
    "hminus": (lambda q: Q.hminus(q), "b"),
    "vec": (lambda q: Q.vec(q), "x"),
    "normalize": (lambda q: Q.normalize(q), "q"),
    "make_continuous": (lambda q: Q.make_continuous(np.stack([q, q])), "sequence"),
    "nearest_sign": (lambda q: Q.nearest_sign(Q.IDENTITY, q), "reference"),
    **UNIT_FUNCTIONS,
}


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("function", sorted(ALL_FUNCTIONS))
def test_non_finite_input_is_rejected(function, bad):
    call, name = ALL_FUNCTIONS[function]
    with pytest.raises(NonFiniteError) as info:
        call(np.array([1.0, 0.0, bad, 0.0]))
    assert info.value.name == name


@pytest.mark.parametrize("function", sorted(ALL_FUNCTIONS))
def test_wrong_shape_is_rejected(function):
    call, name = ALL_FUNCTIONS[function]
    with pytest.raises(ShapeError) as info:
        call(np.array([1.0, 0.0, 0.0]))
    assert info.value.name == name


def test_other_bad_inputs():
    with pytest.raises(NonFiniteError, match="^n:"):
        Q.exp([0.0, np.nan, 0.0])
    with pytest.raises(ShapeError, match="^n:"):
        Q.exp(np.zeros(4))
    with pytest.raises(ShapeError, match="^omega:"):
        Q.integrate(Q.IDENTITY, np.zeros(4), 0.01)
    with pytest.raises(InputError, match="^dt:"):
        Q.integrate(Q.IDENTITY, np.zeros(3), 0.0)
    with pytest.raises(InputError, match="^dt:"):
        Q.angular_velocity_between(Q.IDENTITY, Q.IDENTITY, -1.0)
    with pytest.raises(ShapeError, match="^a, b:"):
        Q.multiply(np.ones((3, 4)), np.ones((2, 4)))
    with pytest.raises(ShapeError, match="^matrix:"):
        Q.from_matrix(np.eye(4))
    with pytest.raises(InputError, match="^matrix:.*index \\(1,\\)"):
        Q.from_matrix(np.stack([np.eye(3), np.diag([1.0, 1.0, -1.0])]))  # a reflection
    with pytest.raises(InputError, match="^matrix:"):
        Q.from_matrix(2.0 * np.eye(3))
    with pytest.raises(QuaternionError, match="^q:.*non-zero"):
        Q.normalize(np.zeros((2, 4)))
    with pytest.raises(ShapeError, match="^sequence:"):
        Q.make_continuous(Q.IDENTITY)  # a single quaternion is not a sequence
    with pytest.raises(InputError, match="^axis:"):
        Q.make_continuous(np.ones((5, 4)), axis=-1)


def test_sign_flip_is_reported_with_its_index(rng):
    sequence = smooth_sequence(rng, 50)
    sequence[17:] *= -1
    with pytest.raises(QuaternionError) as info:
        Q.check_continuous(sequence, "demo")
    assert info.value.name == "demo"
    assert "index 17" in str(info.value) and "make_continuous" in str(info.value)
