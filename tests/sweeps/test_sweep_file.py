"""Sweep files: every malformed one is refused before anything runs, naming the file, the key
and what was expected; the grid and random designs give the cells they describe."""

import math
from pathlib import Path

import numpy as np
import pytest

from tpgmm_wbc.scenarios.sweeping import sweep as sweeping_sweep
from tpgmm_wbc.sweeps import SweepFileError, available_sweeps, load_sweep
from tpgmm_wbc.sweeps.design import cell_id, cells, swept_values

BASE = {
    "scenario": "sweeping",
    "experiment": "extrapolate",
    "parameters": {"turn_deg": {"start": -90, "stop": 45, "num": 10}, "shift_y_m": [-0.1, 0.0, 0.1]},
    "metrics": ["area_position_rmse_m"],
    "figures": [{"kind": "heatmap", "x": "turn_deg", "y": "shift_y_m", "metric": "area_position_rmse_m"}],
}


def _with(**changes):
    content = {**BASE, **changes}
    return {k: v for k, v in content.items() if v is not None}


@pytest.mark.parametrize(
    "content, key, words",
    [
        (_with(scenario="juggling"), "scenario", "one of sweeping"),
        (_with(experiment="reproduce"), "experiment", "one of extrapolate, perturb, perturb_impedance"),
        (_with(design="latin"), "design", "one of grid, random"),
        (_with(samples=5), "samples", "only a random design"),
        (_with(design="random"), "design.samples", "required by design: random"),
        (_with(parameters=None), "parameters", "required key"),
        (_with(parameters={}), "parameters", "at least one swept parameter"),
        (_with(parameters={"turn": [0.0]}), "parameters.turn", "one of turn_deg, shift_x_m"),
        # a push parameter does not act on the extrapolation
        (_with(parameters={"push_force_y_N": [0.0]}), "parameters.push_force_y_N", "a known key"),
        (_with(parameters={"turn_deg": [0.0, 400.0]}), "parameters.turn_deg[1]", "a number in [-180, 180] deg"),
        (_with(parameters={"turn_deg": [0.0, 0.0]}), "parameters.turn_deg", "distinct values"),
        (_with(parameters={"turn_deg": "all"}), "parameters.turn_deg", "a list of values or {start, stop, num}"),
        (_with(parameters={"turn_deg": {"start": 0, "stop": 10}}), "parameters.turn_deg.num", "required key"),
        (_with(parameters={"turn_deg": {"start": 0, "stop": 10, "num": 0}}), "parameters.turn_deg.num", ">= 1"),
        (_with(parameters={"turn_deg": {"low": 0, "high": 10}}), "parameters.turn_deg.low", "one of start, stop"),
        (_with(parameters={"n_components": [2.5]}), "parameters.n_components[0]", "a whole number in [1, 40]"),
        (
            _with(parameters={"n_components": {"start": 2, "stop": 10, "num": 4}}),
            "parameters.n_components.num",
            "evenly spaced whole numbers",
        ),
        (
            _with(parameters={"turn_deg": {"start": -90, "stop": 90, "num": 1000}, "seed": list(range(20))}),
            "parameters",
            "at most 10000 cells",
        ),
        (_with(fixed={"turn_deg": 0.0}), "fixed.turn_deg", "not also swept"),
        (_with(fixed={"duration_s": -1.0}), "fixed.duration_s", "a number in [0.1, 30] s"),
        (_with(fixed={"speed": 1.0}), "fixed.speed", "a known key"),
        (_with(metrics=["recovery_time_s"]), "metrics[0]", "one of area_position_rmse_m"),
        (_with(metrics=[]), "metrics", "a list of at least 1"),
        (_with(figures=[{"kind": "pie", "x": "turn_deg", "metric": "area_position_rmse_m"}]), "figures[0].kind", ""),
        (
            _with(figures=[{"kind": "heatmap", "x": "turn_deg", "metric": "area_position_rmse_m"}]),
            "figures[0].y",
            "required key",
        ),
        (
            _with(figures=[{"kind": "curve", "x": "duration_s", "metric": "area_position_rmse_m"}]),
            "figures[0].x",
            "one of turn_deg, shift_y_m",
        ),
        (
            _with(figures=[{"kind": "heatmap", "x": "turn_deg", "y": "turn_deg", "metric": "area_position_rmse_m"}]),
            "figures[0].y",
            "other than x",
        ),
        (
            _with(figures=[{"kind": "curve", "x": "turn_deg", "metric": "head_to_sweep_point_m"}]),
            "figures[0].metric",
            "one of area_position_rmse_m",  # only the file's metrics can be drawn
        ),
        (_with(colour="red"), "colour", "one of scenario, experiment, design"),
    ],
)
def test_a_malformed_sweep_names_its_key(content, key, words):
    with pytest.raises(SweepFileError) as error:
        load_sweep(content)
    assert error.value.key == key, str(error.value)
    assert str(error.value).startswith(f"<dict>: {key}: expected") and words in str(error.value)


