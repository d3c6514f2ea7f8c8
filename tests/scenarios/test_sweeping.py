"""The sweeping scenario end to end, shortened: 4 demonstrations of 8 s, learning, and 3 s
of each experiment on Talos in MuJoCo; thresholds from the issue where the short run meets them."""

import json
import shutil
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from tpgmm_wbc.learning.storage import load_dataset, load_model
from tpgmm_wbc.scenarios import sweeping
from tpgmm_wbc.skills.bimanual.recording import BimanualRecording

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweeping")
    metrics = sweeping.run(out, "all", duration=3.0, progress=False, bic=False)
    return out, metrics


def test_files_round_trip(result):
    out, metrics = result
    assert json.loads((out / "metrics.json").read_text())["reproduce"]["statuses"] == metrics["reproduce"]["statuses"]
    recording = BimanualRecording.load(out / "demonstrations" / "demonstration_0.npz")
    assert recording.rate == pytest.approx(100.0) and recording.time[-1] == pytest.approx(8.0)
    dataset = load_dataset(out / "dataset_P2.npz")
    assert len(dataset) == 4 and dataset[0].data.shape[1] == 15 and len(dataset[0].frames) == 2
    assert load_model(out / "model_P1.npz").n_frames == 1
    assert all(
        (out / name).is_file()
        for name in (
            "fig_4_5_positions.png",
            "fig_4_8_push_orientation.png",
            "fig_perturb_relative_error.png",
            "fig_4_10_extrapolation_area.png",
        )
    )


def test_both_models_keep_their_components(result):
    """EM, run to convergence, must not merge the mixture into a few broad components (the
    GMR would lose the sweep): at least half of K = 10 keep a weight, none more than 40 %."""
    for name in ("P1", "P2"):
        learned = result[1]["learning"][name]
        assert learned["em_converged"], name
        assert learned["components_with_weight"] >= 5 and learned["largest_prior"] < 0.4, name


def test_reproduce_follows_the_demonstration(result):
    m = result[1]["reproduce"]
    assert set(m["statuses"]) == {"ok"}
    assert m["joint_limits"]["commanded_beyond_limit_ticks"] == 0
    for hand in ("left", "right"):
        assert m["tracking"][hand]["position_rmse_m"] < 0.02  # the aim
        assert m["tracking"][hand]["orientation_rmse_deg"] < 5.0  # the aim


def test_reproduce_does_not_ring(result):
    """The issue's aim: at most 0.5 % of each hand position's variance above 1.5 Hz (the
    former soft position servos gave 3.9 % and 4.8 %)."""
    m = result[1]["reproduce"]["smoothness"]
    assert m["cutoff_hz"] == 1.5
    for hand in ("left", "right"):
        assert m["high_frequency_share"][hand] < 0.005, hand


def test_perturb_other_hand_frame_keeps_the_hands_together(result):
    m = result[1]["perturb"]
    assert m["execution"] == "tracking"
    assert m["P2"]["right_hand_displacement_max_m"] > 2e-3  # the stiff joint layer gives millimetres
    # With P = 2 the left hand follows the displaced right hand (Fig. 4.7).
    assert m["P2"]["left_hand_displacement_max_m"] > 1.5 * m["P1"]["left_hand_displacement_max_m"]
    assert m["P2_over_P1"]["relative_position_error_base_frame_mean"] < 1.0  # short run: 0.90


