"""The viewer's replay: a recorded run's joint states, posed on its robot, reproduce the
run's recorded hand positions (the same MuJoCo computation the scene is drawn from), and
agree with Pinocchio's kinematics of the same configurations."""

import numpy as np
import pytest

from tpgmm_wbc.errors import InputError, ShapeError
from tpgmm_wbc.scenarios.run_files import load_run, save_run
from tpgmm_wbc.viewer.replay import Replay, configurations
from tpgmm_wbc.viewer.scene import hands_of, robot_of
from tpgmm_wbc.viewer.source import open_run


@pytest.fixture(scope="module")
def replay(standing_folder):
    source = open_run(standing_folder)
    return source, Replay(robot_of(source), source)


def test_the_folder_opens_its_first_run_on_its_robot_and_base(replay):
    source, replay = replay
    assert source.name == "standing" and source.metadata["scenario"] == "talos_standing"
    assert replay.robot.name == "talos" and replay.robot.floating
    assert len(replay) == len(source.arrays["time"]) > 10
    assert replay.q.shape == (len(replay), replay.robot.joint_map.nq)


def test_replayed_hand_positions_reproduce_the_recorded_columns(replay):
    source, replay = replay
    hands = hands_of(source)
    assert [h.side for h in hands] == ["left", "right"]
    kinematics = replay.robot.kinematics("pinocchio")
    worst_mujoco = worst_pinocchio = 0.0
    for i in range(len(replay)):
        for hand in hands:
            recorded = source.arrays[hand.position][i]
            worst_mujoco = max(worst_mujoco, np.abs(replay.frame_position(i, hand.frame) - recorded).max())
            kinematics.update(replay.q[i])
            pinocchio = kinematics.frame_pose(hand.frame).position
            worst_pinocchio = max(worst_pinocchio, np.abs(pinocchio - recorded).max())
    assert worst_mujoco < 1e-9 and worst_pinocchio < 1e-9
    # the hands moved: a frame index off by one would not pass
    moved = np.abs(source.arrays["left_hand_position"][-1] - source.arrays["left_hand_position"][0]).max()
    assert moved > 1e-5


def test_the_replayed_base_is_the_recorded_one(replay):
    source, replay = replay
    data = replay.update(len(replay) - 1)
    base = replay.robot.mj_model.body(replay.robot.definition.base_link).id
    assert np.abs(data.xpos[base] - source.arrays["base_position"][-1]).max() < 1e-12


def test_index_at_picks_the_last_frame_at_or_before_t(replay):
    _, replay = replay
    t = replay.time
    assert replay.index_at(t[3]) == 3 and replay.index_at(0.5 * (t[3] + t[4])) == 3
    assert replay.index_at(t[0] - 1.0) == 0 and replay.index_at(t[-1] + 1.0) == len(t) - 1


def test_a_run_without_joint_states_or_base_is_refused(replay, tmp_path):
    source, replay = replay
    arrays, metadata = load_run(source.path)
    without_q = {k: v for k, v in arrays.items() if k != "q"}
    path = save_run(tmp_path / "no_q.npz", without_q, {**metadata, "keys": {k: metadata["keys"][k] for k in without_q}})
    with pytest.raises(InputError, match="q: expected the run's joint states"):
        configurations(replay.robot, open_run(path))
    without_base = {k: v for k, v in arrays.items() if not k.startswith("base_")}
    keys = {k: metadata["keys"][k] for k in without_base}
    path = save_run(tmp_path / "no_base.npz", without_base, {**metadata, "keys": keys})
    with pytest.raises(InputError, match="floating base"):
        configurations(replay.robot, open_run(path))
    narrow = {**arrays, "q": arrays["q"][:, :5]}
    keys = {**metadata["keys"], "q": {**metadata["keys"]["q"], "shape": ["T", "k"]}}
    path = save_run(tmp_path / "narrow.npz", narrow, {**metadata, "keys": keys})
    with pytest.raises(ShapeError, match=r"q: expected shape \(T, 32\)"):
        configurations(replay.robot, open_run(path))
