"""Thesis §6.3.4 on the planar 3-link arm, (6.6) as printed with projected means and, as in
the thesis, each weight pair starting where the previous one ended: sweeping the hierarchy
weights moves the solution from one task to the other when they conflict, and keeps both
errors negligible when both are feasible (Figs. 6.9, 6.10, saved by the scenario). The joint
form stays at the orientation-first solution under the same continuation."""

import numpy as np
import pytest

from tpgmm_wbc.scenarios.planar_priorities import MONOTONE_TOLERANCE, POINTING_DOWN, run

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def metrics(tmp_path_factory):
    return run(tmp_path_factory.mktemp("planar"), pairs=41, progress=False)


def test_conflicting_tasks_move_monotonically_from_orientation_to_position(metrics):
    conflict = metrics["conflict"]
    assert metrics["form"] == "thesis" and metrics["continuation"]
    height, angle = np.array(metrics["conflict_height"]), np.array(metrics["conflict_angle"])
    # (1, 0): pointing down exactly, the height as high as pointing down allows (0.6 of 0.8 m)
    assert conflict["orientation_error_first_last"][0] < 1e-6
    assert abs(height[0] - 0.6) < 1e-4
    # (0, 1): the height exactly, the tool as close to pointing down as that allows
    assert conflict["position_error_first_last"][1] < 1e-6
    assert abs(conflict["height_end_m"] - 0.8) < 1e-6
    # best effort of the secondary: links 1-2 up, 0.3 sin(a) = 0.8 - 0.9 (approached slowly: that
    # optimum is singular for the secondary, whose projected Jacobian vanishes there)
    assert abs(angle[-1] - np.arcsin(-1.0 / 3.0)) < 5e-3
    assert conflict["orientation_error_first_last"][1] > 1.0
    # monotone within the tolerance (the first pairs inherit pair 0's unfinished approach to
    # the singular configuration), with the check recomputed here
    assert MONOTONE_TOLERANCE == conflict["monotone_tolerance"] == 1e-5
    assert conflict["monotone"]
    assert np.diff(height).min() >= -MONOTONE_TOLERANCE and np.diff(angle).min() >= -MONOTONE_TOLERANCE
    # the whole way from 0.6 to 0.8 m and from pointing down to 0.34 rad below the horizontal
    assert height[-1] - height[0] > 0.199 and angle[-1] - angle[0] > 1.2
    # no jump larger than a quarter of the range; the middle of the sweep strictly between
    assert np.abs(np.diff(height)).max() < 0.25 * (height[-1] - height[0])
    assert np.abs(np.diff(angle)).max() < 0.25 * (angle[-1] - angle[0])
    assert 0.61 < height[20] < 0.7
    assert conflict["statuses"] == ["solved"]


def test_feasible_tasks_stay_fulfilled_for_every_weight_pair(metrics):
    feasible = metrics["feasible"]
    assert feasible["max_error"] < 1e-6  # m and rad
    assert feasible["max_position_error"] < 1e-6 and feasible["max_orientation_error"] < 1e-6
    assert feasible["max_final_speed"] < 1e-6 and feasible["unconverged_pairs"] == []
    assert feasible["statuses"] == ["solved"]


def test_joint_form_with_continuation_stays_at_the_orientation_solution(metrics):
    """Why (6.6) with projected means is the form of this hand-set blend: from the (1, 0)
    solution (a critical point of the height), the joint form never moves."""
    joint = metrics["joint_form"]["conflict"]
    assert metrics["joint_form"]["form"] == "joint" and joint["pairs"] == metrics["conflict"]["pairs"]
    heights = np.array(joint["heights"])
    assert np.abs(heights - 0.6).max() < 1e-4 and abs(joint["height_end_m"] - 0.6) < 1e-4
    assert np.abs(np.array(joint["angles"]) - POINTING_DOWN).max() < 1e-4
    assert metrics["conflict"]["height_end_m"] - joint["height_end_m"] > 0.19
    assert joint["statuses"] == ["solved"]


def test_joint_limits_hold_and_figures_are_saved(metrics):
    for case in ("conflict", "feasible"):
        assert metrics[case]["joint_limit_excess"] < 1e-9
    for path in metrics["figures"]:
        with open(path, "rb") as handle:
            assert handle.read(8) == b"\x89PNG\r\n\x1a\n"
