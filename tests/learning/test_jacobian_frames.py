"""Table 5.1 operators on G1 and Talos (fixed base, Pinocchio kinematics, the upper-body
joints waist/torso + left arm + right arm): one tick ``q_hat = A mu + b`` towards a target at
distance ~``s`` moves the constrained point to ``mu`` to first order (residual / step shrinks
with ``s``); the thesis's orientation map covers half the rotation; null-space operators
leave the primary point still and, in the prioritised form, reach the secondary target; the
damped pseudo-inverse near singularities; the upper-body Jacobian (5.19)–(5.21).
``docs/method.md`` §5 reports the numbers measured here."""

from types import SimpleNamespace

import numpy as np
import pytest

from tpgmm_wbc.errors import InputError
from tpgmm_wbc.geometry import quaternion as quat
from tpgmm_wbc.learning import jacobian_frames as jf
from tpgmm_wbc.robots import load_robot

ROBOTS = ("g1", "talos")
WAIST = {"g1": "waist", "talos": "torso"}
#: Step sizes (rad of joint motion along a random unit-ish direction, or of object motion).
STEPS = (1e-2, 2.5e-3, 6.25e-4)
#: First order: the residual / step at ``s / 4`` is below this fraction of that at ``s``.
SHRINK = 0.35
OBJECT = (np.array([0.45, -0.15, 0.85]), quat.exp(np.array([0.3, -0.5, 0.4])))


@pytest.fixture(scope="module", params=ROBOTS)
def arms(request):
    """The robot, its kinematics and the upper-body columns ``[waist, left arm, right arm]``."""
    robot = load_robot(request.param, base="fixed")
    kin = robot.kinematics("pinocchio")
    groups = [robot.joint_indices(g) for g in (WAIST[robot.name], "left_arm", "right_arm")]
    return SimpleNamespace(
        robot=robot, kin=kin, cols=np.concatenate(groups), waist=groups[0], left=groups[1], right=groups[2]
    )


def _pose(arms, q, frame):
    """``x`` (3,), ``e`` (4,), the upper-body Jacobian (6, k) of ``frame`` at ``q``."""
    arms.kin.update(q)
    pose = arms.kin.frame_pose(frame)
    return pose.position, pose.quaternion, arms.kin.frame_jacobian(frame)[:, arms.cols]


def _start(arms, seed):
    """A configuration near home and a random upper-body direction (full length)."""
    rng = np.random.default_rng(seed)
    q = arms.robot.home + 0.2 * rng.standard_normal(arms.robot.home.size)
    direction = np.zeros_like(q)
    direction[arms.cols] = rng.standard_normal(arms.cols.size)
    return q, direction


def _apply(arms, q, q_hat_up):
    out = q.copy()
    out[arms.cols] = q_hat_up
    return out


def _ratio(arms, q_new, frame, before, target):
    """Residual after the tick over the distance before it: (position, angle)."""
    (x, e), (xt, et) = before, target
    xn, en, _ = _pose(arms, q_new, frame)
    return (
        float(np.linalg.norm(xn - xt) / np.linalg.norm(xt - x)),
        float(quat.angle_between(en, et) / quat.angle_between(e, et)),
    )


def _local(target, obj):
    """A world pose in the object's frame: ``[R_O^T (x - x_O); conj(e_O) * e]``."""
    (xt, et), (x_o, e_o) = target, obj
    return np.r_[quat.to_matrix(e_o).T @ (xt - x_o), quat.multiply(quat.conjugate(e_o), et)]


def _joint_target(arms, q, direction, frame, step):
    x, e, _ = _pose(arms, q, frame)
    xt, et, _ = _pose(arms, q + step * direction, frame)
    return xt, quat.nearest_sign(et, e)


