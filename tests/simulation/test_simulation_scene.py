"""Scene objects, the recorder, and offscreen rendering."""

import numpy as np
import pytest

from tpgmm_wbc.errors import InputError
from tpgmm_wbc.robots import UnknownFrameError, load_robot
from tpgmm_wbc.simulation import (
    Recorder,
    SceneRenderer,
    Simulator,
    VideoEncoderUnavailableError,
    VideoWriter,
    find_ffmpeg,
    scene_from_config,
)

SCENE = [
    {"type": "broom", "name": "broom", "grip": "left_tool", "held_by": "right_tool", "length": 1.3},
    {"type": "tray", "name": "tray", "position": [0.6, -0.7, 0.8]},
    {"type": "bottle", "name": "bottle", "tray": "tray"},
    {"type": "target", "name": "goal", "position": [0.5, 0.3, 1.1]},
    {"type": "floor_area", "name": "area", "center": [0.9, 0.2], "size": [0.6, 0.4], "yaw": 0.5},
]
# Left hand forward and high, right hand lower: the broom slants down towards the floor.
POSTURE = {
    "arm_left_1_joint": 0.3,
    "arm_left_4_joint": -1.6,
    "arm_right_1_joint": 0.2,
    "arm_right_2_joint": -0.3,
    "arm_right_4_joint": -0.6,
}


@pytest.fixture(scope="module")
def robot():
    return load_robot("talos", base="floating", scene=scene_from_config(SCENE), posture=POSTURE)


@pytest.fixture(scope="module")
def settled(robot):
    """2 s of physics, recorded every 10 steps."""
    sim = Simulator(robot)
    recorder = Recorder(sim, frames=["left_tool", "right_tool"], objects=["broom", "bottle", "tray", "area"], every=10)
    initial = {n: sim.frame_pose(n) for n in ("broom_held_point", "right_tool", "bottle", "tray")}
    sim.run(2.0)
    return sim, recorder, initial


def test_posture_overrides_home(robot):
    index = robot.joint_names.index("arm_left_4_joint")
    assert robot.home[robot.joint_map.n_base_q + index] == -1.6


def test_broom_is_held_by_the_other_hand(robot, settled):
    sim, _, initial = settled
    # at build time the handle passes exactly through the holding hand
    assert np.linalg.norm(initial["broom_held_point"].position - initial["right_tool"].position) < 1e-9
    gap = np.linalg.norm(sim.frame_pose("broom_held_point").position - sim.frame_pose("right_tool").position)
    assert gap < 2e-3  # the connect constraint holds under gravity
    ball = robot.mj_model.joint("broom_ball_joint")
    assert ball.type[0] == 1  # mjJNT_BALL: passive, no actuator on it
    assert robot.mj_model.nu == len(robot.joint_names)


def test_broom_turns_on_its_ball_joint_when_the_holding_hand_lets_go(robot):
    sim = Simulator(robot)
    equality = robot.mj_model.equality("broom_held").id
    sim.data.eq_active[equality] = 0
    before = sim.frame_pose("broom").rotation
    sim.run(1.0)
    after = sim.frame_pose("broom").rotation
    angle = np.arccos(np.clip((np.trace(before.T @ after) - 1) / 2, -1, 1))
    assert angle > 0.3  # it swings freely under gravity


def test_bottle_stays_on_the_tray(settled):
    sim, _, initial = settled
    bottle, tray = sim.frame_pose("bottle"), sim.frame_pose("tray")
    assert np.linalg.norm(bottle.position - initial["bottle"].position) < 2e-3
    assert abs(bottle.position[2] - tray.position[2]) < 1e-3  # standing on the top surface
    assert bottle.rotation[2, 2] > 0.999  # upright


def test_floor_area_frame_and_target(robot):
    sim = Simulator(robot)
    area = sim.frame_pose("area")
    assert np.allclose(area.position, [0.9, 0.2, 0.0])
    assert np.allclose(area.rotation[:, 0], [np.cos(0.5), np.sin(0.5), 0.0])
    assert np.allclose(sim.frame_pose("goal").position, [0.5, 0.3, 1.1])
    mocap = robot.mj_model.body("goal").mocapid[0]
    sim.data.mocap_pos[mocap] = [0.4, -0.3, 1.0]  # targets move at run time
    sim.step()
    assert np.allclose(sim.frame_pose("goal").position, [0.4, -0.3, 1.0])


