"""The priorities scenario (ch. 6) as a sweep: its targets are swept through its public API (a
cell's metrics are those of the scenario's own reproduction with the cell's values), and the
demonstrated priority decides which hand is the primary one."""

import pytest

from tpgmm_wbc.scenarios import priorities, priorities_sweep
from tpgmm_wbc.sweeps import SweepFileError, load_sweep, run_sweep
from tpgmm_wbc.sweeps.design import learning_id
from tpgmm_wbc.sweeps.models import model_file

# A quick demonstration (1 s: both hands still reach) and 0.6 s reproductions; targets also
# 0.1 m forward and 0.3 m up (not the defaults, so that they must reach the scenario).
QUICK = {"demonstration_s": 1.0, "duration_s": 0.6, "settled_s": 0.4, "forward_m": 0.1, "up_m": 0.3}


def test_a_priorities_sweep_is_checked_against_its_parameters():
    with pytest.raises(SweepFileError, match=r"parameters.turn_deg: expected a known key here \(one of lateral_m"):
        load_sweep({"scenario": "priorities", "experiment": "reproduce", "parameters": {"turn_deg": [0.0]}})
    with pytest.raises(SweepFileError, match=r"parameters.right_first\[0\]: expected a whole number in \[0, 1\]"):
        load_sweep({"scenario": "priorities", "experiment": "transfer", "parameters": {"right_first": [2]}})


def test_the_targets_are_swept_and_each_priority_learned_once(tmp_path):
    spec = {
        "scenario": "priorities",
        "experiment": "reproduce",
        "parameters": {"right_first": [0, 1], "lateral_m": [0.05, 0.6]},
        "fixed": QUICK,
        "figures": [{"kind": "curve", "x": "lateral_m", "metric": "secondary_error_max_m"}],
    }
    records = []
    result = run_sweep(spec, out=tmp_path, executor="serial", progress=False, on_cell=records.append)
    assert (result.cells, result.ok) == (4, 4)
    assert len(list((tmp_path / "models").iterdir())) == 2  # one learning per demonstrated priority
    error = {(r["parameters"]["right_first"], r["parameters"]["lateral_m"]): r["metrics"] for r in records}
    for first in (0, 1):
        near, far = error[(first, 0.05)], error[(first, 0.6)]
        # targets further out are further from both hands after 0.6 s
        assert far["primary_error_max_m"] > near["primary_error_max_m"]
        assert far["secondary_error_max_m"] > near["secondary_error_max_m"]
    assert records[0]["details"]["primary"] == "left" and records[-1]["details"]["primary"] == "right"

    # The last cell (the right hand first, 0.6 m out) again, through the scenario's public
    # API with the cell's values and the sweep's learned model: the same errors, bit for bit.
    last = records[-1]
    assert last["parameters"]["right_first"] == 1 and last["parameters"]["lateral_m"] == 0.6
    learned = tmp_path / "models" / learning_id("priorities", priorities_sweep.learning_key(last["parameters"]))
    run = priorities.reproduce("g1", model_file(learned), 0.6, duration=0.6, base="fixed", forward=0.1, up=0.3)
    settled = run["time"] >= 0.4
    assert last["metrics"]["primary_error_max_m"] == float(run["right_error"][settled].max())
    assert last["metrics"]["secondary_error_max_m"] == float(run["left_error"][settled].max())
    assert last["metrics"]["secondary_error_mean_m"] == float(run["left_error"][settled].mean())