def absolute_ratios(arms, frame="left_hand", seed=0, c=jf.EXACT):
    """(5.14): residual / step at each of ``STEPS``."""
    q, d = _start(arms, seed)
    x, e, J = _pose(arms, q, frame)
    A, b = jf.absolute_pose(J, x, e, q[arms.cols], c=c)
    ratios = []
    for s in STEPS:
        target = _joint_target(arms, q, d, frame, s)
        ratios.append(_ratio(arms, _apply(arms, q, A @ np.r_[target] + b), frame, (x, e), target))
    return ratios


def relative_ratios(arms, frame="right_hand", seed=1, c=jf.EXACT, primary=None, form="prioritised"):
    """(5.15), or (5.18) with a ``primary`` frame: a target at a joint step, given in a
    rotated and translated object's frame."""
    q, d = _start(arms, seed)
    x, e, J = _pose(arms, q, frame)
    ratios = []
    for s in STEPS:
        target = _joint_target(arms, q, d, frame, s)
        q_hat = _relative(arms, q, frame, _local(target, OBJECT), OBJECT, c, primary, form)
        ratios.append(_ratio(arms, _apply(arms, q, q_hat), frame, (x, e), target))
    return ratios


def _relative(arms, q, frame, mu, obj, c, primary, form):
    x, e, J = _pose(arms, q, frame)
    if primary is None:
        A, b = jf.relative_pose(J, x, e, q[arms.cols], *obj, c=c)
    else:
        Jp = _pose(arms, q, primary)[2]
        A, b = jf.null_space_relative_pose(Jp, J, x, e, q[arms.cols], *obj, form=form, c=c)
    return A @ mu + b


def _moved(obj, step):
    """The object moved by ``step`` along a fixed twist (m and rad per unit step)."""
    x_o, e_o = obj
    return x_o + step * np.array([0.6, -0.3, 0.7]), quat.multiply(quat.exp(step * np.array([0.4, 0.5, -0.6])), e_o)


def moving_object_ratios(arms, frame="right_hand", seed=2, primary=None, form="prioritised"):
    """The point sits at ``mu`` in the object's frame; the object then moves by ``s``: the
    operator with the new object pose moves the point to the new target. Returns the
    residual / step with the new pose and the ratio with the old (stale) pose."""
    q, _ = _start(arms, seed)
    x, e, _ = _pose(arms, q, frame)
    mu = _local((x, e), OBJECT)
    stale = _relative(arms, q, frame, mu, OBJECT, jf.EXACT, primary, form)
    assert np.allclose(stale, q[arms.cols], atol=1e-12)  # at its target: the tick keeps q
    ratios = []
    for s in STEPS:
        x_o, e_o = _moved(OBJECT, s)
        target = (x_o + quat.to_matrix(e_o) @ mu[:3], quat.nearest_sign(quat.multiply(e_o, mu[3:]), e))
        q_hat = _relative(arms, q, frame, mu, (x_o, e_o), jf.EXACT, primary, form)
        ratios.append(_ratio(arms, _apply(arms, q, q_hat), frame, (x, e), target))
    return ratios


def null_space_ratios(arms, seed=3, form="prioritised", c=jf.EXACT, secondary="right_hand"):
    """(5.17), the left hand primary: the secondary's residual / step and the primary's
    motion / step (second order) at each step; asserts ``J_L (q_hat - q) = 0``."""
    q, d = _start(arms, seed)
    x, e, J = _pose(arms, q, secondary)
    xl, _, Jl = _pose(arms, q, "left_hand")
    A, b = jf.null_space_absolute_pose(Jl, J, x, e, q[arms.cols], form=form, c=c)
    ratios, primary = [], []
    for s in STEPS:
        target = _joint_target(arms, q, d, secondary, s)
        q_hat = A @ np.r_[target] + b
        assert np.linalg.norm(Jl @ (q_hat - q[arms.cols])) < 1e-9 * max(1.0, np.linalg.norm(q_hat - q[arms.cols]))
        q_new = _apply(arms, q, q_hat)
        ratios.append(_ratio(arms, q_new, secondary, (x, e), target))
        primary.append(float(np.linalg.norm(_pose(arms, q_new, "left_hand")[0] - xl) / s))
    return ratios, primary