def test_random_design_keys_are_checked(tmp_path):
    with pytest.raises(SweepFileError, match=r"parameters.turn_deg.start: expected a known key here \(one of low"):
        load_sweep(_with(design="random", samples=4, parameters={"turn_deg": {"start": 0, "stop": 1, "num": 2}}))
    with pytest.raises(SweepFileError, match=r"parameters.turn_deg.high: expected at least low \(10.0\)"):
        load_sweep(_with(design="random", samples=4, parameters={"turn_deg": {"low": 10, "high": 0}}))


def test_a_file_is_named_in_its_errors_and_yaml_is_read_strictly(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("scenario: sweeping\nexperiment: extrapolate\nparameters:\n  turn_deg: [0, 500]\n")
    with pytest.raises(SweepFileError, match=rf"^{path}: parameters.turn_deg\[1\]: expected a number in \[-180"):
        load_sweep(path)
    path.write_text("scenario: sweeping\nscenario: sweeping\n")
    with pytest.raises(SweepFileError, match=r"bad.yaml: line 2: expected each key once"):
        load_sweep(path)
    with pytest.raises(SweepFileError, match=r"no_such.yaml: \(file\): expected an existing sweep file or one of"):
        load_sweep(tmp_path / "no_such.yaml")


def test_the_shipped_examples_are_valid():
    assert {"sweeping_extrapolation", "sweeping_push", "sweeping_learning", "priorities_reach"} <= set(
        available_sweeps()
    )
    for name in available_sweeps():
        sweep = load_sweep(name)
        assert Path(str(sweep.path)).name == f"{name}.yaml" and cells(sweep)
    extrapolation = load_sweep("sweeping_extrapolation")
    values = [c.params for c in cells(extrapolation)]
    assert len(values) >= 50  # the generalisation map
    turns = sorted({v["turn_deg"] for v in values})
    shifts = {v["shift_y_m"] for v in values}
    assert turns[0] == -90.0 and turns[-1] == 45.0 and min(shifts) < 0 < max(shifts)


def test_grid_is_the_cartesian_product_with_defaults_and_fixed_values():
    sweep = load_sweep(_with(fixed={"duration_s": 2.0}))
    values = swept_values(sweep)
    assert len(values) == 30
    assert [v["turn_deg"] for v in values[:3]] == [-90.0, -90.0, -90.0]  # the first parameter slowest
    assert [v["shift_y_m"] for v in values[:3]] == [-0.1, 0.0, 0.1]
    assert np.allclose(sorted({v["turn_deg"] for v in values}), np.linspace(-90, 45, 10))
    grid = cells(sweep)
    assert len({c.id for c in grid}) == 30
    defaults = sweeping_sweep.defaults()
    for c in grid:
        assert set(c.params) == set(defaults)
        assert c.params["duration_s"] == 2.0 and c.params["n_components"] == defaults["n_components"] == 10
    assert len({c.learning for c in grid}) == 1  # nothing swept changes the learning


def test_cell_ids_are_stable_and_depend_on_every_parameter():
    params = sweeping_sweep.defaults()
    first = cell_id("sweeping", "extrapolate", params)
    assert first == cell_id("sweeping", "extrapolate", dict(reversed(list(params.items()))))
    assert len(first) == 12 and first != cell_id("sweeping", "perturb", params)
    assert first != cell_id("sweeping", "extrapolate", params | {"duration_s": 7.0})


def test_random_design_draws_in_range_reproducibly():
    content = _with(
        design="random",
        samples=40,
        seed=3,
        parameters={"turn_deg": {"low": -90, "high": 45}, "n_components": {"low": 4, "high": 6}, "seed": [0, 1]},
        figures=None,
    )
    values = swept_values(load_sweep(content))
    assert values == swept_values(load_sweep(content)) and len(values) == 40
    assert values != swept_values(load_sweep(content | {"seed": 4}))
    turns = [v["turn_deg"] for v in values]
    assert all(-90 <= t <= 45 for t in turns) and max(turns) - min(turns) > 90
    assert {v["n_components"] for v in values} == {4, 5, 6}  # whole numbers, both ends included
    assert all(isinstance(v["n_components"], int) for v in values)
    assert {v["seed"] for v in values} == {0, 1}
    many = cells(load_sweep(content))
    assert len({c.learning for c in many}) == 6  # K x seed: the learnings a sweep shares
    assert not math.isnan(sum(turns))
