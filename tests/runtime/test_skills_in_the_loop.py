"""Skills in the control loop (stage 4) and in stack files: a stack file names the bimanual
skill and its model file; the loop feeds the skill's commands to the named tasks, and a
failing skill holds the robot with a reason naming it."""

import numpy as np
import pytest

from tpgmm_wbc.control.stack import StackFileError
from tpgmm_wbc.geometry import quaternion as Q
from tpgmm_wbc.learning.demonstration import Dataset
from tpgmm_wbc.learning.storage import save_model
from tpgmm_wbc.learning.tpgmm import TPGMM
from tpgmm_wbc.robots import load_robot
from tpgmm_wbc.runtime import ControlLoop, KinematicPlant, TickStatus, load_stack
from tpgmm_wbc.skills import BimanualSkill, Skill, TaskCommand
from tpgmm_wbc.skills.bimanual import layout

OBJECT_POSITION, OBJECT_ORIENTATION = np.array([0.6, 0.0, 0.3]), Q.exp(np.array([0.0, 0.0, 0.1]))
HANDS = [
    {"name": "lp", "type": "position", "frame": "left_tool", "gain": 50.0, "weight": 10.0},
    {"name": "lo", "type": "orientation", "frame": "left_tool", "weight_axes": "world", "gain": 50.0},
    {"name": "rp", "type": "position", "frame": "right_tool", "gain": 50.0, "weight": 10.0},
    {"name": "ro", "type": "orientation", "frame": "right_tool", "gain": 50.0},
    {"name": "posture", "type": "posture", "gain": 1.0, "weight": 1e-3},
]


@pytest.fixture(scope="module")
def talos():
    return load_robot("talos", base="fixed")


@pytest.fixture(scope="module")
def model_file(tmp_path_factory, talos):
    """A 15-D bimanual model (P = 2) of both hands moving around their home poses."""
    from tpgmm_wbc.control import ControlModel

    kin = ControlModel(talos)
    kin.update(talos.home)
    home = {side: kin.frame_pose(kin.frame(f"{side}_tool")).copy() for side in ("left", "right")}
    t = np.arange(0.0, 2.0, 0.02)
    demos = []
    for k, phase in enumerate((0.0, 0.4, 0.8)):
        shift = np.column_stack([0.03 * np.sin(t + phase), 0.02 * np.cos(t), 0.01 * np.sin(2 * t) + 0.002 * k])
        turn = Q.exp(np.column_stack([0.05 * np.sin(t + phase), 0.0 * t, 0.05 * np.cos(t)]))
        poses = [(home[s][4:] + shift, Q.multiply(turn, home[s][:4])) for s in ("left", "right")]
        demos.append(layout.attractor_demonstration(t, *poses[0], *poses[1], OBJECT_POSITION, OBJECT_ORIENTATION))
    model = TPGMM.fit(Dataset(demos).local_data(), 3, reg=1e-4, seed=0)
    path = tmp_path_factory.mktemp("skill") / "bimanual.npz"
    save_model(path, model)
    return path


TASKS = {"left": ["lp", "lo"], "right": ["rp", "ro"]}


def _content(model_file, **skill):
    skill.setdefault("tasks", TASKS)
    entry = {
        "type": "bimanual",
        "model": str(model_file),
        "object": {"position": OBJECT_POSITION.tolist(), "orientation": OBJECT_ORIENTATION.tolist()},
        **skill,
    }
    return {"robot": "talos", "base": "fixed", "tick": 0.002, "tasks": HANDS, "skills": [entry]}


