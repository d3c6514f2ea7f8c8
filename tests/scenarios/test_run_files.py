"""Run files (``<out>/runs/<experiment>.npz``): save/load round trip, typed errors for bad
input and for damaged files, and every scenario writes its runs with the documented keys."""

import importlib.util
import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

from tpgmm_wbc.errors import FileFormatError, InputError, NonFiniteError, QuaternionError, ShapeError
from tpgmm_wbc.learning.storage import write_archive
from tpgmm_wbc.scenarios import planar_priorities, talos_standing, two_frames
from tpgmm_wbc.scenarios.outputs import RunOutputs
from tpgmm_wbc.scenarios.run_files import QUATERNION, SAMPLES, TIME, key, load_run, save_run

ROBUSTNESS = Path(__file__).resolve().parents[2] / "scenarios" / "robustness.py"


def _run(n: int = 5, joints: int = 4, seed: int = 0) -> tuple[dict, dict]:
    rng = np.random.default_rng(seed)
    e = rng.normal(size=(n, 4))
    arrays = {
        "time": 0.002 * np.arange(1, n + 1),
        "hand_position": rng.normal(size=(n, 3)),
        "hand_orientation": e / np.linalg.norm(e, axis=1, keepdims=True),
        "q": rng.normal(size=(n, joints)),
        "q_target": rng.normal(size=(n, joints)),
    }
    metadata = {
        "scenario": "test",
        "experiment": "run",
        "dt_s": np.float64(0.002),  # a NumPy scalar: stored as a JSON number
        "push": {"force_N": (0.0, -40.0, 0.0)},
        "keys": {
            "time": TIME,
            "hand_position": key((SAMPLES, 3), "m", "base", "the hand"),
            "hand_orientation": key((SAMPLES, 4), QUATERNION, "base"),
            "q": key((SAMPLES, "n"), "rad"),
            "q_target": key((SAMPLES, "n"), "rad"),
        },
    }
    return arrays, metadata


def test_round_trip_is_exact(tmp_path):
    arrays, metadata = _run()
    path = save_run(tmp_path / "runs" / "run.npz", arrays, metadata)
    loaded, meta = load_run(path)
    assert set(loaded) == set(arrays)
    for name, value in arrays.items():
        assert loaded[name].dtype == value.dtype and np.array_equal(loaded[name], value), name
    assert meta == json.loads(json.dumps({**metadata, "dt_s": 0.002}))
    assert meta["push"]["force_N"] == [0.0, -40.0, 0.0] and meta["keys"]["q"]["shape"] == ["T", "n"]


@pytest.mark.parametrize(
    "change, error, match",
    [
        (lambda a, m: a.update(hand_position=a["hand_position"][:, :2]), ShapeError, r"hand_position.*\(T, 3\)"),
        (lambda a, m: a.update(hand_position=a["hand_position"][:-1]), ShapeError, r"hand_position.*= \(5, 3\)"),
        (lambda a, m: a.update(q_target=a["q_target"][:, :3]), ShapeError, r"q_target.*\(T, n\) = \(5, 4\)"),
        (lambda a, m: a.update(hand_orientation=2 * a["hand_orientation"]), QuaternionError, "hand_orientation"),
        (lambda a, m: a.update(time=a["time"][::-1].copy()), InputError, "strictly increasing"),
        (lambda a, m: a["time"].__setitem__(2, np.nan), NonFiniteError, "time"),
        (lambda a, m: a.update(extra=np.zeros(5)), InputError, r"an entry for every array.*extra"),
        (lambda a, m: a.pop("q"), InputError, r"arrays.*no \['q'\]"),
        (lambda a, m: (a.pop("time"), m["keys"].pop("time")), InputError, "'time' array"),
        (lambda a, m: m.pop("experiment"), InputError, "experiment"),
        (lambda a, m: m["keys"].update(q={"shape": [3], "unit": "rad"}), InputError, "samples 'T' first"),
        (lambda a, m: m.update(dt_s=object()), InputError, "JSON"),
    ],
    ids=[
        "columns",
        "samples",
        "shared-size",
        "quaternion",
        "time-order",
        "time-nan",
        "undocumented",
        "missing",
        "no-time",
        "no-experiment",
        "bad-shape",
        "not-json",
    ],
)
def test_save_refuses_a_malformed_run_and_writes_nothing(tmp_path, change, error, match):
    arrays, metadata = _run()
    change(arrays, metadata)
    path = tmp_path / "run.npz"
    with pytest.raises(error, match=match):
        save_run(path, arrays, metadata)
    assert not path.exists()


