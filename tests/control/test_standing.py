"""Physics-level acceptance: Talos standing in MuJoCo (floating base, feet as hard
constraints, CoM task) while both hands track moving targets for 10 s."""

import numpy as np
import pytest

from tpgmm_wbc.runtime import load_stack
from tpgmm_wbc.runtime.loop import ControlLoop, TickStatus
from tpgmm_wbc.scenarios import talos_standing
from tpgmm_wbc.simulation import Simulator

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def standing():
    return talos_standing.simulate(duration=10.0, timing=False)


def test_talos_stands_10_s_while_both_hands_track_moving_targets(standing):
    metrics, data = standing
    assert metrics["ticks"] == 5000 and metrics["statuses"] == {"ok": 5000}
    assert not metrics["fallen"]
    assert metrics["pelvis_height_change_m"] < 0.01
    assert metrics["com_drift_horizontal_m"] < 0.01 and metrics["com_drift_vertical_m"] < 0.01
    assert metrics["foot_slip_m"] < 0.01
    for hand in ("left_hand", "right_hand"):
        # the targets sweep 10 cm circles: an idle hand would be centimetres off
        assert metrics["hand_tracking_error"][hand]["rms_m"] < 5e-3
        assert metrics["hand_tracking_error"][hand]["max_m"] < 1e-2
        assert np.ptp(data[f"{hand}_target"][:, 2]) > 0.09 and np.ptp(data[hand][:, 2]) > 0.09


def test_joint_limits_never_exceeded_in_the_standing_run(standing):
    metrics, data = standing
    assert metrics["joint_limit_violations"] == 0
    assert metrics["joint_limit_margin_min_rad"] >= -1e-6  # measured joints (physics)
    assert metrics["commanded_limit_margin_min_rad"] >= -1e-9  # commanded joint targets (QP)


def test_the_same_robot_falls_when_the_com_target_leaves_the_feet():
    """Control: the floor, the contacts and gravity are real; moving the CoM target 30 cm
    forward makes the robot fall, so 'no fall' above is the controller's doing."""
    stack = load_stack("talos_standing")
    sim = Simulator(stack.robot)
    loop = ControlLoop(stack, sim)
    loop.start()
    com = loop.model.com().copy()
    loop.targets = [(stack.task("com"), lambda t: com + [0.3 * min(t, 1.0), 0.0, 0.0], None)]
    for _ in range(1500):
        report = loop.tick()
        assert report.status in (TickStatus.OK, TickStatus.PARTIAL, TickStatus.HOLD_SOLVER)
        if sim.is_fallen():
            break
    assert sim.is_fallen()


def test_scenario_run_saves_metrics_and_plot(tmp_path):
    metrics = talos_standing.run(tmp_path, duration=0.5)
    assert (tmp_path / "metrics.json").is_file() and (tmp_path / "talos_standing.png").stat().st_size > 10_000
    assert metrics["ticks"] == 250 and not metrics["fallen"] and set(metrics["tick_time_ms"]) >= {"qp", "physics"}