def test_a_stack_file_names_the_skill_and_the_loop_feeds_its_commands(talos, model_file):
    stack = load_stack(_content(model_file, delay=0.1), robot=talos)
    (skill,) = stack.skills
    assert isinstance(skill, BimanualSkill) and skill.delay == 0.1
    assert skill.task_names == ("lp", "lo", "rp", "ro")
    # the same skill built in Python gives the same commands for the same measured state
    reference = BimanualSkill(
        TPGMM(skill.model.priors, skill.model.means, skill.model.covariances),
        OBJECT_POSITION,
        OBJECT_ORIENTATION,
        delay=0.1,
        tasks={side: tuple(names) for side, names in TASKS.items()},
    )
    from tpgmm_wbc.control import ControlModel

    loop = ControlLoop(stack, KinematicPlant(stack), timing=True)
    loop.start()
    kin = ControlModel(talos)
    reference.start(kin)
    for _ in range(80):  # in lockstep: the reference sees the state the loop measures
        kin.update(loop.plant.state()[0])
        expected = reference.update(loop.elapsed, loop.dt, kin)
        report = loop.tick()
        assert report.status is TickStatus.OK, report.reason
        for name, command in expected.items():
            task = stack.task(name)
            ours = task.target if task.target.shape == (3,) else task.target[:4]
            np.testing.assert_allclose(ours, command.target, atol=1e-12)
            np.testing.assert_allclose(task.feedforward, command.feedforward, atol=1e-12)
    assert reference.last["t"] == pytest.approx(loop.time - 0.1) and loop.time > 0.1
    assert loop.last.timing.models > 0  # the skill runs in the loop's model stage
    # world-axes orientation covariance: as given for the world-axes task, rotated for the other
    left_cov = expected["lo"].covariance
    np.testing.assert_allclose(stack.task("lo").weight, np.linalg.inv(left_cov), rtol=1e-8)
    R = Q.to_matrix(expected["ro"].target)
    right_cov = expected["ro"].covariance
    np.testing.assert_allclose(stack.task("ro").weight, R.T @ np.linalg.inv(right_cov) @ R, rtol=1e-8)


def test_bad_skill_entries_are_named(talos, model_file, tmp_path):
    with pytest.raises(StackFileError) as info:
        load_stack(_content(model_file, tasks={"left": ["lp", "posture"]}), robot=talos)
    assert info.value.key == "skills[0].tasks" and "orientation task" in info.value.expected
    with pytest.raises(StackFileError) as info:
        load_stack(_content(model_file, gain=3.0), robot=talos)
    assert info.value.key == "skills[0].gain"
    with pytest.raises(StackFileError) as info:
        load_stack(_content(tmp_path / "none.npz"), robot=talos)
    assert info.value.key == "skills[0].model" and "TP-GMM file" in info.value.expected
    content = _content(model_file)
    content["skills"][0]["type"] = "juggling"
    with pytest.raises(StackFileError, match="bimanual") as info:
        load_stack(content, robot=talos)
    assert info.value.key == "skills[0].type"
    from tpgmm_wbc.control.stack import build_stack

    with pytest.raises(StackFileError, match="load_stack"):  # the control room alone reads no skills
        build_stack(_content(model_file), robot=talos)


class _Faulty(Skill):
    name = "faulty"
    task_names = ("lp",)

    def __init__(self):
        self.mode = "ok"

    def update(self, time, dt, model):
        if self.mode == "raise":
            raise RuntimeError("sensor lost")
        value = np.nan if self.mode == "nan" else 0.0
        return {"lp": TaskCommand(feedforward=np.array([value, 0.0, 0.0]))}


def test_a_failing_skill_holds_the_robot_and_says_why(talos):
    stack = load_stack({"robot": "talos", "base": "fixed", "tick": 0.002, "tasks": HANDS}, robot=talos)
    skill = _Faulty()
    loop = ControlLoop(stack, KinematicPlant(stack), skills=[skill])
    assert loop.run(5) == []
    skill.mode = "raise"
    report = loop.tick()
    assert report.status is TickStatus.HOLD_MODEL and "faulty" in report.reason and "sensor lost" in report.reason
    skill.mode = "nan"
    report = loop.tick()
    assert report.status is TickStatus.HOLD_MODEL and "task lp" in report.reason and "non-finite" in report.reason
    skill.mode = "ok"
    assert loop.tick().status is TickStatus.OK
    nowhere = _Faulty()
    nowhere.task_names = ("no_such_task",)
    with pytest.raises(Exception, match="no_such_task"):
        ControlLoop(stack, KinematicPlant(stack), skills=[nowhere])
