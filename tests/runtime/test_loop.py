"""The control loop on MuJoCo physics: tracking, the per-tick timing breakdown, and the
holds (NaN in the measured state or a model output, failed QP, errors in user code), each
holding the robot with zero velocity and a reason instead of commanding it."""

from pathlib import Path

import numpy as np
import pytest

from tpgmm_wbc.errors import InputError
from tpgmm_wbc.learning.storage import save_model
from tpgmm_wbc.learning.tpgmm import TPGMM
from tpgmm_wbc.robots import load_robot
from tpgmm_wbc.runtime import load_stack
from tpgmm_wbc.runtime.loop import ControlLoop, KinematicPlant, SimulatedPlant, TickStatus
from tpgmm_wbc.scenarios.talos_standing import CircleTarget
from tpgmm_wbc.simulation import Simulator


@pytest.fixture(scope="module")
def talos_fixed():
    return load_robot("talos", base="fixed")


def _loop(robot, stack="talos_hands", **kwargs):
    stack = load_stack(stack, robot=robot)
    sim = Simulator(robot)
    loop = ControlLoop(stack, sim, **kwargs)
    loop.start()
    return loop, sim


class GlitchingSensor(SimulatedPlant):
    """The real simulation, read through a sensor that returns NaN during a time window."""

    def __init__(self, sim, dt, start, end, index=10):
        super().__init__(sim, dt)
        self.window = (start, end)
        self.index = index

    def state(self):
        q, v = super().state()
        if self.window[0] <= self.sim.time < self.window[1]:
            q = q.copy()
            q[self.index] = np.nan
        return q, v


def test_hand_reaches_a_static_target_in_physics_and_timing_breakdown(talos_fixed):
    loop, sim = _loop(talos_fixed, timing=True)
    start = sim.frame_pose("left_tool").position
    target = start + np.array([0.05, 0.05, 0.05])
    hand = loop.stack.task("left_hand")
    hand.set_target(target, hand.target[:4])  # keep the orientation, move the point 8.7 cm
    unusual = loop.run(1500)  # 3 s (a step of 8.7 cm rings for ~1 s through the soft arm PD)
    assert unusual == []
    assert np.linalg.norm(sim.frame_pose("left_tool").position - target) < 1e-3
    timing = loop.last.timing
    stages = ("kinematics", "targets", "models", "qp", "command", "physics")
    assert all(getattr(timing, s) > 0 for s in stages)
    assert sum(getattr(timing, s) for s in stages) <= timing.total + 1e-9
    assert set(timing.solve) == {
        "kinematics",
        "limits",
        "solve",
        "build",
        "qp_solver",
        "total",
    }  # the controller's own split
    assert timing.solve["build"] + timing.solve["qp_solver"] == pytest.approx(timing.solve["solve"])
    # the physics ran at 1 kHz under the 2 ms tick: two steps per tick
    assert loop.plant.steps == 2 and abs(sim.time - 3.0) < 1e-9


def test_commands_are_the_qp_velocity_and_the_pose_at_the_end_of_the_tick(talos_fixed):
    loop, sim = _loop(talos_fixed)
    hand = loop.stack.task("right_hand")
    hand.set_target(sim.frame_pose("right_tool").position + [0.0, 0.0, 0.1], hand.target[:4])
    q, _ = sim.robot_state()
    report = loop.tick()
    assert report.status is TickStatus.OK and np.abs(report.velocity).max() > 0.05
    np.testing.assert_array_equal(sim.controller.v_target, report.velocity)
    np.testing.assert_allclose(sim.controller.q_target, q + report.velocity * loop.dt, atol=1e-15)


def test_nan_in_the_measured_state_holds_the_robot_and_says_why(talos_fixed):
    """A sensor returns NaN for 0.5 s while the hand follows a moving target: every tick of
    the glitch commands zero velocity at the last commanded pose and says why; the arm comes
    to rest there (the soft arm PD rings for a few tenths of a second); then the loop resumes."""
    stack = load_stack("talos_hands", robot=talos_fixed)
    sim = Simulator(talos_fixed)
    plant = GlitchingSensor(sim, stack.dt, start=0.5, end=1.0)
    circle = CircleTarget(sim.frame_pose("left_tool").position, radius=0.05, frequency=0.5)
    hand = stack.task("left_hand")
    loop = ControlLoop(stack, plant, targets={"left_hand": lambda t: (circle(t), hand.target[:4])})
    loop.start()
    assert loop.run(250) == []  # 0.5 s of tracking
    assert np.abs(sim.controller.v_target).max() > 0.05
    held_at = sim.controller.q_target.copy()
    kinematics = talos_fixed.kinematics()
    kinematics.update(held_at)
    held_hand = kinematics.frame_pose("left_tool").position
    deviation = []
    reports = []
    for _ in range(250):  # the 0.5 s glitch
        reports.append(loop.tick())
        deviation.append(np.linalg.norm(sim.frame_pose("left_tool").position - held_hand))
        np.testing.assert_array_equal(sim.controller.v_target, 0.0)  # zero velocity ...
        np.testing.assert_array_equal(sim.controller.q_target, held_at)  # ... at the last commanded pose
    assert all(r.status is TickStatus.HOLD_STATE and not r.velocity.any() for r in reports)
    assert "measured state q" in reports[0].reason and "[10]" in reports[0].reason and "nan" in reports[0].reason
    assert max(deviation) < 0.02 and deviation[-1] < 0.01
    assert np.abs(sim.robot_state()[1]).max() < 0.05  # at rest
    assert loop.run(500) == []  # the sensor is back: tracking resumes
    assert np.linalg.norm(sim.frame_pose("left_tool").position - circle(loop.elapsed)) < 5e-3


