"""The per-tick bimanual skill (thesis ch. 4): per-arm TP-GMR with frames from measured poses."""

import numpy as np
import pytest

from tpgmm_wbc.errors import InputError, ShapeError
from tpgmm_wbc.geometry import quaternion as Q
from tpgmm_wbc.learning.demonstration import Dataset
from tpgmm_wbc.learning.pose_frames import pose_task_parameters
from tpgmm_wbc.learning.tpgmm import TPGMM
from tpgmm_wbc.skills.bimanual import layout as bimanual
from tpgmm_wbc.skills.bimanual.skill import BimanualSkill, arm_model, without_pose_coupling

OBJECT = (np.array([0.6, 0.0, 0.0]), Q.exp(np.array([0.0, 0.0, 0.1])))
T = np.arange(0.0, 3.0, 0.02)


def poses(t, phase, grip):
    """The right hand on a path; the left hand at a fixed pose relative to it (``grip`` (3,) m,
    in the right hand's frame), as two hands on one rigid object."""
    right = np.column_stack([0.45 + 0.05 * np.sin(t + phase), -0.2 + 0.04 * np.cos(t), 0.9 + 0.02 * np.sin(2 * t)])
    e_r = Q.exp(np.column_stack([0.1 * np.sin(t + phase), 0.05 * np.cos(t), 0.2 * np.sin(0.5 * t)]))
    left = right + np.einsum("tij,j->ti", Q.to_matrix(e_r), grip)
    e_l = Q.multiply(e_r, Q.exp(np.array([0.0, 0.0, 0.3])))
    return left, e_l, right, e_r


@pytest.fixture(scope="module")
def models():
    demos = {2: [], 1: []}
    for phase, grip in ((0.0, (0.0, 0.4, 0.0)), (0.3, (0.01, 0.39, 0.0)), (0.6, (0.0, 0.41, 0.01))):
        left, e_l, right, e_r = poses(T, phase, np.array(grip))
        for p in (2, 1):
            demos[p].append(bimanual.attractor_demonstration(T, left, e_l, right, e_r, *OBJECT, with_other_hand=p == 2))
    return {p: TPGMM.fit(Dataset(d).local_data(), 4, reg=1e-5, seed=0) for p, d in demos.items()}


def measured(t=1.0, phase=0.2):
    left, e_l, right, e_r = poses(np.array([t]), phase, np.array([0.0, 0.4, 0.0]))
    return left[0], e_l[0], right[0], e_r[0]


def test_arm_model_is_the_marginal(models):
    model = models[2]
    left = arm_model(model, "left")
    assert left.local_dims == [8, 8]
    np.testing.assert_array_equal(left.means[0], model.means[0][:, :8])
    np.testing.assert_array_equal(arm_model(model, "right").covariances[1][:, 1:, 1:], model.covariances[1][:, 8:, 8:])
    np.testing.assert_array_equal(arm_model(model, "right").covariances[1][:, 0, 1:], model.covariances[1][:, 0, 8:])
    with pytest.raises(InputError, match="side"):
        arm_model(model, "middle")


def test_with_one_frame_per_arm_equals_the_15d_gmr(models):
    """A fixed frame: GMR only uses each arm's marginal, so per arm = the joint model."""
    skill = BimanualSkill(models[1], *OBJECT)
    xl, el, xr, er = measured()
    left, right = skill.attractors(1.0, xl, el, xr, er)
    joint = models[1].regress([bimanual.object_frame(*OBJECT)], [[1.0]])
    mean = joint.mean[0]
    np.testing.assert_allclose(left.position, mean[0:3], atol=1e-10)
    np.testing.assert_allclose(right.position, mean[7:10], atol=1e-10)
    np.testing.assert_allclose(left.orientation, Q.nearest_sign(Q.normalize(mean[3:7]), el), atol=1e-10)
    np.testing.assert_allclose(left.position_covariance, joint.covariance[0][0:3, 0:3], atol=1e-14)


@pytest.mark.parametrize("coupling", [False, True])
def test_per_tick_path_equals_the_batch_regression_of_each_arm(models, coupling):
    """The cached per-tick product (OnlineTPGMR, PoseFrameBuilder) against TPGMM.regress with
    frames built and checked by pose_task_parameters: frame 1 of the left arm is the right hand."""
    skill = BimanualSkill(models[2], *OBJECT, pose_coupling=coupling)
    xl, el, xr, er = measured()
    left, right = skill.attractors(1.0, xl, el, xr, er)
    obj = pose_task_parameters(OBJECT[0][None], OBJECT[1][None])
    for hand, (x_other, e_other) in ((left, (xr, er)), (right, (xl, el))):
        side = "left" if hand is left else "right"
        arm = arm_model(models[2], side) if coupling else without_pose_coupling(arm_model(models[2], side))
        batch = arm.regress([pose_task_parameters(x_other[None], e_other[None]), obj], [[1.0]])
        np.testing.assert_allclose(hand.position, batch.mean[0, :3], atol=1e-10)
        np.testing.assert_allclose(hand.position_covariance, batch.covariance[0, :3, :3], atol=1e-14)
        own = el if side == "left" else er
        np.testing.assert_allclose(hand.orientation, Q.nearest_sign(Q.normalize(batch.mean[0, 3:]), own), atol=1e-10)


