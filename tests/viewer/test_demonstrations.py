"""The demonstrations layer: each demonstrated hand path, drawn in the run's area frame, is
the closed form ``Rz(yaw) Rz(yaw_m)^T (x_m - o_m) + b`` of its recording."""

import numpy as np
import pytest

from tpgmm_wbc.learning.storage import save_model
from tpgmm_wbc.learning.tpgmm import TPGMM
from tpgmm_wbc.skills.bimanual.recording import BimanualRecording
from tpgmm_wbc.viewer.demonstrations import demonstrated_paths
from tpgmm_wbc.viewer.layers import DemonstrationLayer, segments
from tpgmm_wbc.viewer.source import RunSource

RUN_AREA = {"center": [0.9, 0.4], "yaw": 0.75, "size": [0.45, 0.9]}
DEMO_AREAS = (((0.7, 0.7), -0.4), ((1.1, -0.2), 1.3))  # (center, yaw)


def _rz(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _recordings(folder, rng, poses, n):
    """A recording of ``n`` random hand positions per object pose ``(position (3,), yaw)``,
    saved as ``folder/demonstrations/demonstration_<m>.npz``."""
    recordings = []
    for m, (position, yaw) in enumerate(poses):
        unit = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
        recording = BimanualRecording(
            time=np.arange(n) * 0.01,
            left_position=rng.normal(size=(n, 3)),
            left_orientation=unit,
            right_position=rng.normal(size=(n, 3)),
            right_orientation=unit,
            q=np.zeros((n, 0)),
            v=np.zeros((n, 0)),
            object_position=list(position),
            object_orientation=[np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)],
        )
        recording.save(folder / "demonstrations" / f"demonstration_{m}.npz")
        recordings.append(recording)
    return recordings


def _folder(tmp_path, frames="other hand, area"):
    rng = np.random.default_rng(5)
    model = TPGMM([1.0], [np.zeros((1, 3))] * 2, [np.eye(3)[None]] * 2)
    save_model(tmp_path / "model_P2.npz", model, metadata={"skill": "sweeping", "frames": frames})
    recordings = _recordings(tmp_path, rng, [((x, y, 0.0), yaw) for (x, y), yaw in DEMO_AREAS], 20)
    metadata = {"scenario": "sweeping", "skill_model": "model_P2.npz", "scene": {"area": RUN_AREA}}
    source = RunSource(tmp_path / "runs" / "reproduce.npz", "reproduce", {}, metadata, folder=tmp_path)
    return source, recordings


def _expected(recording, side, m):
    (x, y), yaw = DEMO_AREAS[m]
    local = (getattr(recording, f"{side}_position") - [x, y, 0.0]) @ _rz(yaw)
    return local @ _rz(RUN_AREA["yaw"]).T + [*RUN_AREA["center"], 0.0]


def test_the_demonstrations_are_drawn_in_the_runs_area_frame(tmp_path):
    source, recordings = _folder(tmp_path)
    drawn = demonstrated_paths(source)
    assert drawn.frame == "area" and list(drawn.paths) == [
        "demonstration_0/left",
        "demonstration_0/right",
        "demonstration_1/left",
        "demonstration_1/right",
    ]
    for m, recording in enumerate(recordings):
        for side in ("left", "right"):
            expected = _expected(recording, side, m)
            assert np.allclose(drawn.paths[f"demonstration_{m}/{side}"], expected, atol=1e-12)
            # the frame moved them: the raw recording would not pass
            assert np.abs(expected - getattr(recording, f"{side}_position")).max() > 0.1


class _Scene:
    """The few calls of Viser's scene API a layer makes, recorded."""

    def __init__(self):
        self.lines = {}

    def add_frame(self, name, **_):
        return type("Frame", (), {"visible": True})()

    def add_line_segments(self, name, points, color, thickness):
        self.lines[name] = np.asarray(points)
        return name


def test_the_layer_draws_those_points(tmp_path):
    source, recordings = _folder(tmp_path)
    drawn = demonstrated_paths(source)
    scene = _Scene()
    layer = DemonstrationLayer(scene, drawn.paths, drawn.frame)
    assert layer.label == "demonstrations (2, in the area frame)"
    points = scene.lines["/layers/demonstrations/demonstration_1/right"]
    assert np.allclose(points, segments(_expected(recordings[1], "right", 1)), atol=1e-12)


@pytest.mark.parametrize("case", ["no model named", "no area frame", "no area"])
def test_no_layer_without_a_model_its_area_frame_or_the_runs_area(tmp_path, case):
    source, _ = _folder(tmp_path, frames="other hand" if case == "no area frame" else "other hand, area")
    if case == "no model named":
        source.metadata.pop("skill_model")
    if case == "no area":
        source.metadata.pop("scene")
    assert demonstrated_paths(source) is None


RUN_BOTTLE = {"center_m": [0.4, -0.1], "yaw_rad": -0.6, "position_m": [0.4, -0.1, 0.83]}
RUN_BOTTLE["quaternion_wxyz"] = [np.cos(-0.3), 0.0, 0.0, np.sin(-0.3)]
DEMO_BOTTLES = (((0.3, 0.1, 0.8), 0.5), ((0.38, -0.05, 0.8), -0.2))  # (position, yaw)


def _shaking_folder(tmp_path, metadata_pose=True):
    rng = np.random.default_rng(8)
    (tmp_path / "model").mkdir()
    (tmp_path / "model" / "P2.npz").write_bytes(b"")  # only its presence is read
    recordings = _recordings(tmp_path, rng, DEMO_BOTTLES, 15)
    bottle = dict(RUN_BOTTLE) if metadata_pose else {"center_m": RUN_BOTTLE["center_m"], "yaw_rad": -0.6}
    arrays = {  # the bottle's measured poses: the first is the frame of an older file
        "bottle_position": np.array([RUN_BOTTLE["position_m"], [9.0, 9.0, 9.0]]),
        "bottle_orientation": np.array([RUN_BOTTLE["quaternion_wxyz"], [1.0, 0.0, 0.0, 0.0]]),
    }
    metadata = {"scenario": "shaking", "model": "P2", "bottle": bottle}
    return RunSource(
        tmp_path / "runs" / "reproduce_0.npz", "reproduce_0", arrays, metadata, folder=tmp_path
    ), recordings


@pytest.mark.parametrize("metadata_pose", [True, False], ids=["metadata", "first measured pose"])
def test_shaking_palms_are_drawn_in_the_runs_bottle_frame(tmp_path, metadata_pose):
    source, recordings = _shaking_folder(tmp_path, metadata_pose)
    drawn = demonstrated_paths(source)
    assert drawn.frame == "bottle" and drawn.model == tmp_path / "model" / "P2.npz"
    assert len(drawn.paths) == 4
    for m, recording in enumerate(recordings):
        position, yaw = DEMO_BOTTLES[m]
        for side in ("left", "right"):
            local = (getattr(recording, f"{side}_position") - position) @ _rz(yaw)
            expected = local @ _rz(-0.6).T + RUN_BOTTLE["position_m"]
            assert np.allclose(drawn.paths[f"demonstration_{m}/{side}"], expected, atol=1e-12)
            assert np.abs(expected - getattr(recording, f"{side}_position")).max() > 0.05


def test_no_shaking_layer_without_its_model(tmp_path):
    source, _ = _shaking_folder(tmp_path)
    (tmp_path / "model" / "P2.npz").unlink()
    assert demonstrated_paths(source) is None