def test_the_impedance_loop_lets_the_push_move_the_hand_by_the_thesis_gains(result):
    """perturb_impedance: the push (40 N) is resisted by the right arm's learned stiffness
    (250 N/m, F/Kp = 16 cm at rest), not by the joints: the hand moves by centimetres and
    the left follows with P = 2 (the short run ends 1.2 s after the release: P = 2 takes
    about 1.1 s to come back, the full run's figure). The thesis's gains are those of a unit
    mass; on the arms' apparent mass (kilograms) they are underdamped."""
    m = result[1]["perturb_impedance"]
    assert m["execution"] == "impedance" and m["compliance"] == 1.0
    assert 0.04 < m["P1"]["right_hand_displacement_max_m"] < 0.25
    assert m["P2"]["left_hand_displacement_max_m"] > 2.0 * m["P1"]["left_hand_displacement_max_m"]
    assert m["P2_over_P1"]["relative_position_error_mean"] < 1.0
    for name in ("P1", "P2"):
        assert set(m[name]["statuses"]) == {"ok"}, name
    for hand in m["impedance"].values():
        assert min(hand["apparent_mass_kg"]) > 1.0 and max(hand["damping_ratio"]) < 1.0
        assert hand["unit_mass_damping_ratio"] > 1.0  # overdamped as the thesis chose them (4.3.1)


def test_perturb_with_ideal_tracking_keeps_the_relative_pose(result):
    """The learned coupling alone (no arm dynamics): the right hand moved 8 cm and turned
    5 deg for 0.9 s. With P = 2 the left hand follows in position and orientation, so both
    relative errors shrink, and the pair comes back after release. (With the position-
    orientation covariance kept, ``pose_coupling=True``, the angle ratio is 1.4 here.)"""
    m = result[1]["perturb"]["ideal_tracking"]
    assert m["P1"]["relative_angle_error_mean_deg"] == pytest.approx(5.0)  # P = 1 does not follow at all
    assert m["P2_over_P1"]["relative_angle_error_mean"] < 0.8  # short run: 0.64
    assert m["P2_over_P1"]["relative_position_error_mean"] < 0.8  # short run: 0.62
    assert m["P2"]["recovery_time_s"] < 1.0 and m["P2"]["relative_angle_error_after_release_max_deg"] < 4.0


def test_extrapolate_turns_the_hands_with_the_area(result):
    m = result[1]["extrapolate"]
    assert set(m["statuses"]) == {"ok"}
    for hand in ("left", "right"):
        assert m["yaw_offset_rad"][hand] == pytest.approx(np.deg2rad(-45.0), abs=0.1)
        assert m["area_frame_match"][hand]["position_rmse_m_mean_over_demos"] < 0.02
    assert m["head_to_sweep_point_min_m"] < 0.03


def test_summary_gives_the_acceptance_numbers_and_the_tick_breakdown(result):
    metrics = result[1]
    text = sweeping.summary(metrics)
    left = metrics["reproduce"]["tracking"]["left"]
    assert f"left {100 * left['position_rmse_m']:.2f} cm" in text
    assert f"relative angle {metrics['perturb']['P2_over_P1']['relative_angle_error_mean']:.2f}" in text
    predicted = metrics["perturb"]["coupling"]["predicted_steady_state_P2_over_P1"]
    assert f"steady state predicts P2/P1 angle {predicted['relative_angle_error']:.2f}" in text
    for stage in ("task parameters", "TP-GMM", "QP build", "QP solve", "physics", "total"):
        assert stage in text
    assert f"tick {metrics['control_tick_ms']:.2f}" in text
    assert f"relative angle {metrics['perturb_impedance']['P2_over_P1']['relative_angle_error_mean']:.2f}" in text
    partial = {k: v for k, v in metrics.items() if k not in ("perturb", "perturb_impedance", "extrapolate")}
    assert "perturb" not in sweeping.summary(partial) and "reproduce" in sweeping.summary(partial)


def test_ideal_tracking_refuses_a_malformed_push(result):
    from tpgmm_wbc.errors import NonFiniteError, ShapeError
    from tpgmm_wbc.scenarios.sweeping import experiments

    out = result[0]
    model = load_model(out / "model_P2.npz")
    recording = BimanualRecording.load(out / "demonstrations" / "demonstration_0.npz")
    with pytest.raises(ShapeError, match="shift"):
        experiments.ideal_tracking(model, recording, duration=0.01, shift=(0.0, -0.08))
    with pytest.raises(NonFiniteError, match="twist"):
        experiments.ideal_tracking(model, recording, duration=0.01, twist=float("nan"))


