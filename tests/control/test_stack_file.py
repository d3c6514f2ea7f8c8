"""Task-stack files: the shipped stacks load into the core's objects, a file and the same
stack built in Python give the same QP solution, and every malformed file is reported with
its file, key and expected form."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from tpgmm_wbc.control import (
    ConfigurationLimit,
    Controller,
    EqualityConstraint,
    FramePoseTask,
    HierarchyBlend,
    PostureTask,
    SoftPriority,
    StrictPriority,
    VelocityLimit,
)
from tpgmm_wbc.control.stack import StackFileError, available_stacks
from tpgmm_wbc.errors import InputError
from tpgmm_wbc.learning.gmm import GMM
from tpgmm_wbc.learning.storage import save_model
from tpgmm_wbc.learning.tpgmm import TPGMM
from tpgmm_wbc.resources import tasks_dir
from tpgmm_wbc.robots import load_robot
from tpgmm_wbc.runtime import load_stack
from tpgmm_wbc.skills import apply


@pytest.fixture(scope="module")
def talos_fixed():
    return load_robot("talos", base="fixed")


def test_shipped_stacks_load_into_the_core_objects():
    assert {"talos_hands", "talos_standing", "talos_priority", "planar_blend"} <= set(available_stacks())
    hands = load_stack("talos_hands")
    assert isinstance(hands.controller, Controller) and isinstance(hands.controller.priority, SoftPriority)
    assert [t.name for t in hands.levels[0]] == ["left_hand", "right_hand", "posture"]
    assert hands.robot.base_mode == "fixed" and hands.dt == 0.002 and hands.controller.solver_name == "daqp"

    standing = load_stack(tasks_dir() / "talos_standing.yaml")
    assert standing.robot.floating
    assert [c.task.name for c in standing.constraints] == ["left_foot", "right_foot"]
    assert all(isinstance(c, EqualityConstraint) for c in standing.constraints)
    assert "com" in standing.tasks and standing.task("com").dim == 3
    assert np.allclose(standing.task("com").weight, np.diag([100.0, 100.0, 10.0]))

    priority = load_stack("talos_priority")
    assert isinstance(priority.controller.priority, StrictPriority)
    assert [[t.name for t in level] for level in priority.levels] == [["left_hand"], ["right_hand"], ["posture"]]

    blend = load_stack("planar_blend")
    assert isinstance(blend.controller.priority, HierarchyBlend)
    candidates = blend.controller.priority.candidates
    assert [[t.name for t in c.tasks] for c in candidates] == [["pointing", "vertical"], ["vertical", "pointing"]]
    assert np.allclose(candidates[1].precision, 0.0)


def test_file_and_python_build_the_same_qp(talos_fixed):
    """tasks/talos_hands.yaml and the same stack written with the core's classes give the same
    joint velocity, for targets away from the current pose."""
    stack = load_stack("talos_hands", robot=talos_fixed)
    left = FramePoseTask("left_tool", weight=1.0, gain=50.0, name="left_hand")
    right = FramePoseTask("right_tool", weight=1.0, gain=50.0, name="right_hand")
    posture = PostureTask(list(talos_fixed.joint_names), weight=1e-3, gain=5.0)
    python = Controller(
        talos_fixed,
        [left, right, posture],
        [ConfigurationLimit(0.95), VelocityLimit(scale=1.0)],
        dt=0.002,
        solver="daqp",
        damping=1e-12,
    )
    q = talos_fixed.home.copy()
    for controller, (lh, rh, p) in (
        (stack.controller, [stack.task(n) for n in ("left_hand", "right_hand", "posture")]),
        (python, (left, right, posture)),
    ):
        controller.model.update(q)
        p.set_target_from_configuration(controller.model)
        lh.set_target([0.45, 0.3, 1.0], [1.0, 0.0, 0.0, 0.0])
        rh.set_target([0.45, -0.25, 0.8], [0.0, 1.0, 0.0, 0.0])
    a, b = stack.controller.solve(q), python.solve(q)
    assert a.ok and b.ok
    assert np.abs(a.velocity).max() > 0.1  # the targets are far: a real motion
    np.testing.assert_allclose(a.velocity, b.velocity, atol=1e-12, rtol=0)


def test_full_weight_matrices_and_joint_groups_in_a_file(talos_fixed):
    weight = [[2.0, 0.5, 0.0], [0.5, 1.0, 0.2], [0.0, 0.2, 3.0]]
    stack = load_stack(
        {
            "robot": "talos",
            "base": "fixed",
            "tick": 0.004,
            "tasks": [
                {"name": "hand", "type": "position", "frame": "left_tool", "weight": weight, "target": [0.4, 0.3, 1.0]},
                {"name": "arms", "type": "posture", "joints": ["left_arm", "torso_1_joint"], "weight": 0.01},
            ],
        },
        robot=talos_fixed,
    )
    np.testing.assert_array_equal(stack.task("hand").weight, weight)
    np.testing.assert_array_equal(stack.task("hand").target, [0.4, 0.3, 1.0])
    assert stack.task("arms").joints == list(talos_fixed.definition.joint_groups["left_arm"]) + ["torso_1_joint"]
    assert stack.current_targets == ["arms"]
    assert isinstance(stack.limits[0], ConfigurationLimit)  # the default limit


# ---------------------------------------------------------------------- malformed files
BASE = {
    "robot": "talos",
    "base": "fixed",
    "tick": 0.002,
    "solver": "daqp",
    "tasks": [
        {"name": "left_hand", "type": "position", "frame": "left_tool", "weight": 1.0},
        {"name": "posture", "type": "posture", "weight": 1e-3},
    ],
}


def _write(tmp_path: Path, content: dict | str, name: str = "stack.yaml") -> Path:
    path = tmp_path / name
    path.write_text(content if isinstance(content, str) else yaml.safe_dump(content))
    return path


def _variant(**changes) -> dict:
    content = yaml.safe_load(yaml.safe_dump(BASE))
    for key, value in changes.items():
        if key.startswith("task0_"):
            content["tasks"][0][key[6:]] = value
        else:
            content[key] = value
    return content


def _drop(content: dict, task_key: str) -> dict:
    del content["tasks"][0][task_key]
    return content


@pytest.fixture(scope="module")
def foreign_files(tmp_path_factory):
    """A GMM file (a model of another kind), a dataset file, and a plain NumPy archive."""
    folder = tmp_path_factory.mktemp("models")
    gmm = GMM(np.array([1.0]), np.zeros((1, 4)), np.eye(4)[None])
    save_model(folder / "gmm.npz", gmm)
    np.savez(folder / "plain.npz", a=np.zeros(3))
    return folder


def _reach_model(folder: Path, outputs: dict | None = None) -> Path:
    """A one-frame TP-GMM of ``[t, x, y, z]``: a hand path near Talos's left tool."""
    rng = np.random.default_rng(0)
    t = np.linspace(0.0, 2.0, 100)
    demos = [
        np.column_stack(
            [
                t,
                0.45 + 0.05 * np.sin(np.pi * t) + 0.003 * rng.normal(size=t.size),
                0.35 + 0.01 * rng.normal() + 0.02 * t,
                0.9 + 0.03 * np.cos(np.pi * t),
            ]
        )
        for _ in range(4)
    ]
    model = TPGMM.fit([np.vstack(demos)], 3)
    metadata = {"outputs": outputs if outputs is not None else {"left_hand": [1, 2, 3]}, "inputs": [0]}
    return save_model(folder / "reach.npz", model, metadata)


