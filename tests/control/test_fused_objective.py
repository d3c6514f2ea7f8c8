"""The fused (compiled) IK tick against the reference numpy path.

The soft priorities' objective is assembled either by the compiled per-task kernels
(``Objective(fused=True)``, the controller's default) or by stacking every task's weighted
rows and one product (``fused=False``, the reference). Both must give the same QP: H and c
to 1e-12 relative to their largest entry, and the controller the same velocity to 1e-9
rad/s, on Talos and G1, fixed and floating base, with unit, full and world-axes weights,
gains, feed-forward and LM damping, and a user-written task through the generic path. The
compiled limits and fast-path test are compared with their numpy versions.
"""

import numpy as np
import pytest

from tpgmm_wbc.control import (
    ConfigurationLimit,
    Controller,
    ControlModel,
    FramePoseTask,
    OrientationTask,
    PositionTask,
    PostureTask,
    Task,
)
from tpgmm_wbc.control.priorities.context import Objective
from tpgmm_wbc.control.solvers.daqp_solver import DaqpSolver
from tpgmm_wbc.control.solvers.fast_path_kernels import accept_within_bounds
from tpgmm_wbc.geometry import quaternion as Q
from tpgmm_wbc.robots import load_robot

DT = 0.002
CASES = [(name, base) for name in ("talos", "g1") for base in ("fixed", "floating")]


@pytest.fixture(scope="module", params=CASES, ids=[f"{n}-{b}" for n, b in CASES])
def robot(request):
    name, base = request.param
    return load_robot(name, base=base)


def _spd(rng, m, scale=1.0):
    a = rng.normal(size=(m, m))
    return scale * (a @ a.T + m * np.eye(m))


class CubicJointTask(Task):
    """A user task (generic path): ``e = q_0^3 - 0.1`` on the first joint, J its derivative."""

    def bind(self, model):
        super().bind(model)
        self._iq, self._iv = model.n_base_q, model.n_base_v

    def _evaluate(self, model):
        x = model.q[self._iq]
        self.error[0] = x**3 - 0.1
        self.jacobian[:] = 0.0
        self.jacobian[0, self._iv] = 3.0 * x * x
        return None


def _tasks(rng, kind):
    """The benchmark's tasks (unit hand weights) or every option of the built-in tasks."""
    if kind == "unit":
        return [FramePoseTask("left_hand"), FramePoseTask("right_hand"), PostureTask(weight=1e-6)]
    left = FramePoseTask("left_hand", weight=_spd(rng, 6), gain=200.0, lm_damping=1e-3)
    right = FramePoseTask("right_hand", weight=np.array([1.0, 2.0, 3.0, 0.5, 0.25, 0.125]), weight_axes="world")
    right.set_feedforward(rng.normal(size=6) * 0.1)
    posture = PostureTask(weight=1e-3, gain=50.0, lm_damping=1e-2)
    return [left, right, posture, CubicJointTask(1, weight=0.3)]


def _set_targets(rng, model, tasks, posture_target):
    for task in tasks:
        if isinstance(task, FramePoseTask):
            task.set_target_from_configuration(model)
            pose = task.target.copy()
            pose[4:] += rng.normal(size=3) * 0.03
            quat = Q.normalize(pose[:4] + rng.normal(size=4) * 0.05)
            task.set_target(pose[4:], quat)
        elif isinstance(task, PostureTask):
            task.set_target(posture_target)
            if task.gain is not None:
                task.set_feedforward(rng.normal(size=task.dim) * 0.01)


@pytest.mark.parametrize("kind", ["unit", "full"])
def test_fused_objective_equals_the_reference(robot, kind):
    """The fused objective on the compiled model (placement, body Jacobian and term in one
    call per pose task) against the reference objective on a reference model (Pinocchio's
    frame Jacobians), the same tasks (the frames have the same handles in both models)."""
    rng = np.random.default_rng(17)
    tasks = _tasks(rng, kind)
    controller = Controller(robot, tasks, [ConfigurationLimit()], dt=DT)
    model = controller.model
    fused = controller.priority._objective
    assert fused.fused and model.compiled_jacobians
    reference_model = ControlModel(robot)
    reference_model.compiled_jacobians = False
    for task in tasks:
        if isinstance(task, FramePoseTask):
            assert reference_model.frame(task.frame) == model.frame(task.frame)
    reference = Objective(tasks, model.nv, fuse_constant=True, fused=False)
    for trial in range(8):
        q = robot.random_configuration(rng, base_spread=0.5) if trial else robot.home.copy()
        model.update(q)
        _set_targets(rng, model, tasks, q[model.n_base_q :] + rng.normal(size=model.nv - model.n_base_v) * 0.02)
        if trial == 1:  # a target at the frame (zero error: jlog is the identity there)
            tasks[0].set_target_from_configuration(model)
        model._computed = False  # a fresh update: the fused pass places the frames itself
        model.update(q)
        reference_model.update(q)
        H1, c1 = (a.copy() for a in fused.assemble(model, DT, 1e-12))
        errors1 = [t.error.copy() for t in tasks]
        H0, c0 = (a.copy() for a in reference.assemble(reference_model, DT, 1e-12))
        assert np.abs(H1 - H0).max() <= 1e-12 * np.abs(H0).max()
        assert np.abs(c1 - c0).max() <= 1e-12 * np.abs(c0).max()
        assert np.array_equal(H1, H1.T)
        for task, error in zip(tasks, errors1):  # the tasks' errors are refreshed alike
            np.testing.assert_allclose(task.error, error, rtol=0, atol=1e-15)
        for task in tasks[:2]:  # the model's frames after the fused pass: the reference's
            handle = task._handle
            assert np.abs(model.frame_pose(handle) - reference_model.frame_pose(handle)).max() <= 4.5e-16
            assert (
                np.abs(model.frame_jacobian_local(handle) - reference_model.frame_jacobian_local(handle)).max() < 1e-13
            )


