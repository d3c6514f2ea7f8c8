"""Learning priorities (thesis §6.2, (6.9)) on the planar 3-link arm of §6.3.4: data of a
known strict hierarchy, projected into both candidates, vary least in the demonstrated one."""

import numpy as np
import pytest

from tpgmm_wbc.control import Controller, HierarchyBlend, HierarchyTask, OrientationTask, PositionTask, SelectionTask
from tpgmm_wbc.errors import InputError
from tpgmm_wbc.robots import load_robot
from tpgmm_wbc.skills.priorities import PriorityData, candidate_matrix, learn, project

DT = 0.01
SHOULDER = 1.3  # m (robots/planar_3link.yaml)
Q_INIT = np.array([np.pi / 2 + 0.5, -1.0, -np.pi / 2 + 0.5])
HEIGHT_FIRST, ORIENTATION_FIRST = (0, 1), (1, 0)  # task 0: height, task 1: pointing down


def _tasks():
    position, orientation = PositionTask("tool", gain=5.0), OrientationTask("tool", gain=5.0)
    orientation.set_target(np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]))  # x along -z
    return position, [SelectionTask(position, [2], name="height"), SelectionTask(orientation, [1], name="pointing")]


def _demonstrate(order, seconds=6.0):
    """The arm driven by one strict hierarchy while the height reference ramps from 0.3 m to
    0.9 m above the shoulder (past what pointing down reaches, 0.6 m); records the tasks'
    Jacobians and tracking errors ``x^O - x`` every tick."""
    robot = load_robot("planar_3link")
    position, tasks = _tasks()
    hierarchy = HierarchyTask([tasks[k] for k in order], precision=1.0, damping=0.05)
    controller = Controller(robot, HierarchyBlend([hierarchy]), [], dt=DT, damping=1e-6)
    q = Q_INIT.copy()
    times, jacobians, rates = [], [], []
    for k in range(int(seconds / DT)):
        t = k * DT
        position.set_target([0.0, 0.0, SHOULDER + 0.3 + 0.6 * t / seconds])
        result = controller.solve(q)
        rows = [task.compute(controller.model, DT)[0].copy() for task in tasks]
        times.append(t)
        jacobians.append(np.vstack(rows))
        rates.append(-np.concatenate([task.error for task in tasks]))
        q = controller.integrate(q, result.velocity)
    return PriorityData(np.array(times), np.array(jacobians), np.array(rates), (1, 1))


@pytest.fixture(scope="module")
def demos():
    return {name: _demonstrate(order) for name, order in (("height", HEIGHT_FIRST), ("orientation", ORIENTATION_FIRST))}


def test_the_demonstrated_hierarchy_has_the_smaller_projected_covariance(demos):
    """Measured (undamped projection): height first demonstrated, log det -12.3 (height first)
    against -8.1 (orientation first); orientation first demonstrated, -9.4 against +20.5 (the
    height-first projection of that data diverges near the links-straight singularity)."""
    for name, demonstrated in (("height", 0), ("orientation", 1)):
        model = learn([demos[name]], [HEIGHT_FIRST, ORIENTATION_FIRST])
        log_det = model.log_determinants()
        assert model.ranking()[0] == demonstrated, (name, log_det)
        assert log_det[demonstrated] < log_det[1 - demonstrated] - 2.0, (name, log_det)  # e^2: clearly apart
        # the demonstrated primary task's block: first in its candidate, second in the other
        (_, sigma_d), (_, sigma_o) = model.gaussians()[demonstrated], model.gaussians()[1 - demonstrated]
        assert sigma_d[0, 0] < sigma_o[1, 1]


def test_projection_is_the_strict_task_space_effect(demos):
    """(6.2), (6.4): the primary block of J_bar A_j xi is the primary's own rate."""
    data = demos["height"]
    height_first, orientation_first = project(data, [HEIGHT_FIRST, ORIENTATION_FIRST])
    assert np.abs(height_first[:, 0] - data.rates[:, 0]).max() < 1e-9
    assert np.abs(orientation_first[:, 0] - data.rates[:, 1]).max() < 1e-9
    A = candidate_matrix(data.jacobians[10], data.sizes, HEIGHT_FIRST)
    assert A.shape == (3, 2)


def test_bad_inputs_are_named(demos):
    with pytest.raises(InputError, match="order"):
        project(demos["height"], [(0, 0)])
    with pytest.raises(InputError, match="orders"):
        learn([demos["height"]], [HEIGHT_FIRST])
    with pytest.raises(InputError, match="demos"):
        learn([], [HEIGHT_FIRST, ORIENTATION_FIRST])


def test_per_task_covariances_are_the_learned_task_blocks(demos):
    """K = 1: the per-task covariance of a candidate is the blocks of its data's covariance
    (the maximum-likelihood covariance with that structure), the cross-task blocks zero."""
    from tpgmm_wbc.skills.priorities import per_task
    from tpgmm_wbc.skills.priorities.learning import REG

    data = demos["height"]
    model = learn([data], [HEIGHT_FIRST, ORIENTATION_FIRST])
    for (_, full), (_, blocks), x in zip(
        model.gaussians(), model.gaussians(covariance="per_task"), project(data, [HEIGHT_FIRST, ORIENTATION_FIRST])
    ):
        sample = np.cov(x.T, bias=True) + REG * np.eye(2)
        assert abs(full[0, 1]) > 1e-3 * np.sqrt(full[0, 0] * full[1, 1])  # the tasks are correlated
        assert np.allclose(np.diag(blocks), np.diag(sample), rtol=1e-9, atol=1e-15)
        assert blocks[0, 1] == blocks[1, 0] == 0.0
        assert np.array_equal(per_task(full, (1, 1)), blocks)


def test_per_task_needs_the_tasks_sizes_and_a_known_option(demos):
    from tpgmm_wbc.skills.priorities import PriorityModel

    model = learn([demos["height"]], [HEIGHT_FIRST, ORIENTATION_FIRST])
    with pytest.raises(InputError, match="covariance"):
        model.gaussians(covariance="diagonal")
    anonymous = PriorityModel(model.tpgmm, model.orders, model.with_time)
    with pytest.raises(InputError, match="covariance"):
        anonymous.gaussians(covariance="per_task")
    with pytest.raises(InputError, match="sizes"):
        PriorityModel(model.tpgmm, model.orders, model.with_time, sizes=(1, 2))
