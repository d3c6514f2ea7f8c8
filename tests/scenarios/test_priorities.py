"""Learned priorities on G1 (thesis §6.3, issue 16, in progress): a strict hierarchy's
demonstration ranks its candidate first, and the learned blend reaches a target pair that
both hands can reach; the shipped stack file runs its skill."""

import numpy as np
import pytest

from tpgmm_wbc.runtime.loop import ControlLoop, KinematicPlant
from tpgmm_wbc.runtime.stack_file import load_stack
from tpgmm_wbc.scenarios import priorities as pr
from tpgmm_wbc.skills.priorities import PrioritySkill, learn


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    folder = tmp_path_factory.mktemp("priorities")
    out = {}
    for name, order in (("left", 0), ("right", 1)):
        demo = pr.demonstrate(order)
        model = learn([demo], pr.ORDERS)
        out[name] = (demo, model, model.save(folder / f"{name}.npz", demo.sizes))
    return out


def test_each_demonstration_ranks_its_own_hierarchy_first(models):
    assert models["left"][1].ranking() == [0, 1]
    assert models["right"][1].ranking() == [1, 0]
    left_first, right_first = models["left"][1].log_determinants()
    assert left_first < right_first - 3.0  # measured: -82.4 against -64.8


def test_the_demonstrated_primary_tracks_and_the_secondary_gives_way(models):
    demo = models["left"][0]
    late = demo.time > 0.8 * demo.time[-1]  # the references beyond both hands' reach together
    left, right = (np.linalg.norm(demo.rates[late][:, k : k + 3], axis=1).mean() for k in (0, 3))
    assert right > 3 * left


def test_a_reachable_pair_is_reached_with_the_learned_priorities(models):
    run = pr.reproduce("g1", models["left"][2], pr.REACHABLE, duration=6.0)
    errors = pr._errors(run, "left")
    assert errors["primary_error_max_m"] < 1e-3 and errors["secondary_error_max_m"] < 1e-3
    assert run["statuses"] == {"ok": 3000}


def test_on_the_pair_both_cannot_reach_the_learned_priority_decides(models):
    """Each hand alone reaches the unreachable pair's target; together they do not: the left
    model keeps the left hand within the issue's 1 cm and the right hand gives way."""
    run = pr.reproduce("g1", models["left"][2], pr.UNREACHABLE)
    errors = pr._errors(run, "left")
    assert errors["primary_error_max_m"] < 0.01  # measured 0.42 cm
    assert errors["secondary_error_mean_m"] > 2 * errors["primary_error_max_m"]  # measured 4.5 cm
    assert run["statuses"] == {"ok": 4000}


def test_standing_on_its_feet_g1_reaches_a_reachable_pair_without_moving_its_feet(models):
    """Floating base, feet and horizontal CoM hard: the candidates built in their null space
    reach both hands (measured 0.11 cm), the feet stay (0.6 mm) and the robot stands."""
    run = pr.reproduce("g1", models["left"][2], pr.REACHABLE, base="floating")
    errors = pr._errors(run, "left")
    assert errors["primary_error_max_m"] < 0.01 and errors["secondary_error_max_m"] < 0.01
    assert not run["fell"] and run["foot_drift"].max() < 2e-3
    assert run["statuses"] == {"ok": 4000}


def test_a_teacher_that_switches_priority_gives_a_model_whose_ranking_switches():
    demo = pr.demonstrate_switch()
    model = learn([demo], pr.ORDERS, n_components=pr.SWITCH_K, with_time=True)
    assert model.ranking(pr.SWITCH_TIME - 2.0) == [0, 1]  # left first
    assert model.ranking(pr.SWITCH_TIME + 4.0) == [1, 0]  # right first


def test_the_switch_duration_is_the_10_to_90_percent_time_of_a_logistic_transition():
    """d = e_left - e_right moving as a logistic of time scale tau: 10 % to 90 % takes
    2 tau ln 9 (closed form)."""
    time = np.arange(0.0, pr.SWITCH_DURATION, 0.02)
    tau, middle = 0.3, pr.SWITCH_TIME
    share = 1.0 / (1.0 + np.exp(-(time - middle) / tau))
    left, right = 0.01 + 0.02 * share, 0.03 - 0.02 * share
    run = {"time": time, "left_error": left, "right_error": right, "joint_speed": 0 * time, "statuses": {}}
    metrics = pr._switch_metrics(run)
    assert abs(metrics["switch_duration_s"] - 2 * tau * np.log(9)) < 0.03  # one sample
    assert abs(0.5 * (metrics["switch_start_s"] + metrics["switch_end_s"]) - middle) < 0.03


def test_the_shipped_stack_file_names_the_skill_and_its_model():
    stack = load_stack("g1_priorities")
    skill = next(s for s in stack.skills if isinstance(s, PrioritySkill))
    assert skill.task_names == ("left_first", "right_first")
    assert skill.model.ranking() == [0, 1]  # learned from a left-first demonstration


@pytest.mark.xfail(
    strict=True,
    reason="open: at the waist pitch's bound the QP's velocity changes sign every tick even without "
    "physics (the learned weights' dependence on q against the bound's multiplier; docs/priorities.md)",
)
def test_at_the_waist_pitch_bound_the_kinematic_blend_does_not_chatter():
    stack = load_stack("g1_priorities")  # the shipped model, QP damping 10
    plant = KinematicPlant(stack)
    targets = pr._targets(pr._home_hands(stack), 0.40)
    loop = ControlLoop(stack, plant)
    loop.start()
    elbow = stack.robot.joint_map.n_base_v + stack.robot.joint_names.index("left_elbow_joint")
    late = []
    for _ in range(int(round(6.0 / stack.dt))):
        for side, task in zip(("left", "right"), pr.TASKS):
            stack.task(task).set_target(targets[side])
        report = loop.tick()
        if loop.time > 5.0:
            late.append(report.velocity[elbow])
    assert np.std(late) < 0.05  # measured: 3.4 rad/s (the waist pitch at its bound from ~3.5 s)
