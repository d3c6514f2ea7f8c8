"""ControlModel's floating-base Jacobians equal Pinocchio's frame Jacobian with its base
columns re-expressed for the canonical velocity (base linear velocity in world axes):
``J = J_pin T(q)`` (:meth:`JointMap.jacobian_from_pinocchio`), to 1e-12."""

import numpy as np
import pinocchio as pin
import pytest

from tpgmm_wbc.control import ControlModel
from tpgmm_wbc.robots import load_robot


@pytest.fixture(scope="module", params=["talos", "g1"])
def robot(request):
    return load_robot(request.param, base="floating")


def _reference(robot, q, name, frame):
    """Pinocchio's frame Jacobian (6, pin_nv) at q, columns mapped to canonical v (6, nv)."""
    model, data = robot.pin_model, robot.pin_model.createData()
    pin.computeJointJacobians(model, data, robot.joint_map.to_pinocchio_q(q))
    pin.updateFramePlacements(model, data)
    jac = pin.getFrameJacobian(model, data, model.getFrameId(name), frame)
    return robot.joint_map.jacobian_from_pinocchio(q, jac)


def test_floating_frame_jacobians_equal_pinocchio_with_canonical_base_columns(robot):
    control = ControlModel(robot)
    names = robot.frame_names[:4] + robot.link_names[-1:]
    handles = [control.frame(name) for name in names]
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = robot.random_configuration(rng, base_spread=1.0)
        control.update(q)
        for name, handle in zip(names, handles):
            world = _reference(robot, q, name, pin.LOCAL_WORLD_ALIGNED)
            local = _reference(robot, q, name, pin.LOCAL)
            assert np.abs(control.frame_jacobian(handle) - world).max() < 1e-12
            assert np.abs(control.frame_jacobian_local(handle) - local).max() < 1e-12
            # the world-aligned base linear block is the identity (R_b R_b^T)
            np.testing.assert_allclose(
                control.frame_jacobian(handle)[:, :3], np.vstack([np.eye(3), np.zeros((3, 3))]), atol=1e-12
            )


@pytest.mark.parametrize("base", ["fixed", "floating"])
@pytest.mark.parametrize("name", ["talos", "g1"])
def test_compiled_body_jacobians_equal_pinocchios_frame_jacobian(name, base):
    """The compiled body Jacobian (from data.J and the placement) equals the reference path
    (pin.getFrameJacobian(LOCAL) and a gather) to 1e-13, on every frame kind, including a
    frame whose support misses most joints (a foot) and after the CoM Jacobian's update."""
    robot = load_robot(name, base=base)
    compiled, reference = ControlModel(robot), ControlModel(robot)
    reference.compiled_jacobians = False
    names = robot.frame_names + robot.link_names[-1:]
    handles = [(compiled.frame(n), reference.frame(n)) for n in names]
    rng = np.random.default_rng(11)
    for trial in range(6):
        q = robot.random_configuration(rng, base_spread=1.0)
        compiled.update(q)
        reference.update(q)
        if trial % 2:
            compiled.com_jacobian()
        for a, b in handles:
            got, expected = compiled.frame_jacobian_local(a), reference.frame_jacobian_local(b)
            assert np.abs(got - expected).max() < 1e-13


@pytest.mark.parametrize("base", ["fixed", "floating"])
@pytest.mark.parametrize("name", ["talos", "g1"])
def test_compiled_body_jacobian_is_the_derivative_of_the_frame_pose(name, base):
    """Central differences of the frame pose along a canonical velocity, ``log(T(q)^-1
    T(q + v h)) / h`` (the body twist), equal the compiled body Jacobian times v."""
    from tpgmm_wbc.geometry import se3

    robot = load_robot(name, base=base)
    model = ControlModel(robot)
    handles = [model.frame(n) for n in robot.frame_names[:4]]
    rng = np.random.default_rng(13)
    h = 1e-6
    for _ in range(3):
        q = robot.random_configuration(rng, base_spread=0.5)
        v = rng.normal(size=model.nv)
        model.update(q)
        poses = {k: model.frame_pose(k).copy() for k in handles}
        jacobians = {k: model.frame_jacobian_local(k).copy() for k in handles}
        moved = {}
        for sign in (1.0, -1.0):
            model.update(model.integrate(q, sign * v, h))
            moved[sign] = {k: model.frame_pose(k).copy() for k in handles}
        for k in handles:
            plus = se3.log(se3.inverse_multiply(poses[k], moved[1.0][k]))
            minus = se3.log(se3.inverse_multiply(poses[k], moved[-1.0][k]))
            twist = (plus - minus) / (2 * h)
            assert np.abs(twist - jacobians[k] @ v).max() < 1e-6 * max(1.0, np.abs(twist).max())