def test_left_attractor_follows_a_displaced_right_hand_only_with_the_other_hand_frame(models):
    xl, el, xr, er = measured()
    push = np.array([0.0, -0.05, 0.0])
    follow = {}
    for p in (2, 1):
        before, _ = BimanualSkill(models[p], *OBJECT).attractors(1.0, xl, el, xr, er)
        after, _ = BimanualSkill(models[p], *OBJECT).attractors(1.0, xl, el, xr + push, er)
        follow[p] = (after.position - before.position) @ push / (push @ push)
    assert follow[1] == pytest.approx(0.0, abs=1e-12)  # the area alone: the left hand keeps its attractor
    assert 0.3 < follow[2] <= 1.0 + 1e-9  # the other hand's frame: it follows (Fig. 4.7)


def test_without_pose_coupling_a_displaced_hand_does_not_turn_the_other_hands_attractor(models):
    """One component (no mixture weights to shift): without the position-orientation
    covariance, the other hand's displacement moves the left hand's position attractor and
    leaves its orientation attractor exactly; with it, the product turns the orientation."""
    one = TPGMM(np.ones(1), [m[:1] for m in models[2].means], [c[:1] for c in models[2].covariances])
    xl, el, xr, er = measured()
    turn, shift = {}, {}
    for coupling in (False, True):
        before, _ = BimanualSkill(one, *OBJECT, pose_coupling=coupling).attractors(1.0, xl, el, xr, er)
        after, _ = BimanualSkill(one, *OBJECT, pose_coupling=coupling).attractors(
            1.0, xl, el, xr + [0.0, -0.05, 0.0], er
        )
        turn[coupling] = float(Q.angle_between(before.orientation, after.orientation))
        shift[coupling] = float(np.linalg.norm(after.position - before.position))
    assert turn[False] < 1e-12
    assert turn[True] > 1e-3  # rad: the coupling this option removes
    assert shift[False] > 0.01 and shift[True] > 0.01  # m: the position follows either way


def test_pose_coupling_does_not_change_a_fixed_frame_model(models):
    """P = 1: GMR of one fixed frame uses each block's marginal only."""
    xl, el, xr, er = measured()
    a = BimanualSkill(models[1], *OBJECT, pose_coupling=False).attractors(1.0, xl, el, xr, er)
    b = BimanualSkill(models[1], *OBJECT, pose_coupling=True).attractors(1.0, xl, el, xr, er)
    for u, v in zip(a, b):
        np.testing.assert_allclose(u.position, v.position, atol=1e-12)
        np.testing.assert_allclose(u.orientation, v.orientation, atol=1e-12)
        np.testing.assert_allclose(u.position_covariance, v.position_covariance, atol=1e-15)
        np.testing.assert_allclose(u.orientation_covariance, v.orientation_covariance, atol=1e-15)


def test_sign_of_measured_quaternions_does_not_change_the_attractors(models):
    xl, el, xr, er = measured()
    a = BimanualSkill(models[2], *OBJECT).attractors(1.0, xl, el, xr, er)
    b = BimanualSkill(models[2], *OBJECT).attractors(1.0, xl, -el, xr, -er)
    for u, v in zip(a, b):
        np.testing.assert_allclose(u.position, v.position, atol=1e-12)
        np.testing.assert_allclose(u.orientation, v.orientation, atol=1e-12)


@pytest.mark.slow
def test_closed_loop_at_a_fixed_time_settles_on_its_attractors(models):
    """Hands that track the desired pose perfectly (measured = state): with frames from the
    measured poses each arm's attractor moves with the other hand, and the loop must still
    converge to a pose that is its own attractor. Here both hands are held rigidly to each
    other in the data, so the pair's common motion is held by the object frame alone and
    settles slowly (a time constant near 1.4 s): 30 s of ticks."""
    skill = BimanualSkill(models[2], *OBJECT)
    xl, el, xr, er = measured()
    xl = xl + np.array([0.03, 0.0, -0.02])
    for _ in range(15000):
        left, right = skill.step(1.0, 0.002, xl, el, xr, er)
        xl, el, xr, er = left.position, left.orientation, right.position, right.orientation
    for hand in (left, right):
        assert np.linalg.norm(hand.target.position - hand.position) < 1e-4
        assert Q.angle_between(hand.target.orientation, hand.orientation) < 1e-4
        assert np.linalg.norm(hand.velocity) < 1e-4