@pytest.mark.parametrize("weight_axes", ["world", "target"])
def test_fused_position_and_orientation_terms_equal_the_reference(robot, weight_axes):
    """The sweeping stack's tasks (a position and an orientation task per hand, learned full
    weights from covariances, gains, feed-forwards, LM damping): the compiled terms
    (objective_kernels.position_term, orientation_term) against the reference rows."""
    rng = np.random.default_rng(23)
    left = [PositionTask("left_hand", gain=50.0), OrientationTask("left_hand", weight_axes=weight_axes, gain=50.0)]
    right = [PositionTask("right_hand", lm_damping=1e-3), OrientationTask("right_hand", weight_axes=weight_axes)]
    tasks = left + right + [PostureTask(weight=1e-3)]
    controller = Controller(robot, tasks, [ConfigurationLimit()], dt=DT)
    model = controller.model
    fused = controller.priority._objective
    reference = Objective(tasks, model.nv, fuse_constant=True, fused=False)
    for trial in range(6):
        q = robot.random_configuration(rng, base_spread=0.5) if trial else robot.home.copy()
        model.update(q)
        for task in tasks:
            task.set_target_from_configuration(model)
        for task in tasks[:4]:
            if trial == 1 and task is tasks[1]:
                continue  # a zero orientation error (jlog the identity there)
            if isinstance(task, PositionTask):
                task.set_target(task.target + rng.normal(size=3) * 0.03)
            else:
                task.set_target(Q.normalize(task.target[:4] + rng.normal(size=4) * 0.05))
            task.set_weight_from_covariance(_spd(rng, 3, 1e-3), scale=rng.uniform(0.5, 2.0))
            if trial % 2 == 0:
                task.set_feedforward(rng.normal(size=3) * 0.1)
        H1, c1 = (a.copy() for a in fused.assemble(model, DT, 1e-12))
        errors1 = [t.error.copy() for t in tasks]
        H0, c0 = (a.copy() for a in reference.assemble(model, DT, 1e-12))
        assert np.abs(H1 - H0).max() <= 1e-12 * np.abs(H0).max()
        assert np.abs(c1 - c0).max() <= 1e-12 * np.abs(c0).max()
        assert np.array_equal(H1, H1.T)
        for task, error in zip(tasks, errors1):
            np.testing.assert_allclose(task.error, error, rtol=0, atol=1e-15)


def test_fused_controller_velocity_equals_the_reference(robot):
    """Two controllers, fused and reference, on the same moving targets for 60 ticks, both
    solved at the reference's configuration (the QP's conditioning would otherwise let the
    two trajectories drift apart by the rounding's amplification, not by a difference)."""
    runs = []
    for fused in (True, False):
        tasks = _tasks(np.random.default_rng(1), "full")
        controller = Controller(robot, tasks, [ConfigurationLimit()], dt=DT, fused=fused)
        controller.model.update(robot.home)
        for task in tasks:
            if isinstance(task, (FramePoseTask, PostureTask)):
                task.set_target_from_configuration(controller.model)
        runs.append((controller, tasks))
    starts = [t.target.copy() for t in runs[0][1][:2]]
    q = robot.home.copy()
    for k in range(60):
        offset = 0.04 * np.array([0.0, np.sin(0.1 * k), 1.0 - np.cos(0.1 * k)])
        velocities = []
        for controller, tasks in runs:
            for task, start in zip(tasks[:2], starts):
                pose = start.copy()
                pose[4:] += offset
                task.set_target_pose(pose)
            result = controller.solve(q)
            assert result.ok, result.message
            velocities.append(result.velocity)
        assert np.abs(velocities[0] - velocities[1]).max() < 1e-9
        q = runs[1][0].integrate(q, velocities[1])


