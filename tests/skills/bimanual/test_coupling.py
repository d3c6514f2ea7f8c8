"""The learned coupling between the hands' attractors (P = 2) against closed forms."""

import numpy as np
import pytest

from tpgmm_wbc.errors import InputError
from tpgmm_wbc.geometry import quaternion as Q
from tpgmm_wbc.learning.tpgmm import TPGMM
from tpgmm_wbc.skills.bimanual.coupling import HandCoupling, mean_coupling
from tpgmm_wbc.skills.bimanual.skill import BimanualSkill

OBJECT = (np.array([0.6, 0.0, 0.0]), Q.exp(np.array([0.0, 0.0, 0.2])))
LEFT = (np.array([0.45, 0.25, 0.9]), Q.exp(np.array([0.1, -0.2, 0.3])))
RIGHT = (np.array([0.4, -0.15, 1.0]), Q.exp(np.array([-0.05, 0.15, -0.1])))
# Variances: frame 1 (the other hand) and frame 2 (the object), positions and quaternions.
SIGMA2 = {"position": (4e-4, 1e-4), "quaternion": (1e-4, 9e-4)}


def local(frame, hand):
    """``hand``'s pose in ``frame``'s coordinates (position (3,), quaternion (4,))."""
    (p, e), (x, q) = frame, hand
    return Q.to_matrix(e).T @ (x - p), Q.multiply(Q.conjugate(e), q)


def one_component_model(p: int) -> TPGMM:
    """K = 1, frames (other hand, object) for p = 2 or (object,) for p = 1, means placing the
    hands at LEFT and RIGHT in every frame, isotropic covariances given by SIGMA2."""
    frames = [((RIGHT, LEFT), 0), ((OBJECT, OBJECT), 1)][2 - p :]
    means, covariances = [], []
    for (frame_left, frame_right), j in frames:
        x_l, e_l = local(frame_left, LEFT)
        x_r, e_r = local(frame_right, RIGHT)
        means.append(np.concatenate([[1.0], x_l, e_l, x_r, e_r])[None])
        var_x, var_e = SIGMA2["position"][j], SIGMA2["quaternion"][j]
        covariances.append(np.diag(np.r_[1.0, [var_x] * 3, [var_e] * 4, [var_x] * 3, [var_e] * 4])[None])
    return TPGMM([1.0], means, covariances)


def fraction(kind):
    """How much a hand follows the other with these precisions: lambda_1 / (lambda_1 + lambda_2)."""
    first, second = SIGMA2[kind]
    return (1 / first) / (1 / first + 1 / second)


def skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def test_coupling_matches_the_product_of_two_isotropic_frames():
    """Position: alpha I on the other hand's position, and the lever -alpha [x^L - x^R]x on its
    rotation (frame 1's mean swings about the other hand); orientation: alpha_q I; nothing
    from position to orientation without pose coupling."""
    skill = BimanualSkill(one_component_model(2), *OBJECT)
    c = skill.coupling(1.0, *LEFT, *RIGHT)
    a, a_q = fraction("position"), fraction("quaternion")
    for J, (x_self, x_other) in ((c.left_from_right, (LEFT[0], RIGHT[0])), (c.right_from_left, (RIGHT[0], LEFT[0]))):
        np.testing.assert_allclose(J[:3, :3], a * np.eye(3), atol=1e-6)
        np.testing.assert_allclose(J[:3, 3:], -a * skew(x_self - x_other), atol=1e-6)
        np.testing.assert_allclose(J[3:, 3:], a_q * np.eye(3), atol=1e-6)
        np.testing.assert_allclose(J[3:, :3], 0.0, atol=1e-6)
    assert c.followed("position", 1) == pytest.approx((a, a), abs=1e-6)


def test_no_coupling_with_the_object_frame_alone():
    skill = BimanualSkill(one_component_model(1), *OBJECT)
    c = skill.coupling(1.0, *LEFT, *RIGHT)
    np.testing.assert_allclose(c.left_from_right, 0.0, atol=1e-9)
    np.testing.assert_allclose(c.right_from_left, 0.0, atol=1e-9)
    assert c.relative_error_ratio([0.0, -0.05, 0.0, 0.0, 0.0, 0.0]) == pytest.approx(1.0, abs=1e-8)


def test_coupling_leaves_the_skill_as_it_was():
    """Same commands with and without a coupling query between two steps."""
    runs = []
    for query in (False, True):
        skill = BimanualSkill(one_component_model(2), *OBJECT)
        skill.step(0.5, 0.002, *LEFT, *RIGHT)
        if query:
            skill.coupling(0.5, LEFT[0] + 0.01, *LEFT[1:], *RIGHT)
        left, right = skill.step(0.502, 0.002, *LEFT, *RIGHT)
        runs.append(np.concatenate([left.position, left.orientation, right.velocity, right.angular_velocity]))
    np.testing.assert_array_equal(runs[0], runs[1])


@pytest.mark.parametrize("alpha, beta", [(0.6, 0.2), (0.5, 0.5), (0.9, 0.0)])
def test_relative_error_is_the_one_dimensional_closed_form(alpha, beta):
    """Uncoupled axes with J_LR = alpha I, J_RL = beta I: (1 - alpha) / (1 - alpha beta)."""
    c = HandCoupling(alpha * np.eye(6), beta * np.eye(6))
    expected = (1 - alpha) / (1 - alpha * beta)
    assert c.relative_error_ratio([0.0, -0.08, 0.0, 0.0, 0.0, 0.0]) == pytest.approx(expected)
    assert c.relative_error_ratio([0.0, 0.0, 0.0, 0.0, 0.0, 0.1]) == pytest.approx(expected)
    np.testing.assert_allclose(c.relative_error(np.ones(6)), expected * np.ones(6))


def test_variance_form_of_the_ratio():
    """With precisions from spreads a (left, object frame), b (right, object frame) and r
    (relative pose): alpha = a / (a + r), beta = b / (b + r), ratio (b + r) / (a + b + r);
    for a right hand that copies half of the left's variation, 1/3."""
    for a, b, r in ((1.0, 0.25, 0.25), (1.0, 1.0, 2.0), (2.0, 0.5, 1.5)):
        c = HandCoupling(a / (a + r) * np.eye(6), b / (b + r) * np.eye(6))
        assert c.relative_error_ratio([0.0, 0.0, 0.1, 0.0, 0.0, 0.0]) == pytest.approx((b + r) / (a + b + r))
    assert HandCoupling(0.8 * np.eye(6), 0.5 * np.eye(6)).relative_error_ratio(
        np.r_[1.0, np.zeros(5)]
    ) == pytest.approx(1 / 3)


def test_bad_input():
    c = HandCoupling(np.eye(6), np.eye(6))
    with pytest.raises(InputError, match="coupling"):
        c.relative_error(np.ones(6))
    with pytest.raises(InputError, match="push"):
        HandCoupling(np.zeros((6, 6)), np.zeros((6, 6))).relative_error_ratio(np.zeros(6))
    with pytest.raises(InputError, match="push"):
        c.relative_error(np.ones(3))
    with pytest.raises(InputError, match="kind"):
        c.followed("velocity", 0)
    with pytest.raises(InputError, match="axis"):
        c.followed("position", 3)
    with pytest.raises(InputError, match="couplings"):
        mean_coupling([])
    with pytest.raises(InputError, match="step"):
        BimanualSkill(one_component_model(2), *OBJECT).coupling(1.0, *LEFT, *RIGHT, step=0.0)