@pytest.mark.parametrize("push", ["shift", "twist"])
def test_learned_coupling_predicts_the_settled_ideal_tracking_ratio(result, push):
    """Two ways to one number: the steady-state P2/P1 ratio of the relative pose's error that
    the learned coupling predicts (linear, from the attractors' Jacobians, HandCoupling)
    against the ideal-tracking closed loop, once the spring–dampers have settled (second
    half of the push). Full run: 0.63 / 0.64 (shift), 0.50 / 0.51 (twist)."""
    from tpgmm_wbc.scenarios.sweeping import experiments
    from tpgmm_wbc.scenarios.sweeping.reproduction import Push

    out, metrics = result
    model = load_model(out / "model_P2.npz")
    recording = BimanualRecording.load(out / "demonstrations" / "demonstration_0.npz")
    p = metrics["perturb"]["push"]
    window = Push(start=p["start_s"], duration=p["duration_s"])
    only = {"shift": {"twist": 0.0}, "twist": {"shift": (0.0, 0.0, 0.0)}}[push]
    pushed = experiments.ideal_tracking(model, recording, window, 3.0, **only)
    base = experiments.ideal_tracking(model, recording, window, 3.0, shift=(0.0, 0.0, 0.0), twist=0.0)
    _, angle, position = experiments.relative_errors(pushed, base)
    t = pushed["time"]
    settled = (t >= window.start + 0.5 * window.duration) & (t < window.start + window.duration)
    if push == "shift":
        measured = position[settled].mean() / np.linalg.norm(experiments.IDEAL_SHIFT)
    else:
        measured = angle[settled].mean() / np.deg2rad(experiments.IDEAL_TWIST)
    predicted = experiments.coupling_report(model, base, experiments.area_of(recording), window)
    key = {"shift": "relative_position_error", "twist": "relative_angle_error"}[push]
    assert measured == pytest.approx(predicted["predicted_steady_state_P2_over_P1"][key], abs=0.05)
    assert 0.2 < predicted["left_follows_right"]["position"][1] < 0.95  # the left follows (Fig. 4.7), not fully
    assert metrics["perturb"]["coupling"]["predicted_steady_state_P2_over_P1"][key] == pytest.approx(
        predicted["predicted_steady_state_P2_over_P1"][key], abs=0.1
    )


def test_a_rerun_of_one_experiment_leaves_only_its_files(result, tmp_path, monkeypatch):
    """Rerun ``reproduce`` alone into a copy of the full run's folder: the figures of perturb
    and extrapolate go, and the folder holds exactly the files the new metrics list. (The
    demonstrations are the saved ones, to skip the 30 s of the teacher.)"""
    source, metrics = result
    out = tmp_path / "sweeping"
    shutil.copytree(source, out)
    runs = [
        SimpleNamespace(
            recording=BimanualRecording.load(source / "demonstrations" / f"demonstration_{i}.npz"),
            statuses=metrics["teacher"][f"demonstration_{i}"]["statuses"],
        )
        for i in range(metrics["demonstrations"])
    ]
    monkeypatch.setattr(sweeping, "demonstrations", lambda scene, areas, seed=1, progress=None: runs)
    rerun = sweeping.run(out, "reproduce", duration=0.5, progress=False, bic=False)
    files = sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file())
    assert "fig_4_7_push_position.png" not in files and "fig_4_10_extrapolation_area.png" not in files
    assert files == sorted(rerun["files"])
    assert "fig_4_5_positions.png" in files and "demonstrations/demonstration_3.npz" in files
    assert all(Path(p).parent == out and Path(p).is_file() for p in rerun["figures"])
    assert set(json.loads((out / "metrics.json").read_text())) == set(rerun)
    assert [p.name for p in tmp_path.iterdir()] == ["sweeping"]
