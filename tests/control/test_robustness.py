"""Robustness, shortened: 2 000 ticks (4 s) of Talos in MuJoCo physics with random reachable
and unreachable hand targets (the 100 000-tick run is ``scenarios/robustness.py``)."""

import importlib.util
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "scenarios" / "robustness.py"


@pytest.fixture(scope="module")
def robustness():
    spec = importlib.util.spec_from_file_location("robustness_scenario", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_random_targets_in_physics_no_nan_no_exception_no_commanded_violation_flat_memory(robustness):
    metrics = robustness.run(ticks=2000, physics=True, seed=1)
    assert metrics["target_draws"]["reachable"] > 0 and metrics["target_draws"]["unreachable"] > 0
    assert metrics["nonfinite"] == 0 and metrics["exceptions"] == 0
    assert metrics["commanded_violations"] == 0 and metrics["worst_commanded_excess_rad"] <= 1e-9
    # Physics: joints thrown at their limits overshoot them a little (torque-limited, soft
    # PD, MuJoCo's soft limit constraints); bounded, and reported by the long run.
    assert metrics["worst_measured_excess_rad"] < 0.1
    assert set(metrics["statuses"]) <= {"ok", "partial"}
    memory = metrics["memory"]
    assert memory["traced_end_bytes"] - memory["traced_start_bytes"] < 200_000  # no per-tick accumulation
    assert memory["rss_end_bytes"] - memory["rss_start_bytes"] < 20_000_000


def test_random_targets_kinematic_plant_never_leaves_the_limits(robustness):
    metrics = robustness.run(ticks=2000, physics=False, seed=2, trace_memory=False)
    assert metrics["nonfinite"] == 0 and metrics["exceptions"] == 0
    assert metrics["commanded_violations"] == 0 and metrics["measured_violations"] == 0
    assert metrics["worst_measured_excess_rad"] <= 1e-9