def test_compiled_position_bounds_equal_numpy(robot):
    rng = np.random.default_rng(2)
    controller = Controller(robot, [PostureTask()], [ConfigurationLimit(gain=0.9, margin=0.01)], dt=DT)
    model, limit = controller.model, controller.limits[0]
    out = [np.full(model.nv, 7.0) for _ in range(4)]
    for _ in range(5):
        model.update(robot.random_configuration(rng, base_spread=0.5))
        limit.compiled = True
        limit.assign_bounds(model, DT, out[0], out[1])
        limit.compiled = False
        limit.assign_bounds(model, DT, out[2], out[3])
        assert np.array_equal(out[0], out[2]) and np.array_equal(out[1], out[3])
    limit.compiled = True


def _numpy_accept(x, lower, upper, tolerance=1e-9):
    """QPSolver's numpy test of the unconstrained optimum (x = -solution of H x = c)."""
    x = -x
    if not (lower <= x).all():
        if not (lower - tolerance <= x).all():
            return None
        np.maximum(x, lower, out=x)
    if not (x <= upper).all():
        if not (x <= upper + tolerance).all():
            return None
        np.minimum(x, upper, out=x)
    return x


def test_compiled_fast_path_test_equals_numpy():
    rng = np.random.default_rng(4)
    for trial in range(300):
        n = 8
        lower, upper = -rng.uniform(0, 1, n), rng.uniform(0, 1, n)
        lower[0], upper[1] = -np.inf, np.inf
        x = rng.normal(size=n) * (0.3 if trial % 2 else 1.0)
        if trial % 3 == 0:  # within the tolerance of a bound
            x[2] = -(upper[2] + 5e-10 * (1 if trial % 6 else -1))
        if trial == 7:
            x[4] = np.nan
        expected = _numpy_accept(x.copy(), lower, upper)
        got = x.copy()
        accepted = accept_within_bounds(got, lower, upper, True, 1e-9)
        assert accepted == (expected is not None)
        if accepted:
            assert np.array_equal(got, expected)


def test_compiled_unconstrained_optimum_equals_dposv():
    """The compiled fast path (decoupled rows by division, Cholesky of the coupled block)
    gives dposv's optimum to 1e-12 relative, accepts and rejects alike, and rejects an H
    that is not positive definite (a zero or negative pivot, decoupled or coupled). The box
    active set that follows a violated bound is off here (tests/control/test_fast_path.py)."""
    solver = DaqpSolver(box_active_set=False)
    reference = DaqpSolver()
    reference.compiled = False
    rng = np.random.default_rng(12)
    accepted = 0
    for trial in range(200):
        n = 12
        a = rng.normal(size=(5, n))
        a[:, 7:] = 0.0  # decoupled coordinates: only the diagonal term below weighs them
        H = a.T @ a + np.diag(rng.uniform(0.1, 1.0, n))
        c = rng.normal(size=n)
        if trial % 50 == 1:
            H[8, 8] = 0.0 if trial % 100 == 1 else -1.0  # a decoupled zero / negative pivot
        if trial % 50 == 2:
            H[:7, :7] -= 10.0 * np.eye(7)  # an indefinite coupled block
        bound = rng.uniform(0.5, 20.0)
        lower, upper = np.full(n, -bound), np.full(n, bound)
        x, expected = solver._unconstrained(H, c, lower, upper), reference._unconstrained(H, c, lower, upper)
        assert (x is None) == (expected is None)
        if x is not None:
            accepted += 1
            assert np.abs(x - expected).max() <= 1e-12 * np.abs(expected).max()
        free, free_reference = solver._unconstrained(H, c, None, None), reference._unconstrained(H, c, None, None)
        assert (free is None) == (free_reference is None)
    assert 20 < accepted < 190
    # an optimum 1e-12 past a bound is clipped onto it; one 0.1 past it is rejected
    H, c = np.eye(3), np.array([-1.0 - 1e-12, 0.5, 0.0])
    assert np.array_equal(solver._unconstrained(H, c, np.full(3, -1.0), np.ones(3)), [1.0, -0.5, 0.0])
    assert solver._unconstrained(H, c, np.full(3, -1.0), np.full(3, 0.9)) is None


def test_frame_placement_quaternion_is_pinocchios():
    """place_frame's quaternion is SE3ToXYZQUAT's (Eigen's conversion) to one ulp, in every
    branch (trace > 0, and each largest diagonal entry near a half turn)."""
    import pinocchio as pin

    from tpgmm_wbc.control.kinematics_kernels import place_frame

    rng = np.random.default_rng(6)
    pose, rotation, position = np.zeros(7), np.zeros((3, 3)), np.zeros(3)
    axes = [np.zeros(3)] + [np.pi * np.eye(3)[i] for i in range(3)]
    for k in range(400):
        placement = pin.SE3(pin.exp3(axes[k % 4] + rng.normal(size=3) * 0.3), rng.normal(size=3))
        place_frame(placement.homogeneous, pose, rotation, position)
        reference = pin.SE3ToXYZQUAT(placement)[[6, 3, 4, 5, 0, 1, 2]]
        assert np.abs(pose - reference).max() <= 4.5e-16
        assert np.array_equal(rotation, placement.rotation) and np.array_equal(position, placement.translation)