CASES = {
    "unknown task type": (_variant(task0_type="pose"), "tasks[0].type", "one of frame_pose, position"),
    "wrong weight shape": (
        _variant(task0_weight=[[1.0, 0.0], [0.0, 1.0]]),
        "tasks[0].weight",
        "(3, 3) matrix",
        "shape (2, 2)",
    ),
    "wrong weight vector": (_variant(task0_weight=[1.0, 2.0]), "tasks[0].weight", "(3,) vector", "shape (2,)"),
    "non-PSD weight": (
        _variant(task0_weight=[[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
        "tasks[0].weight",
        "positive semi-definite",
        "eigenvalue -1",
    ),
    "asymmetric weight": (
        _variant(task0_weight=[[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
        "tasks[0].weight",
        "symmetric",
        "asymmetry 0.5",
    ),
    "negative weight": (_variant(task0_weight=-1.0), "tasks[0].weight", "non-negative", "-1"),
    "missing frame": (_drop(_variant(), "frame"), "tasks[0].frame", "a frame of talos (required by position)"),
    "unknown frame": (_variant(task0_frame="left_palm"), "tasks[0].frame", "left_tool"),
    "unknown robot": (_variant(robot="atlas"), "robot", "one of g1, planar_3link, talos"),
    "unknown solver": (_variant(solver="gurobi"), "solver", "one of daqp, proxqp, osqp"),
    "base the robot lacks": (_variant(robot="planar_3link", base="floating"), "base", "fixed"),
    "missing tick": ({k: v for k, v in BASE.items() if k != "tick"}, "tick", "required key"),
    "negative tick": (_variant(tick=-0.002), "tick", "a finite number > 0.0"),
    "typo in a top-level key": (_variant(limts={"velocity": {}}), "limts", "a known key here"),
    "typo in a task key": (_variant(task0_wieght=1.0), "tasks[0].wieght", "a known key here"),
    "unknown limit": (_variant(limits={"torque": {}}), "limits.torque", "one of configuration, velocity"),
    "bad limit gain": (_variant(limits={"configuration": {"gain": 1.5}}), "limits.configuration.gain", "<= 1.0"),
    "unknown joint": (
        _variant(tasks=[BASE["tasks"][0], {"name": "p", "type": "posture", "joints": ["knee"]}]),
        "tasks[1].joints[0]",
        "a joint or joint group of talos",
    ),
    "duplicate task name": (
        _variant(tasks=[BASE["tasks"][0], BASE["tasks"][0]]),
        "tasks[1].name",
        "a task name not used before",
    ),
    "level naming an unknown task": (
        _variant(levels=[["left_hand"], ["right_hand"]]),
        "levels[1][0]",
        "the name of an objective task",
    ),
    "task in no level": (_variant(levels=[["left_hand"]]), "levels", "every objective task in one level"),
    "weight on a hard task": (_variant(task0_hard=True), "tasks[0].weight", "no weight on a hard task"),
    "bad target": (_variant(task0_target=[0.1, 0.2]), "tasks[0].target", "shape (3,)"),
    "hierarchy of unknown task": (
        _variant(tasks=BASE["tasks"] + [{"name": "h", "type": "hierarchy", "order": ["left_hand", "elbow"]}]),
        "tasks[2].order[1]",
        "the name of a non-hierarchy task",
    ),
    "hierarchy saturation not a boolean": (
        _variant(
            tasks=BASE["tasks"]
            + [{"name": "h", "type": "hierarchy", "order": ["left_hand", "posture"], "saturation": "yes"}]
        ),
        "tasks[2].saturation",
        "true or false",
    ),
}


@pytest.mark.parametrize("case", list(CASES))
def test_malformed_file_names_file_key_and_expected_form(tmp_path, talos_fixed, case):
    content, key, expected, *got = CASES[case]
    path = _write(tmp_path, content)
    with pytest.raises(StackFileError) as info:
        load_stack(path, robot=None if case in ("unknown robot", "base the robot lacks") else talos_fixed)
    error = info.value
    assert isinstance(error, InputError)
    assert error.path == path and error.key == key, str(error)
    assert expected in error.expected, str(error)
    assert not got or got[0] in error.got, str(error)
    message = str(error)
    assert str(path) in message and key in message and "expected" in message


def test_unparsable_and_missing_files(tmp_path):
    path = _write(tmp_path, "robot: talos\ntasks: [unclosed\n")
    with pytest.raises(StackFileError) as info:
        load_stack(path)
    assert info.value.key == "(file)" and "valid YAML" in str(info.value)
    with pytest.raises(StackFileError, match="no such file"):
        load_stack(tmp_path / "absent.yaml")


@pytest.mark.parametrize(
    "model, key, expected, got",
    [
        ("missing.npz", "tasks[0].weight.model", "an existing tpgmm-wbc TP-GMM file", "no such file"),
        ("gmm.npz", "tasks[0].weight.model", "an existing tpgmm-wbc TP-GMM file", "holds a 'gmm'"),
        ("plain.npz", "tasks[0].weight.model", "an existing tpgmm-wbc TP-GMM file", "no tpgmm-wbc header"),
    ],
)
def test_learned_weight_pointing_to_a_missing_or_foreign_file(
    tmp_path, foreign_files, talos_fixed, model, key, expected, got
):
    content = _variant(task0_weight={"model": str(foreign_files / model), "output": "left_hand"})
    with pytest.raises(StackFileError) as info:
        load_stack(_write(tmp_path, content), robot=talos_fixed)
    assert info.value.key == key and expected in info.value.expected and got in info.value.got, str(info.value)


def test_learned_weight_output_must_exist_and_fit_the_task(tmp_path, talos_fixed):
    _reach_model(tmp_path)
    bad_name = _variant(task0_weight={"model": "reach.npz", "output": "right_hand"})
    with pytest.raises(StackFileError) as info:
        load_stack(_write(tmp_path, bad_name), robot=talos_fixed)
    assert info.value.key == "tasks[0].weight.output" and "left_hand" in info.value.expected
    too_short = _variant(task0_weight={"model": "reach.npz", "output": [1, 2]})
    with pytest.raises(StackFileError, match="dimension 3"):
        load_stack(_write(tmp_path, too_short), robot=talos_fixed)
    the_input = _variant(task0_weight={"model": "reach.npz", "output": [0, 1, 2]})
    with pytest.raises(StackFileError, match="not its inputs"):
        load_stack(_write(tmp_path, the_input), robot=talos_fixed)
    not_learnable = _variant(
        tasks=[
            {
                "name": "h",
                "type": "frame_pose",
                "frame": "left_tool",
                "weight": {"model": "reach.npz", "output": "left_hand"},
            }
        ]
    )
    with pytest.raises(StackFileError, match="learned weights are for"):
        load_stack(_write(tmp_path, not_learnable), robot=talos_fixed)


def test_learned_weight_sets_target_and_precision_from_the_model(tmp_path, talos_fixed):
    """The loaded binding pushes the GMR mean and scale * Sigma^-1 of the named output into
    the task (checked against the batch regression of the same model)."""
    path = _reach_model(tmp_path)
    content = _variant(task0_weight={"model": "reach.npz", "output": "left_hand", "scale": 0.01})
    stack = load_stack(_write(tmp_path, content), robot=talos_fixed)
    (model,) = stack.skills
    (learned,) = model.bindings
    assert learned.task is stack.task("left_hand") and learned.scale == 0.01 and learned.dims.tolist() == [1, 2, 3]
    assert model.path == path.resolve() and model.time_input
    model.set_input([0.7])
    model.evaluate()
    apply(model.command(learned), learned.task)
    from tpgmm_wbc.learning.task_parameters import TaskParameters

    reference = model.model.regress([TaskParameters(np.eye(4), np.zeros(4))], np.array([[0.7]]))
    mean, cov = reference.mean[0], reference.covariance[0]
    task = stack.task("left_hand")
    np.testing.assert_allclose(task.target, mean, atol=1e-12)
    np.testing.assert_allclose(task.weight, 0.01 * np.linalg.inv(cov), rtol=1e-8)


def test_collision_limit_in_a_file(tmp_path, talos_fixed):
    pairs = [[["arm_left_7_link", "gripper_left_base_link"], ["torso_2_link"]]]
    stack = load_stack(_variant(limits={"collision": {"pairs": pairs, "minimum_distance": 0.01}}), robot=talos_fixed)
    (limit,) = stack.limits
    assert type(limit).__name__ == "CollisionAvoidanceLimit" and limit.minimum_distance == 0.01
    with pytest.raises(StackFileError) as info:
        load_stack(
            _write(tmp_path, _variant(limits={"collision": {"pairs": [[["elbow"], ["torso_2_link"]]]}})),
            robot=talos_fixed,
        )
    assert info.value.key == "limits.collision.pairs[0][0]" and "links of talos" in info.value.expected
    with pytest.raises(StackFileError) as info:  # links without collision geoms: only the core can tell
        load_stack(
            _write(tmp_path, _variant(limits={"collision": {"pairs": [[["base_link"], ["base_link"]]]}})),
            robot=talos_fixed,
        )
    assert info.value.key == "limits" and "collision geoms" in info.value.got


def test_planar_blend_file_is_the_thesis_experiment_of_the_planar_scenario():
    """tasks/planar_blend.yaml builds the same QP as tpgmm_wbc.scenarios.planar_priorities
    (the Python build of thesis 6.3.4) for every weight pair, and its selections are 1-D."""
    from tpgmm_wbc.scenarios.planar_priorities import Q_INIT, SHOULDER_HEIGHT, Z_CONFLICT, PlanarPriorities

    stack = load_stack("planar_blend")
    assert stack.task("vertical").dim == 1 and stack.task("pointing").dim == 1
    assert stack.current_targets == []
    reference = PlanarPriorities()
    reference.position.set_target([0.0, 0.0, SHOULDER_HEIGHT + Z_CONFLICT])
    q = Q_INIT.copy()
    for weights in ((1.0, 0.0), (0.5, 0.5), (0.0, 1.0)):
        stack.controller.priority.set_weights(weights)
        reference.blend.set_weights(weights)
        ours, theirs = stack.controller.solve(q), reference.controller.solve(q)
        assert ours.ok and theirs.ok
        np.testing.assert_allclose(ours.velocity, theirs.velocity, atol=1e-12, rtol=0)
        q = stack.controller.integrate(q, ours.velocity)


def test_rows_select_coordinates_and_keep_targets_on_the_full_task(tmp_path, talos_fixed):
    stack = load_stack(
        _variant(
            tasks=[
                {"name": "height", "type": "position", "frame": "left_tool", "rows": [2], "weight": 4.0},
                {"name": "posture", "type": "posture", "weight": 1e-3},
            ]
        ),
        robot=talos_fixed,
    )
    height = stack.task("height")
    assert height.dim == 1 and np.allclose(height.weight, 4.0)
    assert stack.target_of("height") is height.task and stack.current_targets == ["height", "posture"]
    stack.set_current_targets()
    assert stack.target_of("height").target is not None
    bad = _variant(task0_rows=[3])
    with pytest.raises(StackFileError) as info:
        load_stack(_write(tmp_path, bad), robot=talos_fixed)
    assert info.value.key == "tasks[0].rows" and "[0, 3)" in info.value.expected


def test_learned_orientation_weight_from_a_quaternion_output(tmp_path, talos_fixed):
    """A quaternion block of a model output: target = normalised mean, weight = scale times
    the inverse of the rotation-vector covariance."""
    from tpgmm_wbc.geometry.quaternion import tangent_covariance

    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 1.0, 80)
    demos = []
    for _ in range(5):
        e = np.column_stack([np.cos(0.3 * t), np.sin(0.3 * t), np.zeros_like(t), np.zeros_like(t)])
        e += 0.01 * rng.normal(size=e.shape)
        demos.append(np.column_stack([t, e / np.linalg.norm(e, axis=1, keepdims=True)]))
    save_model(tmp_path / "turn.npz", TPGMM.fit([np.vstack(demos)], 2), {"outputs": {"grip": [1, 2, 3, 4]}})
    content = _variant(
        tasks=[
            {
                "name": "grip",
                "type": "orientation",
                "frame": "left_tool",
                "weight": {"model": "turn.npz", "output": "grip", "scale": 1e-3},
            },
            {"name": "posture", "type": "posture"},
        ]
    )
    stack = load_stack(_write(tmp_path, content), robot=talos_fixed)
    (model,) = stack.skills
    (learned,) = model.bindings
    model.set_input([0.5])
    model.evaluate()
    apply(model.command(learned), learned.task)
    mean, cov = model.output(learned.dims)
    e = mean / np.linalg.norm(mean)
    task = stack.task("grip")
    np.testing.assert_allclose(task.target[:4], e, atol=1e-12)
    np.testing.assert_allclose(
        task.weight, 1e-3 * np.linalg.inv(tangent_covariance(mean, cov, axes="local")), rtol=1e-8
    )
    wrong = _variant(
        tasks=[
            {
                "name": "grip",
                "type": "orientation",
                "frame": "left_tool",
                "weight": {"model": "turn.npz", "output": [1, 2, 3]},
            }
        ]
    )
    with pytest.raises(StackFileError, match="a quaternion"):
        load_stack(_write(tmp_path, wrong), robot=talos_fixed)