def _first_order(ratios):
    return all(r2 < SHRINK * r1 for r1, r2 in zip(ratios, ratios[1:]))


# --- (5.13) and (5.16): configuration targets ---------------------------------------------


def test_joint_space_is_the_identity(arms):
    """(5.13): ``A = I``, ``b = 0``: ``q_hat = mu`` exactly, ``Sigma_q = Sigma``."""
    n = arms.robot.home.size
    A, b = jf.joint_space(n)
    mu = arms.robot.home + 0.3
    sigma = np.diag(np.linspace(0.01, 0.1, n))
    q_hat, sigma_q = jf.configuration_gaussian(A, b, mu, sigma)
    assert np.array_equal(q_hat, mu) and np.array_equal(sigma_q, sigma)


def test_null_space_joint_keeps_the_primary_and_reaches_the_null_space_part(arms):
    """(5.16), the left hand primary: ``J (q_hat - q) = 0`` to 1e-9; ``q_hat - q`` is the
    null-space component of ``mu - q`` (an SVD basis of ``ker J``); the primary's motion over
    the step is second order."""
    q, d = _start(arms, 4)
    xl, _, Jl = _pose(arms, q, "left_hand")
    A, b = jf.null_space_joint(Jl, q[arms.cols])
    kernel = np.linalg.svd(Jl)[2][6:].T  # (k, k - 6), orthonormal
    motions = []
    for s in STEPS:
        mu = q[arms.cols] + s * d[arms.cols]
        dq = A @ mu + b - q[arms.cols]
        assert np.linalg.norm(Jl @ dq) < 1e-9 * s
        assert np.allclose(dq, kernel @ kernel.T @ (mu - q[arms.cols]), atol=1e-9 * s)
        assert np.linalg.norm(mu - q[arms.cols] - dq) < np.linalg.norm(mu - q[arms.cols])  # towards mu
        motions.append(np.linalg.norm(_pose(arms, _apply(arms, q, q[arms.cols] + dq), "left_hand")[0] - xl) / s)
    assert _first_order(motions)


# --- (5.14), (5.15): pose targets ---------------------------------------------------------


@pytest.mark.parametrize("frame", ["left_hand", "right_tool"])
def test_absolute_pose_reaches_its_target_to_first_order(arms, frame):
    """(5.14), ``c = 2``: position and angle residual / step shrink linearly with the step."""
    for seed in range(2):
        ratios = absolute_ratios(arms, frame, seed)
        assert _first_order([p for p, _ in ratios]) and _first_order([a for _, a in ratios]), ratios
        assert max(ratios[-1]) < 0.02


@pytest.mark.parametrize("operator", ["absolute", "relative"])
def test_the_thesis_orientation_map_covers_half_the_rotation(arms, operator):
    """``c = 1`` (5.5): the angle residual / step tends to 0.5; positions still first order."""
    ratios = absolute_ratios(arms, c=jf.THESIS) if operator == "absolute" else relative_ratios(arms, c=jf.THESIS)
    assert _first_order([p for p, _ in ratios])
    assert ratios[-1][1] == pytest.approx(0.5, abs=0.01)


def test_relative_pose_reaches_a_target_in_a_rotated_translated_object_frame(arms):
    """(5.15) with ``mu`` in the frame of a rotated, translated object."""
    ratios = relative_ratios(arms)
    assert _first_order([p for p, _ in ratios]) and _first_order([a for _, a in ratios]), ratios


