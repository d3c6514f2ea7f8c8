"""Robot definitions: the shipped files load, and bad names or files fail with listings."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from tpgmm_wbc.errors import InputError, NonFiniteError, QuaternionError, ShapeError
from tpgmm_wbc.robots import (
    RobotDefinitionError,
    UnknownFrameError,
    UnknownRobotError,
    available_robots,
    load_definition,
    load_robot,
    robots_dir,
)


@pytest.fixture(scope="module")
def g1():
    return load_robot("g1", base="floating")


@pytest.fixture(scope="module")
def talos():
    return load_robot("talos", base="floating")


def test_shipped_robots_are_listed():
    assert {"g1", "talos", "planar_3link"} <= set(available_robots())


def test_shipped_definitions_have_the_thesis_structure():
    g1, talos = load_definition("g1"), load_definition("talos")
    # COMAN analogue: 3 waist joints + two 7-DoF arms; WALK-MAN analogue: 2 torso + 2 x 7.
    assert len(g1.joint_groups["waist"]) == 3 and len(talos.joint_groups["torso"]) == 2
    for d in (g1, talos):
        assert len(d.joint_groups["left_arm"]) == len(d.joint_groups["right_arm"]) == 7
        assert d.frames_with_role("hand") == ["left_hand", "right_hand"]
        assert d.frames_with_role("foot") == ["left_foot", "right_foot"]
        assert d.frames_with_role("tool") == ["left_tool", "right_tool"]


def test_unknown_robot_lists_the_available_ones():
    with pytest.raises(UnknownRobotError) as info:
        load_robot("tallos")
    message = str(info.value)
    assert "tallos" in message and "talos" in message and "g1" in message and "planar_3link" in message


def test_base_mode_not_allowed_for_the_robot():
    with pytest.raises(InputError, match="fixed"):
        load_robot("planar_3link", base="floating")


def _write(tmp_path: Path, name: str, content: dict) -> Path:
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(content))
    return path


def _g1_raw() -> dict:
    return yaml.safe_load((robots_dir() / "g1.yaml").read_text())


@pytest.mark.parametrize(
    "edit, key",
    [
        (lambda d: d.pop("source"), "source"),
        (lambda d: d.update(colour="red"), "colour"),
        (lambda d: d["base"].update(mode="flying"), "base.mode"),
        (lambda d: d["frames"]["left_hand"].update(role="paw"), "frames.left_hand.role"),
        (lambda d: d["frames"]["left_hand"].update(position=[0.0, 0.1]), "frames.left_hand.position"),
        (lambda d: d["actuators"]["default"].update(frequency=-1.0), "actuators.default.frequency"),
        (lambda d: d["actuators"]["default"].update(frequency=80.0), "actuators.default.frequency"),
        (lambda d: d["actuators"]["default"].update(damping_ratio=-0.1), "actuators.default.damping_ratio"),
        (lambda d: d["actuators"]["default"].update(kp=100.0), "actuators.default.kp"),
        (lambda d: d["actuators"]["groups"].update(tail={"frequency": 1.0}), "actuators.groups.tail"),
        (lambda d: d["home"].update(left_knee_joint="bent"), "home.left_knee_joint"),
        (lambda d: d.update(name="other"), "name"),
    ],
)
def test_malformed_definition_names_the_key(tmp_path, edit, key):
    raw = _g1_raw()
    edit(raw)
    with pytest.raises(RobotDefinitionError) as info:
        load_definition(_write(tmp_path, "g1", raw))
    assert info.value.key == key
    assert str(tmp_path) in str(info.value)


def test_not_yaml(tmp_path):
    path = tmp_path / "g1.yaml"
    path.write_text("name: [unclosed")
    with pytest.raises(RobotDefinitionError, match="YAML"):
        load_definition(path)


def test_unknown_joint_in_a_group_lists_the_joints(tmp_path):
    raw = _g1_raw()
    raw["joint_groups"]["waist"] = ["waist_yaw_joint", "waist_twist_joint"]
    with pytest.raises(RobotDefinitionError) as info:
        load_robot(_write(tmp_path, "g1", raw))
    assert "waist_twist_joint" in str(info.value) and "waist_roll_joint" in str(info.value)


def test_unknown_link_of_a_frame_lists_the_links(tmp_path):
    raw = _g1_raw()
    raw["frames"]["left_hand"]["link"] = "left_paw"
    with pytest.raises(RobotDefinitionError) as info:
        load_robot(_write(tmp_path, "g1", raw))
    assert info.value.key == "frames.left_hand.link"
    assert "left_rubber_hand" in str(info.value) and "pelvis" in str(info.value)


def test_home_outside_the_limits(tmp_path):
    raw = _g1_raw()
    raw["home"]["left_knee_joint"] = 3.5  # limit 2.8798 rad
    with pytest.raises(RobotDefinitionError, match="outside the joint's limits"):
        load_robot(_write(tmp_path, "g1", raw))


@pytest.mark.parametrize("backend", ["pinocchio", "mujoco"])
def test_missing_frame_lists_the_frames(g1, backend):
    kin = g1.kinematics(backend)
    kin.update(g1.home)
    with pytest.raises(UnknownFrameError) as info:
        kin.frame_pose("left_hnd")
    assert "left_hand" in str(info.value) and "left_rubber_hand" in str(info.value)


def test_bad_configurations_fail_with_typed_errors(g1):
    kin = g1.kinematics("pinocchio")
    with pytest.raises(ShapeError, match="q"):
        kin.update(np.zeros(5))
    bad = g1.home.copy()
    bad[10] = np.nan
    with pytest.raises(NonFiniteError):
        kin.update(bad)
    bad = g1.home.copy()
    bad[3:7] = [1.0, 0.5, 0.0, 0.0]
    with pytest.raises(QuaternionError):
        kin.update(bad)


@pytest.mark.parametrize("name", ["g1", "talos"])
def test_home_stands_flat_on_the_floor(name, g1, talos):
    robot = {"g1": g1, "talos": talos}[name]
    kin = robot.kinematics("mujoco")
    kin.update(robot.home)
    for foot in robot.frames_with_role("foot"):
        pose = kin.frame_pose(foot)
        assert abs(pose.position[2]) < 1e-12  # sole on the floor
        assert np.abs(pose.rotation - np.eye(3)).max() < 1e-2  # and level
    assert robot.base_pose[2] > 0.5
