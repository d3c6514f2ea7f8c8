"""Sweeps of the sweeping scenario, run for real on tiny cells (2 demonstrations of 2 s, 0.3 s
reproductions): local workers and Ray give the serial run's metrics bit for bit, a failing
cell (and a failing learning) is a row with its error, an interrupted sweep resumes where it stopped, and the learning
is done once per learning key."""

import csv
import dataclasses
import json
import shutil
import sys
import types
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from tpgmm_wbc.scenarios.sweeping import sweep as sweeping
from tpgmm_wbc.sweeps import run_sweep
from tpgmm_wbc.sweeps.results import read_record
from tpgmm_wbc.sweeps.scenarios import SCENARIOS


def _records(out: Path) -> dict[str, dict]:
    ids = json.loads((out / "sweep.json").read_text())["cells"]
    return {cell_id: read_record(out, cell_id) for cell_id in ids}


def _rows(out: Path) -> list[dict]:
    with open(out / "results.csv", newline="") as stream:
        return list(csv.DictReader(stream))


def _resumed_from(source: Path, out: Path) -> Path:
    """``out`` holding ``source``'s learned model (and sweep record), as a rerun finds it."""
    out.mkdir(parents=True)
    shutil.copytree(source / "models", out / "models")
    shutil.copy(source / "sweep.json", out / "sweep.json")
    return out


def test_serial_sweep_records_every_cell_and_a_failed_one_with_its_error(serial):
    out, result = serial
    assert (result.cells, result.ran, result.ok, result.failed) == (4, 4, 2, 2)
    records = _records(out)
    for record in records.values():
        assert record["scenario"] == "sweeping" and record["experiment"] == "extrapolate"
        assert record["parameters"]["duration_s"] == 0.3 and record["wall_time_s"] > 0
        if record["parameters"]["shift_y_m"] == 0.5:
            assert record["status"] == "failed" and record["metrics"] == {}
            assert record["error"].startswith("UnreachableStartError: left hand start")
        else:
            assert record["status"] == "ok" and record["error"] is None
            # a demonstrated motion, kept within a centimetre in the area's frame
            assert 0 < record["metrics"]["area_position_rmse_m"] < 0.01
            assert record["metrics"]["head_to_sweep_point_m"] < 0.05
            assert "area_frame_match" in record["details"] and "tick_time_ms" not in record["details"]
    # one learning for the four cells, complete
    (learned,) = (out / "models").iterdir()
    assert (learned / "learned.json").is_file() and (learned / "model.npz").is_file()


def test_results_table_has_one_row_per_cell_in_the_design_order(serial):
    out, _ = serial
    rows = _rows(out)
    records = _records(out)
    assert [r["id"] for r in rows] == list(records)
    assert list(rows[0])[:4] == ["id", "turn_deg", "shift_x_m", "shift_y_m"]
    assert list(rows[0])[-5:] == ["area_position_rmse_m", "head_to_sweep_point_m", "status", "error", "wall_time_s"]
    assert [(float(r["turn_deg"]), float(r["shift_y_m"])) for r in rows] == [
        (-45.0, 0.0),
        (-45.0, 0.5),
        (0.0, 0.0),
        (0.0, 0.5),
    ]
    for row in rows:
        record = records[row["id"]]
        assert row["status"] == record["status"] and float(row["wall_time_s"]) == record["wall_time_s"]
        if row["status"] == "ok":
            assert float(row["area_position_rmse_m"]) == record["metrics"]["area_position_rmse_m"]
            assert row["error"] == ""
        else:
            assert row["area_position_rmse_m"] == "" and row["error"] == record["error"]


def test_figures_are_written_and_not_blank(serial):
    out, result = serial
    names = sorted(p.name for p in result.figures)
    assert names == ["curve_head_to_sweep_point_m_turn_deg.png", "heatmap_area_position_rmse_m_turn_deg_shift_y_m.png"]
    for path in result.figures:
        pixels = np.asarray(Image.open(path).convert("RGB"), dtype=float)
        assert pixels.shape[0] > 200 and pixels.std() > 10  # drawn, not a blank canvas
        # colour: the heatmap's tiles and the hatched failed ones, the curve's line
        assert (np.ptp(pixels, axis=2) > 60).mean() > 0.001


def _same_as(reference: Path, out: Path) -> None:
    expected, got = _records(reference), _records(out)
    for cell_id, record in got.items():
        for key in ("parameters", "status", "metrics", "error", "details"):
            assert record[key] == expected[cell_id][key], (out.name, cell_id, key)


def test_local_workers_give_the_serial_metrics(serial, spec, tmp_path):
    reference, _ = serial
    out = _resumed_from(reference, tmp_path / "local")
    result = run_sweep(spec, out=out, executor="local", workers=2, progress=False)
    assert (result.ran, result.ok, result.failed) == (4, 2, 2)
    _same_as(reference, out)


def test_ray_gives_the_serial_metrics_and_an_interrupted_ray_sweep_resumes(serial, spec, tmp_path):
    pytest.importorskip("ray")
    reference, _ = serial
    out = _resumed_from(reference, tmp_path / "ray")
    seen = []

    def interrupt_at_the_third(record):
        seen.append(record["id"])
        if len(seen) == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):  # a local Ray of 2 CPUs, started and stopped by the sweep
        run_sweep(spec, out=out, executor="ray", workers=2, progress=False, on_cell=interrupt_at_the_third)
    import ray

    assert not ray.is_initialized()  # stopped at the interrupt
    assert {i for i, r in _records(out).items() if r is not None} == set(seen)
    rest = run_sweep(spec, out=out, executor="serial", progress=False)
    assert (rest.ran, rest.ok, rest.failed) == (1, 2, 2)
    _same_as(reference, out)  # the three cells run on Ray too