def test_a_damaged_file_gives_a_file_format_error(tmp_path):
    arrays, metadata = _run(n=200)
    path = save_run(tmp_path / "run.npz", arrays, metadata)
    data = path.read_bytes()
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(data[: len(data) // 2])
    corrupted = tmp_path / "corrupted.npz"
    corrupted.write_bytes(data[:100] + bytes(b ^ 0xFF for b in data[100:300]) + data[300:])
    for damaged in (truncated, corrupted, tmp_path / "missing.npz"):
        with pytest.raises(FileFormatError, match=damaged.name):
            load_run(damaged)
    # A valid archive of another kind, and one whose arrays disagree with its keys.
    other = write_archive(tmp_path / "dataset.npz", "dataset", {"x": np.zeros(3)}, {})
    with pytest.raises(FileFormatError, match="expected a 'run'"):
        load_run(other)
    arrays["q"] = arrays["q"][:, :3]
    inconsistent = write_archive(tmp_path / "inconsistent.npz", "run", arrays, metadata | {"dt_s": 0.002})
    with pytest.raises(FileFormatError, match=r"q_target: expected shape \(T, n\) = \(200, 3\)"):
        load_run(inconsistent)
    with zipfile.ZipFile(inconsistent) as archive:  # the header is there: the check is the run's own
        assert "__header__.npy" in archive.namelist()


def _check_runs(metrics: dict, out: Path, names: set[str], required: set[str], scenario: str) -> dict:
    """Every run file the metrics list exists under out/runs with the documented keys."""
    assert set(metrics["runs"]) == names
    loaded = {}
    for name, path in metrics["runs"].items():
        assert Path(path) == out / "runs" / f"{name}.npz" and f"runs/{name}.npz" in metrics["files"]
        arrays, meta = load_run(path)
        assert required <= set(arrays) == set(meta["keys"]), name
        assert meta["scenario"] == scenario and meta["experiment"] == name
        assert all(meta["keys"][k]["unit"] for k in meta["keys"]), name
        loaded[name] = arrays, meta
    return loaded


def test_two_frames_writes_each_reproduction(tmp_path):
    metrics = two_frames.run(tmp_path / "two_frames", n_components=4)
    names = {f"own_frames_{i}" for i in range(8)} | {f"new_frames_{i}" for i in range(3)}
    runs = _check_runs(metrics, tmp_path / "two_frames", names, {"time", "position", "covariance"}, "two_frames")
    arrays, meta = runs["new_frames_0"]
    error = np.sqrt(np.mean(np.sum((arrays["position"] - arrays["teacher"]) ** 2, 1)))
    assert error == pytest.approx(metrics["new_frames_rmse_m"][0], rel=1e-12)
    assert set(meta["frames"]) == {"start", "end"}


def test_planar_priorities_writes_every_tick_of_both_sweeps(tmp_path, monkeypatch):
    monkeypatch.setattr(planar_priorities, "MAX_TICKS", 100)
    metrics = planar_priorities.run(tmp_path / "planar", pairs=2, progress=False)
    required = {"time", "q", "velocity", "tool_height", "tool_angle", "pair", "weights"}
    runs = _check_runs(metrics, tmp_path / "planar", {"conflict", "feasible"}, required, "planar_priorities")
    arrays, meta = runs["conflict"]
    assert len(arrays["time"]) == sum(1 for _ in arrays["pair"]) <= 2 * 100
    last = arrays["pair"] == 1  # the last tick of the last pair is the reported equilibrium
    assert arrays["tool_height"][last][-1] == pytest.approx(metrics["conflict"]["height_first_last"][1], abs=1e-12)
    assert meta["dt_s"] == planar_priorities.DT


def test_talos_standing_writes_its_run(tmp_path):
    metrics = talos_standing.run(tmp_path / "standing", duration=0.1, progress=False)
    required = {"time", "q", "q_target", "com", "left_hand_position", "right_hand_position", "base_orientation"}
    runs = _check_runs(metrics, tmp_path / "standing", {"standing"}, required, "talos_standing")
    arrays, meta = runs["standing"]
    assert arrays["time"][0] == 0.0 and len(arrays["time"]) == round(0.1 / meta["dt_s"]) + 1
    assert meta["base"] == "floating"


@pytest.fixture(scope="module")
def robustness():
    spec = importlib.util.spec_from_file_location("robustness_scenario", ROBUSTNESS)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_robustness_writes_a_sampled_run_without_changing_it(robustness, tmp_path):
    out = tmp_path / "robustness"
    with RunOutputs(out) as outputs:
        metrics = robustness.run(ticks=200, physics=False, seed=3, trace_memory=False, progress=False, outputs=outputs)
        outputs.commit(metrics)
    required = {"time", "q", "q_target", "left_hand_position", "left_hand_orientation", "right_hand_target_position"}
    arrays, meta = _check_runs(metrics, out, {"random_targets"}, required, "robustness")["random_targets"]
    assert meta["stride"] == robustness.RECORD_EVERY and len(arrays["time"]) == 200 // robustness.RECORD_EVERY
    assert np.array_equal(arrays["tick"], np.arange(9, 200, 10))
    plain = robustness.run(ticks=200, physics=False, seed=3, trace_memory=False, progress=False)
    same = ("statuses", "worst_commanded_excess_rad", "worst_measured_excess_rad", "target_draws")
    assert {k: plain[k] for k in same} == {k: metrics[k] for k in same}  # recording changes nothing
    assert robustness.MAX_RECORDS * robustness.RECORD_EVERY < 100_000  # the long run is sampled sparser