def test_bad_inputs_are_refused(models):
    with pytest.raises(InputError, match="compliance"):
        BimanualSkill(models[2], *OBJECT, compliance=1.5)
    with pytest.raises(InputError, match="model"):
        BimanualSkill(arm_model(models[2], "left"), *OBJECT)
    with pytest.raises(InputError, match="arm"):
        without_pose_coupling(models[2])
    skill = BimanualSkill(models[2], *OBJECT)
    xl, el, xr, er = measured()
    with pytest.raises(ShapeError, match="left_position"):
        skill.attractors(1.0, xl[:2], el, xr, er)
    with pytest.raises(InputError, match="right_orientation"):
        skill.attractors(1.0, xl, el, xr, 2 * er)


@pytest.mark.parametrize("p", [2, 1])
def test_per_tick_fast_path_equals_the_online_reference(models, p):
    """The skill's per tick path (fixed object frame, one Cholesky factorisation, both hands'
    targets at once) against OnlineTPGMR.step of both frames and each hand's hand_target."""
    from tpgmm_wbc.learning.online import OnlineTPGMR
    from tpgmm_wbc.learning.pose_frames import PoseFrameBuilder
    from tpgmm_wbc.skills.bimanual.skill import SIDES

    skill = BimanualSkill(models[p], *OBJECT)
    reference = OnlineTPGMR([without_pose_coupling(arm_model(models[p], side)) for side in SIDES])
    builder = PoseFrameBuilder(1)
    A_obj, b_obj = builder.build(OBJECT[0][None, None], OBJECT[1][None, None])
    for t, phase in ((0.0, 0.0), (1.0, 0.2), (2.3, 0.5), (2.98, 0.1)):
        xl, el, xr, er = measured(t, phase)
        el_ref, er_ref = (Q.nearest_sign(e, r) for e, r in zip((el, er), skill._references))
        got = skill.attractors(t, xl, el, xr, er)
        frames = []
        if p == 2:
            A, b = builder.build(np.array([[xr], [xl]]), np.array([[er_ref], [el_ref]]))
            frames.append((np.swapaxes(A, -1, -2), b))
        frames.append((np.repeat(np.swapaxes(A_obj, -1, -2), 2, 0), np.repeat(b_obj, 2, 0)))
        W = np.stack([w for w, _ in frames], axis=1)
        b = np.stack([o for _, o in frames], axis=1)
        means, covs = reference.step(W, b, [[t], [t]])
        for target, mean, cov, e in zip(got, means, covs, (el_ref, er_ref)):
            want = bimanual.hand_target_of_checked(mean, cov, float(np.linalg.norm(mean[3:])), e)
            # covariances to 1e-11 (their rounding differs by a few 1e-12, tests/learning/test_fast_paths.py)
            for field, tolerance in (
                ("position", 1e-12),
                ("orientation", 1e-12),
                ("position_covariance", 1e-11),
                ("orientation_covariance", 1e-11),
            ):
                value, expected = getattr(target, field), getattr(want, field)
                assert np.abs(value - expected).max() <= tolerance * np.abs(expected).max()


def test_pose_checks_of_the_per_tick_path_name_the_argument(models):
    skill = BimanualSkill(models[2], *OBJECT)
    xl, el, xr, er = measured()
    from tpgmm_wbc.errors import NonFiniteError, QuaternionError

    for index, bad, error in (
        (0, np.array([np.nan, 0.0, 0.0]), NonFiniteError),
        (2, np.array([0.0, np.inf, 0.0]), NonFiniteError),
        (1, np.array([np.nan, 0.0, 0.0, 1.0]), NonFiniteError),
        (3, 1.01 * er, QuaternionError),
        (1, el[:3], ShapeError),
    ):
        args = [xl, el, xr, er]
        args[index] = bad
        name = ("left_position", "left_orientation", "right_position", "right_orientation")[index]
        with pytest.raises(error, match=name):
            skill.attractors(1.0, *args)
    within = er * (1.0 + 0.8e-6)  # inside the tolerance, outside the fast check's margin
    np.testing.assert_allclose(
        skill.attractors(1.0, xl, el, xr, within)[0].position,
        skill.attractors(1.0, xl, el, xr, er)[0].position,
        atol=1e-5,
    )


