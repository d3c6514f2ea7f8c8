"""Learned priorities on G1 (thesis §6.3, issue 16, in progress): a strict hierarchy's
demonstration ranks its candidate first, and the learned blend reaches a target pair that
both hands can reach; the shipped stack file runs its skill."""

import numpy as np
import pytest

from tpgmm_wbc.control import ConfigurationLimit
from tpgmm_wbc.control.stack import StackFileError
from tpgmm_wbc.resources import tasks_dir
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
    assert left_first < right_first - 3.0  # measured: -73.9 against -56.5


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
    assert errors["primary_error_max_m"] < 0.01  # measured 0.04 cm
    assert errors["secondary_error_mean_m"] > 2 * errors["primary_error_max_m"]  # measured 7.6 cm
    assert run["statuses"] == {"ok": 4000}


def test_standing_on_its_feet_g1_reaches_a_reachable_pair_without_moving_its_feet(models):
    """Floating base, feet and horizontal CoM hard: the candidates built in their null space
    reach both hands (measured 0.11 cm), the feet stay (0.6 mm) and the robot stands."""
    run = pr.reproduce("g1", models["left"][2], pr.REACHABLE, base="floating")
    errors = pr._errors(run, "left")
    assert errors["primary_error_max_m"] < 0.01 and errors["secondary_error_max_m"] < 0.01
    assert not run["fell"] and run["foot_drift"].max() < 2e-3
    assert run["statuses"] == {"ok": 4000}


def test_standing_on_its_feet_the_learned_priority_decides_on_the_pair_both_cannot_reach(models):
    """Floating base: the primary within the issue's 1 cm (measured 0.36 cm; the knees reach
    their limit and saturate), the secondary gives way (15 cm), the feet stay, it stands."""
    run = pr.reproduce("g1", models["left"][2], pr.UNREACHABLE, base="floating")
    errors = pr._errors(run, "left")
    assert errors["primary_error_max_m"] < 0.01
    assert errors["secondary_error_mean_m"] > 5 * errors["primary_error_max_m"]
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
    assert skill.covariance == "per_task"
    configuration = [limit for limit in stack.limits if isinstance(limit, ConfigurationLimit)]
    for name in skill.task_names:  # the candidates saturate at the stack's joint position limits
        assert stack.task(name).saturation == configuration and configuration


def test_a_skill_covariance_that_is_not_known_is_named():
    content = pr.stack_content("g1", tasks_dir() / "models" / "g1_priorities_left.npz", covariance="diagonal")
    with pytest.raises(StackFileError, match=r"skills\[0\]\.covariance.*full, per_task"):
        load_stack(content)


def _kinematic_run(stack, lateral: float, seconds: float, joint: str | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``stack`` on a kinematic plant for ``seconds`` s, both hands' targets at the pair
    ``lateral`` m out: ``joint``'s commanded velocity (rad/s) over the last second (empty
    without ``joint``) and the hands' errors (m) at the end."""
    plant = KinematicPlant(stack)
    targets = pr._targets(pr._home_hands(stack), lateral)
    loop = ControlLoop(stack, plant)
    loop.start()
    for side, task in zip(("left", "right"), pr.TASKS):
        stack.task(task).set_target(targets[side])
    index = None if joint is None else stack.robot.joint_map.n_base_v + stack.robot.joint_names.index(joint)
    late = []
    for _ in range(int(round(seconds / stack.dt))):
        report = loop.tick()
        if index is not None and loop.time > seconds - 1.0:
            late.append(report.velocity[index])
    model = loop.model
    model.update(plant.q)
    errors = np.array([np.linalg.norm(targets[s] - model.frame_position(model.frame(pr.HANDS[s]))) for s in pr.HANDS])
    return np.array(late), errors


def _elbow_velocities_at_the_waist_pitch_bound(**overrides) -> tuple[np.ndarray, np.ndarray]:
    """The left elbow's velocity (rad/s) over 5-6 s and the hands' errors (m) at 6 s on a
    kinematic G1 with the shipped left-priority model on the pair both hands cannot reach
    (the waist pitch reaches its bound within 1 s)."""
    model = tasks_dir() / "models" / "g1_priorities_left.npz"
    stack = load_stack(pr.stack_content("g1", model, **overrides))
    return _kinematic_run(stack, pr.UNREACHABLE, 6.0, "left_elbow_joint")


def test_at_the_waist_pitch_bound_saturation_removes_the_chatter_of_the_thesis_reading():
    """The thesis's strict candidates ignore the joint limits: at the waist pitch's bound both
    keep asking for it and the QP's velocity changes sign every tick, even without physics.
    Saturated, the candidates leave the bound's joint still and the others take the primary."""
    thesis, _ = _elbow_velocities_at_the_waist_pitch_bound(saturation=False, covariance="full")
    shipped, errors = _elbow_velocities_at_the_waist_pitch_bound()
    assert np.std(thesis) > 1.0  # measured: 2.5 rad/s
    assert np.std(shipped) < 0.05  # measured: 0.006 rad/s
    assert errors[0] < 1e-3 and errors[1] > 0.03  # the left hand has priority (0.4 mm, 7.5 cm)


def _strict_teacher_errors(robot: str, lateral: float) -> np.ndarray:
    """Both hands' errors (m) after 4 s of the left-first strict hierarchy (the teacher's
    hand-set covariances, saturating) on a kinematic ``robot`` at the pair ``lateral`` m out."""
    stack = load_stack(pr.stack_content(robot))
    for j, name in enumerate(pr.CANDIDATES):
        stack.task(name).set_covariance((pr.DOMINANT if j == 0 else pr.OTHER) * np.eye(6))
    return _kinematic_run(stack, lateral, 4.0)[1]


def test_on_talos_the_strict_hierarchy_reaches_both_hands_of_the_unreachable_pair_of_g1():
    """Why the transfer shows no priority: the pair that G1 cannot reach with both hands is
    within both of Talos's hands at once (longer arms, no torso roll), even for the strict
    teacher, so no priority can show there; on G1 the same teacher leaves the secondary away."""
    talos = _strict_teacher_errors("talos", pr.UNREACHABLE)
    g1 = _strict_teacher_errors("g1", pr.UNREACHABLE)
    assert talos.max() < 1e-4  # measured: 3e-10 m
    assert g1[0] < 1e-3 and g1[1] > 0.02  # measured: 0.01 mm, 6.8 cm
