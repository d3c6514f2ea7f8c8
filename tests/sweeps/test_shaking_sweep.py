"""The shaking scenario (ch. 5) as a sweep: the bottle's pose is swept through the scenario's
public API, everything a cell needs is read from the learned folder (the same metrics in this
process, in a worker process and when learned anew here), and a bottle out of reach is seen."""

import json
import shutil

import numpy as np
import pytest

from tpgmm_wbc.errors import FileFormatError
from tpgmm_wbc.learning.storage import read_archive, write_archive
from tpgmm_wbc.scenarios.shaking import learning
from tpgmm_wbc.scenarios.shaking import sweep as shaking_sweep
from tpgmm_wbc.scenarios.shaking.motion import ShakeMotion
from tpgmm_wbc.scenarios.shaking.reproduction import reproduce
from tpgmm_wbc.scenarios.shaking.scene import NOMINAL_BOTTLE, build_scene
from tpgmm_wbc.scenarios.shaking.teacher import bottle_poses, demonstrations
from tpgmm_wbc.sweeps import SweepFileError, load_sweep, run_sweep

# Two demonstrations with a 1 s shake; 5.5 s reproductions: long enough for the grasp (the
# demonstrations grasp at about 5 s), too short for the shake.
QUICK = {"n_demonstrations": 2, "shake_s": 1.0, "duration_s": 5.5}
#: The nominal bottle, and one 30 cm further away: out of the arms' reach.
SPEC = {
    "scenario": "shaking",
    "experiment": "reproduce",
    "parameters": {"shift_x_m": [0.0, 0.3]},
    "fixed": QUICK,
    "figures": [{"kind": "curve", "x": "shift_x_m", "metric": "grasp_position_error_m"}],
}


def _same(a: dict, b: dict) -> bool:
    """Equal, bit for bit, NaN included (as JSON text: NaN is written alike)."""
    return json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    """``(out, records by shift_x_m)`` of :data:`SPEC` run serially in this process."""
    out = tmp_path_factory.mktemp("shaking") / "serial"
    records = []
    result = run_sweep(SPEC, out=out, executor="serial", progress=False, on_cell=records.append)
    assert (result.cells, result.ok) == (2, 2)
    return out, {r["parameters"]["shift_x_m"]: r for r in records}


def test_a_shaking_sweep_is_checked_against_its_parameters():
    assert load_sweep("shaking_bottle").scenario == "shaking"  # the shipped example validates
    with pytest.raises(SweepFileError, match=r"parameters.yaw_deg\[0\]: expected a number in \[-90, 90\] deg"):
        load_sweep({"scenario": "shaking", "experiment": "reproduce", "parameters": {"yaw_deg": [120.0]}})
    with pytest.raises(SweepFileError, match=r"parameters.lateral_m: expected a known key here \(one of shift_x_m"):
        load_sweep({"scenario": "shaking", "experiment": "reproduce", "parameters": {"lateral_m": [0.1]}})


@pytest.mark.slow
def test_the_nominal_bottle_is_grasped_and_one_out_of_reach_is_not(serial):
    out, records = serial
    near, far = records[0.0]["metrics"], records[0.3]["metrics"]
    assert near["grasp_position_error_m"] < 0.015  # within the grasp's tolerance: it engaged
    assert records[0.0]["details"]["grasp_engaged"]
    assert far["grasp_position_error_m"] > 0.1 and not records[0.3]["details"]["grasp_engaged"]
    assert np.isnan(near["shoulder_amplitude_ratio"])  # the run ends before the shake
    assert near["qp_not_ok_ticks"] == 0
    learned = next((out / "models").iterdir())
    assert {p.name for p in learned.iterdir()} >= {
        "P2.npz",
        "joint_frame_only.npz",
        "bottle_frame_only.npz",
        "aligned.npz",
    }


@pytest.mark.slow
def test_a_cell_equals_the_scenario_run_directly_with_a_learning_of_this_process(serial, tmp_path):
    """The same parameters through the scenario's public API: demonstrations, DTW, models,
    one reproduction; the aligned demonstrations read back from the learned folder are the
    ones learned here, and the cell's metrics are this run's, bit for bit."""
    out, records = serial
    scene = build_scene()
    runs = demonstrations(scene, bottle_poses(2, NOMINAL_BOTTLE, seed=0), seed=1, motion=ShakeMotion(shake=1.0))
    aligned = learning.align_runs(scene.robot, runs)
    models, _ = learning.learn_models(scene.robot, aligned, ("P2",))
    model_file = models["P2"].save(tmp_path / "P2.npz")
    loaded = learning.AlignedDemonstrations.load(next((out / "models").iterdir()) / shaking_sweep.ALIGNED)
    assert np.array_equal(loaded.alignment.features, aligned.alignment.features)
    assert all(np.array_equal(a, b) for a, b in zip(loaded.alignment.paths, aligned.alignment.paths))
    assert all(np.array_equal(a.q, b.q) for a, b in zip(loaded.demos, aligned.demos))
    assert (loaded.phases, loaded.frequency, loaded.amplitude) == (aligned.phases, aligned.frequency, aligned.amplitude)
    pose = shaking_sweep.bottle({"shift_x_m": 0.0, "shift_y_m": 0.0, "yaw_deg": 0.0})
    assert pose == NOMINAL_BOTTLE
    log = reproduce(scene, model_file, pose, QUICK["duration_s"])
    direct = shaking_sweep.cell_metrics(log, pose, aligned)
    assert _same(direct, records[0.0]["details"])


@pytest.mark.slow
@pytest.mark.parametrize("executor", ["local", "ray"])
def test_worker_processes_read_the_learned_folder_and_give_the_same_metrics(serial, tmp_path, executor):
    """The nominal cell again in one worker process: a local worker reads the learned folder
    from disk, a Ray worker gets it as bytes (its object store) and unpacks it into a
    temporary folder of its own."""
    if executor == "ray":
        pytest.importorskip("ray")
    out, records = serial
    shutil.copytree(out / "models", tmp_path / "models")  # the learning only: the cell runs again
    shutil.copy(out / "sweep.json", tmp_path)
    spec = SPEC | {"parameters": {"shift_x_m": [0.0]}}  # the same cell (its id is its parameters')
    again = []
    result = run_sweep(spec, out=tmp_path, executor=executor, workers=1, progress=False, on_cell=again.append)
    assert (result.cells, result.ran, result.ok) == (1, 1, 1)
    (record,) = again
    assert record["id"] == records[0.0]["id"]
    assert _same(record["metrics"], records[0.0]["metrics"]) and _same(record["details"], records[0.0]["details"])


@pytest.mark.slow
def test_an_aligned_file_that_does_not_fit_is_refused(serial, tmp_path):
    out, _ = serial
    learned = next((out / "models").iterdir())
    with pytest.raises(FileFormatError, match="holds a 'tpgmm', expected a 'aligned_demonstrations'"):
        learning.AlignedDemonstrations.load(learned / "P2.npz")
    arrays, header = read_archive(learned / shaking_sweep.ALIGNED, learning.ALIGNED_KIND)
    arrays["path_lengths"] = arrays["path_lengths"][:-1]  # one demonstration's path left out
    bad = write_archive(tmp_path / "bad.npz", learning.ALIGNED_KIND, arrays, header["metadata"])
    with pytest.raises(FileFormatError, match="inconsistent aligned-demonstrations arrays"):
        learning.AlignedDemonstrations.load(bad)