TARGET_FIELDS = ("position", "orientation", "position_covariance", "orientation_covariance")


def assert_targets_agree(want, got):
    """Attractors to 1e-12, covariances to 1e-11 of the largest entry."""
    for a, b in zip(want, got):
        for field, tolerance in zip(TARGET_FIELDS, (1e-12, 1e-12, 1e-11, 1e-11)):
            value, expected = getattr(b, field), getattr(a, field)
            assert value.shape == expected.shape
            assert np.abs(value - expected).max() <= tolerance * np.abs(expected).max()


@pytest.mark.parametrize("p, pose_coupling", [(2, False), (2, True), (1, False)])
def test_compiled_tick_equals_the_numpy_tick(models, p, pose_coupling):
    """BimanualSkill's one-kernel tick against its numpy path (compiled=False) at random
    poses near and away from the demonstrations, random quaternion signs and times,
    including times beyond the data and in the far field (the reference path decides)."""
    rng = np.random.default_rng(p + 10 * pose_coupling)
    skills = [BimanualSkill(models[p], *OBJECT, pose_coupling=pose_coupling, compiled=c) for c in (True, False)]
    for t in np.r_[rng.uniform(-0.5, 3.5, 12), 1e4, -1e6, 1e9]:
        xl, el, xr, er = measured(rng.uniform(0.0, 3.0), rng.uniform(0.0, 0.6))
        xl = xl + rng.normal(0.0, 0.05, 3)
        er = Q.multiply(Q.exp(rng.normal(0.0, 0.2, 3)), er) * rng.choice([-1.0, 1.0])
        compiled, reference = (s.attractors(t, xl, el, xr, er) for s in skills)
        assert_targets_agree(reference, compiled)
        np.testing.assert_allclose(skills[0]._references, skills[1]._references, rtol=0.0, atol=1e-12)


def test_compiled_steps_follow_the_numpy_steps(models):
    """A closed loop of 200 ticks (the measured poses are the desired ones of the last tick):
    the spring-dampers' poses and velocities of the two paths stay together."""
    skills = [BimanualSkill(models[2], *OBJECT, compliance=0.3, compiled=c) for c in (True, False)]
    poses = [list(measured(0.0, 0.1)) for _ in skills]
    for tick in range(200):
        for skill, pose in zip(skills, poses):
            left, right = skill.step(0.01 * tick, 0.01, *pose)
            pose[:] = [left.position, left.orientation, right.position, right.orientation]
    for a, b in zip(*poses):
        np.testing.assert_allclose(b, a, rtol=0.0, atol=1e-9)


def test_compiled_tick_reports_as_the_numpy_tick(models):
    """Bad poses and a zero quaternion attractor raise the same named errors on both paths."""
    from tpgmm_wbc.errors import NonFiniteError

    xl, el, xr, er = measured()
    for compiled in (True, False):
        skill = BimanualSkill(models[2], *OBJECT, compiled=compiled)
        with pytest.raises(NonFiniteError, match="right_position"):
            skill.attractors(1.0, xl, el, np.array([0.0, np.nan, 0.0]), er)
        for t in (np.nan, np.inf):  # the kernel hands a time that is not finite to the numpy path
            with pytest.raises(NonFiniteError, match="activations"):
                skill.attractors(t, xl, el, xr, er)
    # an absurd time: both paths give the far field's (overflowing) answer
    far = [BimanualSkill(models[2], *OBJECT, compiled=c).attractors(1e300, xl, el, xr, er) for c in (True, False)]
    for a, b in zip(*far):
        np.testing.assert_array_equal(a.position, b.position)
    # A product whose quaternion means are zero (Lambda = I, eta = 0, no moving share): the
    # kernel leaves it to hand_targets_of_checked, which names the hand; the numpy path too.
    from unittest import mock

    skill = BimanualSkill(models[2], *OBJECT)
    lam, eta, precision, p_mu, log_priors = skill._arms.moving_terms()
    flat = (np.broadcast_to(np.eye(8), lam.shape).copy(), 0 * eta, 0 * precision, 0 * p_mu, log_priors)
    with mock.patch.object(skill._arms, "moving_terms", return_value=flat):
        with pytest.raises(InputError, match="left quaternion attractor"):
            skill.attractors(1.0, xl, el, xr, er)
    reference = BimanualSkill(models[2], *OBJECT, compiled=False)
    zero = (np.zeros((2, 7)), np.broadcast_to(np.eye(7), (2, 7, 7)).copy())
    with mock.patch.object(reference._arms, "step_moving_checked", return_value=zero):
        with pytest.raises(InputError, match="left quaternion attractor"):
            reference.attractors(1.0, xl, el, xr, er)