def test_relative_pose_is_the_absolute_pose_of_the_object_mapped_target(arms):
    """(5.15) with mu in the object's frame equals (5.14) with the world target
    ``[x_O + R_O mu_x; e_O * mu_e]``."""
    q, _ = _start(arms, 7)
    x, e, J = _pose(arms, q, "right_hand")
    x_o, e_o = OBJECT
    mu_x, mu_e = np.array([0.05, 0.02, -0.1]), quat.exp(np.array([0.2, 0.0, 0.1]))
    A, b = jf.relative_pose(J, x, e, q[arms.cols], x_o, e_o)
    A0, b0 = jf.absolute_pose(J, x, e, q[arms.cols])
    world = np.r_[x_o + quat.to_matrix(e_o) @ mu_x, quat.multiply(e_o, mu_e)]
    assert np.allclose(A @ np.r_[mu_x, mu_e] + b, A0 @ world + b0, atol=1e-12)


@pytest.mark.parametrize(
    "primary, form",
    [(None, "prioritised"), ("left_hand", "prioritised"), ("left_hand", "thesis")],
    ids=["5.15", "5.18", "5.18-thesis"],
)
def test_a_moving_object_is_followed_to_first_order(arms, primary, form):
    """The object moves between two ticks: the operator with its new pose moves the point to
    the new target to first order (with the old pose it would not move: ratio 1); the
    thesis's (5.18) does not."""
    ratios = moving_object_ratios(arms, primary=primary, form=form)
    if form == "thesis":
        assert min(p for p, _ in ratios) > 0.05
        return
    assert _first_order([p for p, _ in ratios]) and _first_order([a for _, a in ratios]), ratios
    assert max(ratios[-1]) < 0.02


# --- (5.17), (5.18): secondary points in the primary's null space --------------------------


def test_prioritised_null_space_pose_reaches_and_keeps_the_primary(arms):
    """(5.17), left hand primary, right hand secondary (waist shared): the primary's motion
    over the step and the secondary's residual over the step both shrink with the step."""
    ratios, primary = null_space_ratios(arms)
    assert _first_order([p for p, _ in ratios]) and _first_order([a for _, a in ratios]), ratios
    assert _first_order(primary)


def test_thesis_null_space_pose_does_not_reach_the_secondary_target(arms):
    """(5.17) with ``N J~^+`` (the thesis's): the primary is kept, but the secondary's
    residual / step stays away from 0 (documented in ``docs/method.md``)."""
    ratios, primary = null_space_ratios(arms, form="thesis")
    assert min(p for p, _ in ratios) > 0.05
    assert abs(ratios[-1][0] - ratios[-2][0]) < 0.01  # a constant fraction, not first order
    assert _first_order(primary)


@pytest.mark.parametrize("form, reaches", [("prioritised", True), ("thesis", False)])
def test_null_space_relative_pose(arms, form, reaches):
    """(5.18): as (5.17) with the target in a rotated, translated object's frame."""
    ratios = relative_ratios(arms, primary="left_hand", form=form)
    assert _first_order([p for p, _ in ratios]) == reaches, ratios
    if not reaches:
        assert min(p for p, _ in ratios) > 0.05


@pytest.mark.parametrize("form", ["prioritised", "thesis"])
def test_a_secondary_point_rigid_with_the_primary_gives_no_motion(arms, form):
    """The left tool is rigid with the left hand: ``J~ N`` is zero up to the damping
    (singular values ~lambda^2 / s, under the floor); the prioritised operator's ``A`` is
    exactly 0 and ``q_hat = q``: no blow-up. The thesis form moves only by ~lambda^2."""
    q, d = _start(arms, 5)
    x, e, J = _pose(arms, q, "left_tool")
    Jl = _pose(arms, q, "left_hand")[2]
    JN = J @ jf.null_space(Jl)
    assert np.linalg.svd(JN, compute_uv=False).max() < jf.SINGULAR_FLOOR
    A, b = jf.null_space_absolute_pose(Jl, J, x, e, q[arms.cols], form=form)
    target = _joint_target(arms, q, d, "left_tool", 1e-2)
    q_hat = A @ np.r_[target] + b
    if form == "prioritised":
        assert not A.any() and np.array_equal(q_hat, q[arms.cols])
    else:
        assert np.abs(A).max() < 1e-9 and np.linalg.norm(q_hat - q[arms.cols]) < 1e-9
    # without the floor the damped inverse of J~ N would amplify rounding by up to 1/(2 lambda)
    assert np.linalg.norm(jf.damped_pinv(JN, floor=0.0), 2) > 1.0


