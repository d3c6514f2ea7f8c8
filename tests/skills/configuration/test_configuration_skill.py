"""The configuration-space skill in the QP (thesis ch. 5): one joint task carries the product
of the frames' candidates; with the task's gain at 1/tick one QP step lands on it."""

import numpy as np
import pytest

from tpgmm_wbc.control import Controller, PostureTask
from tpgmm_wbc.learning.gmr import FixedGMR, gmr
from tpgmm_wbc.skills import apply
from tpgmm_wbc.skills.configuration import ConfigurationSkill

DT = 0.002


def _controller(robot, joints):
    task = PostureTask(joints, gain=1.0 / DT, name="configuration")
    return task, Controller(robot, [task], [], dt=DT, solver="daqp", damping=1e-12)


def test_one_qp_step_lands_on_the_product(g1, learned):
    joints, demos, model = learned
    task, controller = _controller(g1, joints)
    skill = ConfigurationSkill(model, *demos[2].object_pose)
    q = demos[2].q[30]
    controller.model.update(q)
    skill.start(controller.model)
    commands = skill.update(1.4, DT, controller.model)
    apply(commands["configuration"], task)
    result = controller.solve(q)
    assert result.ok, result.message
    columns = [g1.joint_names.index(j) for j in joints]
    reached = q[columns] + result.velocity[columns] * DT
    velocity = commands["configuration"].feedforward
    # the product's mean, plus one tick of its own rate (the feed-forward)
    assert np.abs(reached - (skill.last.mean + velocity * DT)).max() < 1e-9
    # and that mean is the information-weighted combination of the candidates
    precision = sum(skill.last.precisions)
    combined = np.linalg.solve(
        precision + 1e-9 * np.eye(len(joints)), sum(p @ m for p, m in zip(skill.last.precisions, skill.last.means))
    )
    assert np.abs(combined - skill.last.mean).max() < 1e-8


def test_the_skill_clock_is_clamped_to_the_demonstrations(g1, learned):
    _, demos, model = learned
    skill = ConfigurationSkill(model, *demos[0].object_pose, delay=0.5)
    assert skill.clock(0.2) == 0.0 and skill.clock(1.0) == pytest.approx(0.5)
    assert skill.clock(100.0) == model.duration


def test_fixed_gmr_equals_gmr(learned):
    model = learned[2].tpgmm
    t = np.linspace(-0.5, 3.5, 17)[:, None]
    for means, covariances in zip(model.means, model.covariances):
        a = FixedGMR(model.priors, means, covariances, [0])(t)
        b = gmr(model.priors, means, covariances, t, [0])
        assert np.abs(a.mean - b.mean).max() <= 1e-12 * max(1.0, np.abs(b.mean).max())
        assert np.abs(a.covariance - b.covariance).max() <= 1e-12 * max(1.0, np.abs(b.covariance).max())