def test_recorder_arrays(robot, settled, tmp_path):
    sim, recorder, _ = settled
    data = recorder.arrays()
    assert len(recorder) == 201  # the initial sample and one every 10 steps for 2 s
    assert np.allclose(np.diff(data["time"]), 0.01)
    assert data["q"].shape == (201, robot.joint_map.nq) and data["v"].shape == (201, robot.joint_map.nv)
    assert data["tau"].shape == (201, len(robot.joint_names))
    assert data["broom/position"].shape == (201, 3) and data["bottle/quaternion"].shape == (201, 4)
    assert np.allclose(np.linalg.norm(data["bottle/quaternion"], axis=1), 1.0)
    assert np.allclose(data["left_tool/position"][-1], sim.frame_pose("left_tool").position)
    saved = np.load(recorder.save(tmp_path / "run.npz"))
    assert np.array_equal(saved["q"], data["q"]) and list(saved["joint_names"]) == list(robot.joint_names)
    with pytest.raises(UnknownFrameError):
        Recorder(sim, frames=["left_paw"])


def test_scene_config_errors():
    with pytest.raises(InputError) as info:
        scene_from_config([{"type": "chair", "name": "c"}])
    assert "broom" in str(info.value) and "floor_area" in str(info.value)
    with pytest.raises(InputError, match="tray declared earlier"):
        scene_from_config([{"type": "bottle", "name": "b", "tray": "missing"}])
    with pytest.raises(InputError, match="radius"):
        scene_from_config([{"type": "target", "name": "t", "position": [0, 0, 1], "radius": -1.0}])
    with pytest.raises(InputError, match="colour"):
        scene_from_config([{"type": "target", "name": "t", "position": [0, 0, 1], "colour": "red"}])
    with pytest.raises(InputError, match="duplicates"):
        load_robot(
            "planar_3link",
            scene=scene_from_config(
                [
                    {"type": "target", "name": "t", "position": [0, 0, 1]},
                    {"type": "target", "name": "t", "position": [0, 0, 2]},
                ]
            ),
        )


def test_render_png(settled, tmp_path):
    sim, _, _ = settled
    with SceneRenderer(sim, width=320, height=240) as renderer:
        image = renderer.render()
        path = renderer.save_png(tmp_path / "scene.png")
    assert image.shape == (240, 320, 3) and image.dtype == np.uint8
    assert image.std() > 20  # a picture, not a blank frame
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(UnknownFrameError, match="overview"):
        SceneRenderer(sim, camera="side")


@pytest.mark.skipif(find_ffmpeg() is None, reason="no ffmpeg executable for MP4 encoding")
def test_render_mp4(tmp_path):
    sim = Simulator(load_robot("planar_3link"))
    with SceneRenderer(sim, width=320, height=240) as renderer:
        writer = VideoWriter(renderer, tmp_path / "arm.mp4", fps=25)
        sim.observers.append(writer)
        sim.push("tool", force=[0, 0, 20], duration=0.3)
        sim.run(1.0)
        path = writer.close()
    assert writer.frames == 26
    assert path.read_bytes()[4:8] == b"ftyp"


def test_mp4_follows_the_clock_after_a_reset(tmp_path):
    """A writer created late in one run keeps recording a run after sim.reset()."""
    sim = Simulator(load_robot("planar_3link"))
    sim.run(2.0)
    with SceneRenderer(sim, width=160, height=120) as renderer:
        writer = VideoWriter(renderer, tmp_path / "two_runs.mp4", fps=25)
        sim.observers.append(writer)
        sim.reset()
        sim.run(0.5)
        writer.close()
    assert writer.frames == 13  # t = 0, 0.04, ..., 0.48


def test_mp4_without_encoder_is_a_clear_error(monkeypatch, tmp_path):
    monkeypatch.setenv("PATH", str(tmp_path))  # a machine without ffmpeg
    if find_ffmpeg() is not None:
        pytest.skip("imageio-ffmpeg provides an encoder whatever the PATH")
    sim = Simulator(load_robot("planar_3link"))
    with SceneRenderer(sim, width=320, height=240) as renderer:
        with pytest.raises(VideoEncoderUnavailableError, match="ffmpeg"):
            VideoWriter(renderer, tmp_path / "x.mp4")