# --- damped pseudo-inverse ----------------------------------------------------------------


def test_damped_pinv_bounds_the_inverse_and_floors_tiny_singular_values():
    """Singular values ``1, 1e-3, 1e-6 (= lambda), 1e-8, 1e-12``: the inverse's gains are
    ``s / (s^2 + lambda^2)`` (at most ``1 / (2 lambda)``, reached at ``s = lambda``), the one
    under the floor is dropped, and the pseudo-inverse of a well-conditioned matrix equals
    numpy's to 1e-9."""
    rng = np.random.default_rng(0)
    u = np.linalg.qr(rng.standard_normal((6, 6)))[0][:, :5]
    v = np.linalg.qr(rng.standard_normal((9, 9)))[0][:, :5]
    s = np.array([1.0, 1e-3, 1e-6, 1e-8, 1e-12])
    P = jf.damped_pinv(u * s @ v.T)
    gains = np.diag(v.T @ P @ u)
    lam = jf.DAMPING
    assert np.allclose(gains[:4], s[:4] / (s[:4] ** 2 + lam**2), rtol=1e-6)
    assert gains[2] == pytest.approx(1 / (2 * lam), rel=1e-6)
    assert np.linalg.norm(P, 2) <= 1 / (2 * lam) * (1 + 1e-9)
    assert abs(gains[4]) < 1e-3  # floored: 0, not 1e12 (rounding of the SVD aside)
    assert np.linalg.norm(np.linalg.pinv(u * s @ v.T), 2) > 1e11
    well = rng.standard_normal((6, 9))
    assert np.abs(jf.damped_pinv(well) - np.linalg.pinv(well)).max() < 1e-9


#: Talos's left elbow angle (rad) where the arm is stretched: the wrist's centre in line
#: with the shoulder (found by a bounded 1-D search of the smallest singular value).
TALOS_STRETCHED = -0.0755276430


def test_damped_pinv_at_a_stretched_arm():
    """Talos's left arm stretched, other arm joints 0: the hand's arm Jacobian (6, 7) loses a
    direction (smallest singular value < 1e-9, floored: the damped inverse stays ~1/s_5
    where numpy's is > 1e9). A hair from it, ``s_min`` ~ 1e-7 .. 1e-4: numpy's norm is
    ``1 / s_min``, the damped one ``s / (s^2 + lambda^2) <= 1 / (2 lambda)``. At home both
    agree to 1e-9."""
    robot = load_robot("talos", base="fixed")
    kin, left = robot.kinematics("pinocchio"), robot.joint_indices("left_arm")

    def arm_jacobian(q):
        kin.update(q)
        return kin.frame_jacobian("left_hand")[:, left]

    q = robot.home.copy()
    q[left] = 0.0
    norms = []
    for offset in (0.0, 1e-6, 1e-5, 1e-4):
        q[left[3]] = TALOS_STRETCHED + offset
        J = arm_jacobian(q)
        s = np.linalg.svd(J, compute_uv=False)
        damped = np.linalg.norm(jf.damped_pinv(J), 2)
        assert damped <= 1 / (2 * jf.DAMPING) * (1 + 1e-9)
        if offset == 0.0:
            assert s[-1] < jf.SINGULAR_FLOOR and np.linalg.norm(np.linalg.pinv(J), 2) > 1e9
            assert damped == pytest.approx(1 / s[-2], rel=1e-6)  # the lost direction dropped
        else:
            assert np.linalg.norm(np.linalg.pinv(J), 2) == pytest.approx(1 / s[-1], rel=1e-6)
            assert damped == pytest.approx(s[-1] / (s[-1] ** 2 + jf.DAMPING**2), rel=1e-6)
        norms.append(damped)
    assert max(norms) > 0.9 / (2 * jf.DAMPING)  # the bound is reached near s = lambda
    J = arm_jacobian(robot.home)
    assert np.abs(jf.damped_pinv(J) - np.linalg.pinv(J)).max() < 1e-9


