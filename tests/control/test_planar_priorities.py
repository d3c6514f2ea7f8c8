"""Thesis §6.3.4 on the planar 3-link arm: sweeping the hierarchy weights moves the solution
smoothly from one task to the other when they conflict, and keeps both errors negligible
when both are feasible (Figs. 6.9, 6.10, saved by the scenario)."""

import numpy as np
import pytest

from tpgmm_wbc.scenarios.planar_priorities import POINTING_DOWN, run

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def metrics(tmp_path_factory):
    return run(tmp_path_factory.mktemp("planar"), pairs=41)


def test_conflicting_tasks_move_smoothly_from_orientation_to_position(metrics):
    conflict = metrics["conflict"]
    height, angle = np.array(metrics["conflict_height"]), np.array(metrics["conflict_angle"])
    # (1, 0): pointing down exactly, the height as high as pointing down allows (0.6 of 0.8 m)
    assert conflict["orientation_error_first_last"][0] < 1e-6
    assert abs(height[0] - 0.6) < 1e-4
    # (0, 1): the height exactly, the tool as close to pointing down as that allows
    assert conflict["position_error_first_last"][1] < 1e-6
    # best effort of the secondary: links 1-2 up, 0.3 sin(a) = 0.8 - 0.9 (approached slowly: that
    # optimum is singular for the secondary, whose projected Jacobian vanishes there)
    assert abs(angle[-1] - np.arcsin(-1.0 / 3.0)) < 5e-3
    assert conflict["orientation_error_first_last"][1] > 1.0
    # smooth: monotone, no jump larger than a quarter of the range, every pair converged
    assert conflict["height_monotone"] and conflict["angle_monotone"]
    assert np.abs(np.diff(height)).max() < 0.25 * (height[-1] - height[0])
    assert np.abs(np.diff(angle)).max() < 0.25 * (angle[-1] - angle[0])
    assert ((height > height[0]) & (height < height[-1]))[1:-1].all()
    assert conflict["statuses"] == ["solved"]


def test_feasible_tasks_stay_fulfilled_for_every_weight_pair(metrics):
    feasible = metrics["feasible"]
    assert feasible["max_position_error"] < 1e-6  # m
    assert feasible["max_orientation_error"] < 1e-6  # rad
    assert feasible["max_final_speed"] < 1e-6
    assert feasible["statuses"] == ["solved"]


def test_joint_limits_hold_and_figures_are_saved(metrics):
    for case in ("conflict", "feasible"):
        assert metrics[case]["joint_limit_excess"] < 1e-9
    for path in metrics["figures"]:
        with open(path, "rb") as handle:
            assert handle.read(8) == b"\x89PNG\r\n\x1a\n"
    assert POINTING_DOWN == -np.pi / 2
