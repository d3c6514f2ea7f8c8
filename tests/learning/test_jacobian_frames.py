"""Table 5.1 operators: one tick ``q_hat = A mu + b`` moves the constrained point to ``mu``
to first order (G1, Pinocchio kinematics); the thesis's orientation map covers half the
rotation; null-space operators leave the primary point still."""

import numpy as np
import pytest

from tpgmm_wbc.errors import InputError
from tpgmm_wbc.geometry import quaternion as quat
from tpgmm_wbc.learning import jacobian_frames as jf
from tpgmm_wbc.robots import load_robot


@pytest.fixture(scope="module")
def g1():
    robot = load_robot("g1", base="fixed")
    return robot, robot.kinematics("pinocchio")


def _pose(kin, q, frame):
    kin.update(q)
    pose = kin.frame_pose(frame)
    return pose.position, pose.quaternion, kin.frame_jacobian(frame)


def _errors(kin, q, frame, x_target, e_target):
    x, e, _ = _pose(kin, q, frame)
    return np.linalg.norm(x - x_target), quat.angle_between(e, e_target)


def _start(robot, seed):
    rng = np.random.default_rng(seed)
    return robot.home + 0.2 * rng.standard_normal(robot.home.size), rng.standard_normal(robot.home.size)


@pytest.mark.parametrize("c, expected", [(jf.EXACT, 0.0), (jf.THESIS, 0.5)])
def test_absolute_pose_reaches_its_target_to_first_order(g1, c, expected):
    """Residual over step, as the step shrinks: to 0 with the exact map; 0.5 of the rotation
    with the thesis's (5.5); positions reach to first order with either."""
    robot, kin = g1
    for seed in range(3):
        q, direction = _start(robot, seed)
        x, e, J = _pose(kin, q, "left_hand")
        ratios = []
        for step in (1e-2, 1e-3):
            xt, et, _ = _pose(kin, q + step * direction, "left_hand")
            et = quat.nearest_sign(et, e)
            A, b = jf.absolute_pose(J, x, e, q, c=c)
            q_hat = A @ np.r_[xt, et] + b
            position, angle = _errors(kin, q_hat, "left_hand", xt, et)
            ratios.append((position / np.linalg.norm(xt - x), angle / quat.angle_between(e, et)))
        (p1, a1), (p2, a2) = ratios
        assert p2 < 0.2 * p1 + 1e-6 and p2 < 0.01  # positions: first order
        assert a2 == pytest.approx(expected, abs=0.02)


def test_relative_pose_is_the_absolute_pose_of_the_object_mapped_target(g1):
    """(5.15) with mu in the object's frame equals (5.14) with the world target
    ``[x_O + R_O mu_x; e_O * mu_e]``."""
    robot, kin = g1
    q, _ = _start(robot, 7)
    x, e, J = _pose(kin, q, "right_hand")
    x_o, e_o = np.array([0.4, -0.1, 0.9]), quat.exp(np.array([0.1, 0.3, -0.2]))
    mu_x, mu_e = np.array([0.05, 0.02, -0.1]), quat.exp(np.array([0.2, 0.0, 0.1]))
    A, b = jf.relative_pose(J, x, e, q, x_o, e_o)
    A0, b0 = jf.absolute_pose(J, x, e, q)
    world = np.r_[x_o + quat.to_matrix(e_o) @ mu_x, quat.multiply(e_o, mu_e)]
    assert np.allclose(A @ np.r_[mu_x, mu_e] + b, A0 @ world + b0, atol=1e-12)


@pytest.mark.parametrize("form", ["thesis", "prioritised"])
def test_null_space_pose_keeps_the_primary_and_the_prioritised_form_reaches(g1, form):
    """(5.17): the left hand primary, the right hand secondary (they share the waist). The
    primary moves by second-order terms only; the prioritised form brings a reachable
    secondary target to first order, the thesis's does not."""
    robot, kin = g1
    q, direction = _start(robot, 3)
    direction[[robot.joint_names.index(n) for n in robot.joint_names if n.startswith("left")]] = 0.0
    xl, el, Jl = _pose(kin, q, "left_hand")
    xr, er, Jr = _pose(kin, q, "right_hand")
    ratios = []
    for step in (1e-2, 1e-3):
        xt, et, _ = _pose(kin, q + step * direction, "right_hand")
        et = quat.nearest_sign(et, er)
        A, b = jf.null_space_absolute_pose(Jl, Jr, xr, er, q, form=form)
        q_hat = A @ np.r_[xt, et] + b
        assert np.linalg.norm(Jl @ (q_hat - q)) < 1e-9  # the primary's first-order motion
        position, _ = _errors(kin, q_hat, "right_hand", xt, et)
        ratios.append(position / np.linalg.norm(xt - xr))
    if form == "prioritised":  # residual / step shrinks with the step: first order
        assert ratios[1] < 0.2 * ratios[0] and ratios[1] < 0.01
    else:  # documented: the thesis's projection does not track it (0.25 at any step)
        assert min(ratios) > 0.1


def test_joint_space_operators():
    A, b = jf.joint_space(4)
    assert np.array_equal(A, np.eye(4)) and not b.any()
    J = np.array([[1.0, 0.0, 1.0]])
    A, b = jf.null_space_joint(J, np.array([0.3, 0.2, 0.1]))
    assert np.allclose(J @ A, 0.0, atol=1e-9)  # moves only in the null space
    assert np.allclose(J @ b, J @ np.array([0.3, 0.2, 0.1]))


def test_damped_pinv_floor_and_errors():
    J = np.zeros((2, 3))
    assert not jf.damped_pinv(J).any()  # all singular values under the floor
    full = np.array([[2.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    assert np.allclose(jf.damped_pinv(full, damping=0.0), np.linalg.pinv(full))
    with pytest.raises(InputError, match="form"):
        jf.null_space_absolute_pose(np.eye(6, 3), np.eye(6, 3), np.zeros(3), quat.IDENTITY, np.zeros(3), form="x")