def _reach_model(folder: Path) -> Path:
    rng = np.random.default_rng(1)
    t = np.linspace(0.0, 2.0, 100)
    demos = [
        np.column_stack(
            [
                t,
                0.45 + 0.04 * t + 0.002 * rng.normal(size=t.size),
                0.36 + 0.002 * rng.normal(size=t.size),
                0.93 + 0.02 * np.sin(np.pi * t),
            ]
        )
        for _ in range(4)
    ]
    return save_model(folder / "reach.npz", TPGMM.fit([np.vstack(demos)], 3), {"outputs": {"left_hand": [1, 2, 3]}})


def _learned_stack(tmp_path, robot):
    _reach_model(tmp_path)
    content = {
        "robot": "talos",
        "base": "fixed",
        "tick": 0.002,
        "tasks": [
            {
                "name": "left_hand",
                "type": "position",
                "frame": "left_tool",
                "gain": 50.0,
                "weight": {"model": "reach.npz", "output": "left_hand", "scale": 1e-4},
            },
            {"name": "posture", "type": "posture", "gain": 5.0, "weight": 1e-3},
        ],
    }
    path = tmp_path / "learned.yaml"
    import yaml

    path.write_text(yaml.safe_dump(content))
    return load_stack(path, robot=robot)


def test_learned_weight_drives_the_hand_along_the_model(tmp_path, talos_fixed):
    stack = _learned_stack(tmp_path, talos_fixed)
    sim = Simulator(talos_fixed)
    loop = ControlLoop(stack, sim, timing=True)
    assert loop.run(500) == []  # 1 s along the learned path
    (model,) = stack.skills
    (learned,) = model.bindings
    mean, _ = model.output(learned.dims)
    np.testing.assert_allclose(stack.task("left_hand").target, mean)
    assert loop.last.timing.models > 0
    # the model's input is the loop time: the target at the end is the path's point at t ~ 1 s
    assert abs(mean[0] - (0.45 + 0.04 * 1.0)) < 5e-3
    assert np.linalg.norm(sim.frame_pose("left_tool").position - mean) < 5e-3


@pytest.mark.filterwarnings("ignore:overflow encountered", "ignore:invalid value encountered")
def test_nan_or_degenerate_model_output_holds_the_robot_and_says_why(tmp_path, talos_fixed):
    stack = _learned_stack(tmp_path, talos_fixed)
    sim = Simulator(talos_fixed)
    (model,) = stack.skills
    frames = {"b": np.zeros((1, 4))}

    def update(loop):  # the model's frame comes from a (faulty) measurement
        model.set_frames(A_pinv=np.eye(4)[None], b=frames["b"])

    loop = ControlLoop(stack, sim, update=update)
    assert loop.run(50) == []
    held_at = sim.controller.q_target.copy()
    frames["b"] = np.array([[0.0, np.nan, 0.0, 0.0]])  # NaN task parameters: the output is undefined
    report = loop.tick()
    assert report.status is TickStatus.HOLD_MODEL and "reach.npz" in report.reason, report.reason
    assert not report.velocity.any() and not sim.controller.v_target.any()
    np.testing.assert_array_equal(sim.controller.q_target, held_at)
    frames["b"] = np.array([[0.0, 1e200, 0.0, 0.0]])  # overflowing frame: a degenerate (singular) output
    report = loop.tick()
    assert report.status is TickStatus.HOLD_MODEL and "output left_hand" in report.reason, report.reason
    assert not sim.controller.v_target.any()
    frames["b"] = np.zeros((1, 4))
    assert loop.tick().status is TickStatus.OK


