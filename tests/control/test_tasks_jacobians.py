"""Every task's Jacobian is the derivative of its error (central finite differences along
random velocities, fixed and floating base), and its feed-forward map is exact."""

import numpy as np
import pytest

from tpgmm_wbc.control import (
    ComTask,
    ControlModel,
    FramePoseTask,
    OrientationTask,
    PositionTask,
    PostureTask,
    RelativePoseTask,
)
from tpgmm_wbc.robots import load_robot

STEP = 1e-6


def _tasks():
    return {
        "pose": FramePoseTask("left_tool"),
        "relative": RelativePoseTask("left_tool", "right_tool"),
        "position": PositionTask("right_hand"),
        "orientation": OrientationTask("left_hand"),
        "posture": PostureTask(["torso_1_joint", "arm_left_4_joint", "arm_right_2_joint"]),
        "com": ComTask(),
    }


@pytest.fixture(scope="module", params=["fixed", "floating"])
def model(request):
    return ControlModel(load_robot("talos", base=request.param))


def _error(task, model, q):
    model.update(q)
    task.compute(model, 0.002)
    return task.error.copy()


@pytest.mark.parametrize("name", list(_tasks()))
def test_jacobian_matches_finite_differences(model, name):
    task = _tasks()[name]
    rng = np.random.default_rng(5)
    robot = model.robot
    q0 = robot.random_configuration(rng, base_spread=0.3)
    model.update(q0)
    task.bind(model)
    task.set_target_from_configuration(model)
    # move away from the target so that the error (and its log's Jacobian) is not trivial
    q = model.integrate(q0, rng.normal(size=model.nv) * 0.2, 1.0)
    worst = 0.0
    for _ in range(3):
        v = rng.normal(size=model.nv)
        model.update(q)
        J, _ = task.compute(model, 0.002)
        predicted = J @ v
        numeric = (
            _error(task, model, model.integrate(q, v, STEP)) - _error(task, model, model.integrate(q, v, -STEP))
        ) / (2 * STEP)
        worst = max(worst, np.abs(predicted - numeric).max() / max(1.0, np.abs(numeric).max()))
    assert worst < 1e-6, worst
    assert np.abs(_error(task, model, q)).max() > 1e-3


@pytest.mark.parametrize("name", ["pose", "orientation", "relative"])
def test_feedforward_map_turns_a_frame_velocity_into_the_error_rate(model, name):
    """With gain 0, b = M xi: moving the robot with a v whose frame velocity is xi changes the
    error at rate b (so the QP tracks xi exactly when it can)."""
    task = _tasks()[name]
    rng = np.random.default_rng(6)
    q0 = model.robot.random_configuration(rng, base_spread=0.3)
    model.update(q0)
    task.bind(model)
    task.set_target_from_configuration(model)
    q = model.integrate(q0, rng.normal(size=model.nv) * 0.2, 1.0)
    model.update(q)
    v = rng.normal(size=model.nv)
    if name == "relative":
        # velocity of the frame relative to the root, in root axes
        root = model.frame(task.root)
        frame = model.frame(task.frame)
        R_r = model.frame_rotation(root)
        Jf, Jr = model.frame_jacobian(frame), model.frame_jacobian(root)
        p_rel = model.frame_position(frame) - model.frame_position(root)
        omega_r = Jr[3:] @ v
        linear = R_r.T @ (Jf[:3] @ v - Jr[:3] @ v - np.cross(omega_r, p_rel))
        angular = R_r.T @ (Jf[3:] @ v - omega_r)
        xi = np.concatenate([linear, angular])
    else:
        J_world = model.frame_jacobian(model.frame(task.frame))
        xi = (J_world @ v)[3:] if name == "orientation" else J_world @ v
    task.gain = 0.0
    task.set_feedforward(xi)
    J, b = task.compute(model, 0.002)
    assert np.abs(J @ v - b).max() < 1e-9 * max(1.0, np.abs(b).max())
    task.set_feedforward(None)
