"""The priorities scenario (ch. 6) as a sweep: its targets are swept through its public API, and
the demonstrated priority decides which hand reaches."""

import pytest

from tpgmm_wbc.sweeps import SweepFileError, load_sweep, run_sweep

# A quick demonstration (1 s: both hands still reach) and 0.6 s reproductions.
QUICK = {"demonstration_s": 1.0, "duration_s": 0.6, "settled_s": 0.4}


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