def test_failed_qp_uses_the_core_fallback_and_holds(talos_fixed):
    """Hard equality targets outside the joint range: the QP is infeasible."""
    stack = load_stack(
        {
            "robot": "talos",
            "base": "fixed",
            "tick": 0.002,
            "tasks": [
                {
                    "name": "elbow",
                    "type": "posture",
                    "joints": ["arm_left_4_joint"],
                    "hard": True,
                    "target": [1.5],
                    "gain": 500.0,
                },
                {"name": "posture", "type": "posture", "weight": 1e-3},
            ],
        },
        robot=talos_fixed,
    )
    sim = Simulator(talos_fixed)
    loop = ControlLoop(stack, sim)
    report = loop.tick()
    assert report.status is TickStatus.HOLD_SOLVER and report.solve is not None
    assert report.solve.status.value == "failed" and report.reason.startswith("failed")
    assert not sim.controller.v_target.any()
    q, _ = sim.robot_state()
    limits = stack.controller.model.limits
    assert (q >= limits.lower - 1e-9).all() and (q <= limits.upper + 1e-9).all()


def test_errors_in_user_code_never_leave_the_tick(talos_fixed):
    calls = []

    def update(loop):
        calls.append(loop.time)
        if len(calls) == 2:
            raise RuntimeError("camera dropped a frame")

    loop, sim = _loop(
        talos_fixed, update=update, targets={"left_hand": lambda t: ("not a target", [1.0, 0.0, 0.0, 0.0])}
    )
    report = loop.tick()  # the provider fails (before the callback)
    assert report.status is TickStatus.HOLD_ERROR and "left_hand.target.position" in report.reason, report.reason
    loop.targets = []
    reports = [loop.tick() for _ in range(3)]
    assert [r.status for r in reports] == [TickStatus.OK, TickStatus.HOLD_ERROR, TickStatus.OK]
    assert "RuntimeError: camera dropped a frame" in reports[1].reason
    assert not reports[1].velocity.any() and abs(sim.time - 0.008) < 1e-9  # physics went on


def test_tick_must_be_whole_physics_steps(talos_fixed):
    stack = load_stack(
        {"robot": "talos", "base": "fixed", "tick": 0.0025, "tasks": [{"name": "posture", "type": "posture"}]},
        robot=talos_fixed,
    )
    with pytest.raises(InputError, match="whole number of physics steps"):
        ControlLoop(stack, Simulator(talos_fixed))


def test_kinematic_plant_integrates_the_commanded_velocity(talos_fixed):
    stack = load_stack("talos_hands", robot=talos_fixed)
    plant = KinematicPlant(stack)
    loop = ControlLoop(stack, plant)
    loop.start()
    hand = stack.task("left_hand")
    target = loop.model.frame_position(loop.model.frame("left_tool")) + [0.05, 0.0, 0.05]
    hand.set_target(target, hand.target[:4])
    assert loop.run(250) == []
    loop.model.update(plant.q)
    # the weak posture (1e-3) leaves a residual of a fraction of a millimetre
    assert np.linalg.norm(loop.model.frame_position(loop.model.frame("left_tool")) - target) < 5e-4
    assert abs(plant.time - 0.5) < 1e-9


def test_priority_stack_file_keeps_the_left_hand_when_the_targets_pull_apart(talos_fixed):
    """tasks/talos_priority.yaml: hands pulled 0.35 and 0.8 m outwards, so both cannot be
    reached (the torso is shared); the left (first level) still is, the right is not."""
    stack = load_stack("talos_priority", robot=talos_fixed)
    plant = KinematicPlant(stack)
    loop = ControlLoop(stack, plant)
    loop.start()
    model = loop.model
    left = model.frame_position(model.frame("left_tool")) + [0.0, 0.35, 0.0]
    right = model.frame_position(model.frame("right_tool")) + [0.0, -0.8, 0.0]
    stack.task("left_hand").set_target(left)
    stack.task("right_hand").set_target(right)
    reports = [loop.tick() for _ in range(1000)]
    assert all(r.status in (TickStatus.OK, TickStatus.PARTIAL) for r in reports)
    model.update(plant.q)
    assert np.linalg.norm(model.frame_position(model.frame("left_tool")) - left) < 1e-3
    assert np.linalg.norm(model.frame_position(model.frame("right_tool")) - right) > 0.05


def test_kinematics_update_is_skipped_only_for_the_same_configuration():
    """The loop and the controller both update the kinematics each tick; the second call
    with the same q is free, a changed q (even in the caller's reused array) is not."""
    from tpgmm_wbc.control.model import ControlModel
    from tpgmm_wbc.robots import load_robot

    model = ControlModel(load_robot("planar_3link", base="fixed"))
    q = model.q.copy()
    hand = model.frame("tool")
    model.update(q)
    stamp, before = model._stamp, model.frame_position(hand).copy()
    model.update(q)
    assert model._stamp == stamp
    q[0] += 0.3  # same array, new values
    model.update(q)
    assert model._stamp == stamp + 1 and not np.allclose(model.frame_position(hand), before)
