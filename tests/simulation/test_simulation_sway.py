"""A standing robot does not sway: whole-body inverse dynamics over its feet.

With the fixed-base inertia (``[M a]_a``, the base not accelerating) the legs' impedance acts
on the body as if the feet were free, about 0.4 Hz with a damping ratio near 0.05: G1
standing under a QP moving its hands swung its CoM by ±10-15 mm fore and aft at about
0.7 Hz for seconds, and after a push the body rocked for more than 4 s. The controller now
makes the commanded accelerations consistent with the feet and carries the whole body
(``tpgmm_wbc/simulation/controller.py``).
"""

import mujoco
import numpy as np
import pytest

from tpgmm_wbc.robots import load_robot
from tpgmm_wbc.runtime.loop import ControlLoop
from tpgmm_wbc.runtime.stack_file import load_stack
from tpgmm_wbc.simulation import Simulator
from tpgmm_wbc.simulation.controller import SUPPORT_FREQUENCY

DT = 0.002
RAMP = 1.5  # s: the hands' targets move out over this
SETTLED = 3.0  # s: the swing is measured after this

STACK = {
    "description": "G1 standing, feet and horizontal CoM hard, both hands soft, posture",
    "robot": "g1",
    "base": "floating",
    "tick": DT,
    "solver": "daqp",
    "damping": 1.0e-6,
    "tasks": [
        {"name": "left_foot", "type": "frame_pose", "frame": "left_foot", "hard": True, "gain": 20.0},
        {"name": "right_foot", "type": "frame_pose", "frame": "right_foot", "hard": True, "gain": 20.0},
        {"name": "com", "type": "com", "rows": [0, 1], "hard": True, "gain": 20.0},
        {"name": "left_hand", "type": "position", "frame": "left_tool", "gain": 10.0, "weight": 10.0},
        {"name": "right_hand", "type": "position", "frame": "right_tool", "gain": 10.0, "weight": 10.0},
        {"name": "posture", "type": "posture", "joints": "all", "gain": 2.0, "weight": 1.0e-2},
    ],
    "limits": {"configuration": {"gain": 0.9, "margin": 0.02}, "velocity": {"scale": 1.0}},
}


def _com(sim):
    bodies = list(sim.robot.mj_body_ids)
    mass = sim.model.body_mass[bodies]
    return mass @ sim.data.xipos[bodies] / mass.sum()


def _smoothstep(s):
    s = min(max(s, 0.0), 1.0)
    return s * s * (3.0 - 2.0 * s)


def test_g1_standing_with_a_hands_task_settles_without_sway():
    """Both hands 0.30 m out and 0.35 m up (ramped over 1.5 s) under a plain stack: after
    3 s the CoM moves by less than 1 mm and the hands are on their targets (was: 15 mm
    peak to peak at 0.7 Hz, pelvis pitch 67 mrad, hands 3 cm off)."""
    stack = load_stack(STACK)
    model = stack.controller.model
    model.update(stack.robot.home)
    home = {s: model.frame_position(model.frame(f"{s}_tool")).copy() for s in ("left", "right")}
    targets = {s: home[s] + np.array([0.0, 0.30 if s == "left" else -0.30, 0.35]) for s in home}
    sim = Simulator(stack.robot)
    loop = ControlLoop(stack, sim)
    loop.start()
    com, errors = [], []
    for k in range(int(6.0 / DT)):
        share = _smoothstep(k * DT / RAMP)
        for side in ("left", "right"):
            stack.task(f"{side}_hand").set_target(home[side] + share * (targets[side] - home[side]))
        loop.tick()
        if (k + 1) * DT >= SETTLED:
            com.append(_com(sim))
            errors.append(max(np.linalg.norm(sim.frame_pose(f"{s}_tool").position - targets[s]) for s in home))
    com = np.array(com)
    assert not sim.is_fallen()
    assert np.ptp(com[:, 0]) < 1e-3 and np.ptp(com[:, 1]) < 1e-3
    assert max(errors) < 0.01


@pytest.mark.parametrize("name", ["g1", "talos"])
def test_a_pushed_standing_robot_settles_within_a_second(name):
    """A 0.1 s push on the pelvis: from 1.5 s after it the CoM stays within 1 mm of its
    rest (the fixed-base inertia rocked it at 0.45 Hz, ±12 mm still 2 s after the push)."""
    robot = load_robot(name, base="floating")
    sim = Simulator(robot)
    sim.run(0.5)
    rest = _com(sim)[0]
    sim.push(robot.definition.base_link, force=[20.0 if name == "g1" else 50.0, 0.0, 0.0], duration=0.1)
    sim.run(0.3)
    assert _com(sim)[0] - rest > 2e-3  # the push did move the body
    sim.run(1.2)
    late = []
    for _ in range(20):
        sim.run(0.05)
        late.append(_com(sim)[0] - rest)
    assert np.abs(late).max() < 1e-3
    assert sim.controller.saturated_steps == 0
    assert not sim.is_fallen()


def test_the_whole_body_dynamics_only_for_a_standing_robot():
    """A mounted robot keeps the fixed-base inverse dynamics and its legs' own gains; a
    standing one carries its body over the supports: its legs at the support frequency and
    the commanded accelerations keep the feet at rest (J_c a + Jdot_c v = 0)."""
    fixed = Simulator(load_robot("g1", base="fixed")).controller
    gains = [fixed.robot.definition.gains_of(n).stiffness for n in fixed.robot.joint_names]
    assert np.allclose(fixed.stiffness, gains)
    sim = Simulator(load_robot("g1", base="floating"))
    c = sim.controller
    legs = [i for i, n in enumerate(sim.robot.joint_names) if "hip" in n or "knee" in n or "ankle" in n]
    assert np.allclose(c.stiffness[legs], (2 * np.pi * SUPPORT_FREQUENCY) ** 2)
    others = np.setdiff1d(np.arange(len(gains)), legs)
    assert np.allclose(c.stiffness[others], np.array(gains)[others])
    q = c.q_target.copy()
    q[legs[:3]] += 0.05  # a target the feet cannot follow as such
    c.set_targets(q=q)
    mujoco.mj_step1(sim.model, sim.data)
    c.apply()
    J = c._support_jacobian
    assert np.abs(J @ c._acceleration + c._support_jacobian_dot @ sim.data.qvel).max() < 1e-8
    assert np.abs(c._acceleration[c._base_dofs]).max() > 0.0