def test_an_interrupted_sweep_resumes_with_the_rest_and_learns_once(spec, tmp_path):
    out = tmp_path / "interrupted"

    def interrupt(record):
        raise KeyboardInterrupt  # as Ctrl-C once the first cell is written

    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, out=out, executor="local", workers=2, progress=False, on_cell=interrupt)
    finished = {cell_id for cell_id, record in _records(out).items() if record is not None}
    assert 1 <= len(finished) < 4
    rows = _rows(out)  # the table is rebuilt at the interrupt: every cell, the unfinished ones empty
    assert len(rows) == 4 and sum(r["status"] != "" for r in rows) == len(finished)
    (learned,) = (out / "models").iterdir()  # learned once, by a worker, before the cells
    model = learned / "model.npz"
    stamp = model.stat().st_mtime_ns

    rerun = []
    result = run_sweep(spec, out=out, executor="serial", progress=False, on_cell=lambda r: rerun.append(r["id"]))
    assert set(rerun) == set(_records(out)) - finished  # only the rest
    assert (result.cells, result.ran, result.ok, result.failed) == (4, 4 - len(finished), 2, 2)
    assert all(r["status"] in ("ok", "failed") for r in _rows(out))
    assert model.stat().st_mtime_ns == stamp and len(list((out / "models").iterdir())) == 1  # not learned again

    again = run_sweep(spec, out=out, executor="serial", progress=False)
    assert again.ran == 0  # all finished, failed ones included
    retried = []
    run_sweep(spec, out=out, executor="serial", progress=False, retry_failed=True, on_cell=lambda r: retried.append(r))
    assert len(retried) == 2 and all(r["status"] == "failed" for r in retried)


def test_an_output_folder_of_something_else_is_refused(spec, tmp_path):
    from tpgmm_wbc.sweeps.runner import SweepFolderError

    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(SweepFolderError, match="the folder of an earlier sweep"):
        run_sweep(spec, out=tmp_path, executor="serial", progress=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]


# A learning that raises: the sweeping scenario's own learning, for real. A demonstration of
# 0.05 s is shorter than the scripted motion's two 1 s ramps, and the scenario's SweepMotion
# refuses it; its sweep module declares demonstrations of at least 2 s, so the test runs it
# through a stand-in that is the same module with that range widened (registered for this
# test only, in this process: the serial executor).
TOO_SHORT = 0.05  # s: less than the motion's two ramps


def _widened() -> types.ModuleType:
    """The sweeping scenario's sweep module, but accepting demonstrations from 0.05 s."""
    module = types.ModuleType("sweeping_short_demonstrations")
    module.__dict__.update({name: getattr(sweeping, name) for name in sweeping.__all__})
    module.PARAMETERS = tuple(
        dataclasses.replace(p, low=TOO_SHORT) if p.name == "demonstration_s" else p for p in sweeping.PARAMETERS
    )
    return module


def test_a_learning_that_fails_fails_its_cells_and_the_others_run(serial, spec, monkeypatch, tmp_path):
    reference, _ = serial
    module = _widened()
    monkeypatch.setitem(sys.modules, module.__name__, module)
    monkeypatch.setitem(SCENARIOS, "sweeping", module.__name__)
    # The too short learning first (the file's first parameter varies slowest), then the
    # reference's learning of 2 s demonstrations, already learned in the copied folder.
    spec["parameters"] = {"demonstration_s": [TOO_SHORT, 2.0], "turn_deg": [-45.0, 0.0]}
    spec["fixed"] = {key: value for key, value in spec["fixed"].items() if key != "demonstration_s"}
    spec["figures"] = []
    out = _resumed_from(reference, tmp_path / "failing")
    result = run_sweep(spec, out=out, executor="serial", progress=False)

    assert (result.cells, result.ran, result.ok, result.failed) == (4, 4, 2, 2)
    expected = _records(reference)
    for cell_id, record in _records(out).items():
        if record["parameters"]["demonstration_s"] == TOO_SHORT:
            assert record["status"] == "failed" and record["metrics"] == {}
            assert record["error"] == (
                f"learning failed: InputError: SweepMotion.ramp: expected at most half the duration {TOO_SHORT}, "
                "got 1.0"
            )
        else:  # the same cells as the reference's (same ids), with the same metrics
            assert record["status"] == "ok"
            assert record["metrics"] == expected[cell_id]["metrics"]
    rows = _rows(out)
    assert [(r["demonstration_s"], r["status"]) for r in rows] == [
        (str(TOO_SHORT), "failed"),
        (str(TOO_SHORT), "failed"),
        ("2.0", "ok"),
        ("2.0", "ok"),
    ]
    assert all(r["error"].startswith("learning failed: InputError: SweepMotion.ramp") for r in rows[:2])
    # nothing left of the failed learning: only the copied model folder, complete
    (learned,) = (out / "models").iterdir()
    assert (learned / "learned.json").is_file()