def test_damped_pinv_of_a_rank_deficient_stack(arms):
    """Hand and tool stacked (12, k): rank 6 (rigid link); the six zero singular values
    (rounding, ~1e-16) are floored, so ``J^+ J`` is the projector on the row space."""
    q, _ = _start(arms, 8)
    J = np.vstack([_pose(arms, q, f)[2] for f in ("left_hand", "left_tool")])
    s = np.linalg.svd(J, compute_uv=False)
    assert s[5] > 1e-2 and s[6] < 1e-12
    P = jf.damped_pinv(J) @ J
    assert np.abs(P @ P - P).max() < 1e-9 and np.trace(P) == pytest.approx(6.0, abs=1e-9)
    assert np.abs(jf.damped_pinv(J) - np.linalg.pinv(J, rcond=1e-9)).max() < 1e-9


def test_damped_pinv_floor_and_errors():
    J = np.zeros((2, 3))
    assert not jf.damped_pinv(J).any()  # all singular values under the floor
    full = np.array([[2.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    assert np.allclose(jf.damped_pinv(full, damping=0.0), np.linalg.pinv(full))
    with pytest.raises(InputError, match="form"):
        jf.null_space_absolute_pose(np.eye(6, 3), np.eye(6, 3), np.zeros(3), quat.IDENTITY, np.zeros(3), form="x")


def test_joint_space_operators():
    A, b = jf.joint_space(4)
    assert np.array_equal(A, np.eye(4)) and not b.any()
    J = np.array([[1.0, 0.0, 1.0]])
    A, b = jf.null_space_joint(J, np.array([0.3, 0.2, 0.1]))
    assert np.allclose(J @ A, 0.0, atol=1e-9)  # moves only in the null space
    assert np.allclose(J @ b, J @ np.array([0.3, 0.2, 0.1]))


# --- (5.19)–(5.21): the upper-body Jacobian -----------------------------------------------


def test_upper_body_jacobian_blocks_and_least_norm_velocity(arms):
    """``J_up = [[J_W|L, J_L, 0], [J_W|R, 0, J_R]]`` is the column selection of the two
    hands' Jacobians (the other joints do not move the hands); ``J_up^+ [x_dot_L; x_dot_R]``
    (5.21) is the least-norm solution (numpy's lstsq) to 1e-9 and realises both velocities."""
    q, _ = _start(arms, 6)
    arms.kin.update(q)
    full = [arms.kin.frame_jacobian(f) for f in ("left_hand", "right_hand")]
    others = np.setdiff1d(np.arange(q.size), arms.cols)
    assert all(not J[:, others].any() for J in full)
    J_up = np.vstack([J[:, arms.cols] for J in full])
    w, nl = arms.waist.size, arms.left.size
    assert not J_up[:6, w + nl :].any() and not J_up[6:, w : w + nl].any()  # the zero blocks
    for block in (J_up[:6, :w], J_up[6:, :w], J_up[:6, w : w + nl], J_up[6:, w + nl :]):
        assert np.linalg.matrix_rank(block) == min(6, block.shape[1])
    # hand twists of 0.1 m/s and 0.5 rad/s per axis (the damping's bias is relative,
    # ~lambda^2 / s_min^2 of |q_dot|)
    x_dot = np.random.default_rng(6).standard_normal(12) * np.tile(np.r_[0.1, 0.1, 0.1, 0.5, 0.5, 0.5], 2)
    q_dot = jf.damped_pinv(J_up) @ x_dot
    assert np.abs(q_dot - np.linalg.lstsq(J_up, x_dot, rcond=None)[0]).max() < 1e-9
    assert np.abs(J_up @ q_dot - x_dot).max() < 1e-9
