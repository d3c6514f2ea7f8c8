"""Talos, fixed base, kinematic IK with strict priorities (thesis §6.3, the COMAN reaching
experiment): both hands reach reachable targets; pushed further out, the shared torso can no
longer serve both: the prioritised hand still reaches (< 1 mm), the other does its best;
swapping the priority swaps the roles. Joint limits hold throughout."""

import numpy as np
import pytest

from tpgmm_wbc.control import ConfigurationLimit, Controller, PositionTask, PostureTask, StrictPriority, VelocityLimit
from tpgmm_wbc.robots import load_robot

DT = 0.002
TICKS = 2500  # 5 s
DIRECTION = np.array([1.0, 0.2, 0.0])  # forward and outwards (left; mirrored for the right)
REACHABLE, CONFLICT = (0.2, 0.35), 0.48  # m along DIRECTION


@pytest.fixture(scope="module")
def talos():
    return load_robot("talos", base="fixed")


def _reach(robot, distance, first="left", both=True):
    """Run the strict stack to (near) convergence; return the hands' errors (m) and the worst
    joint-limit excess (rad)."""
    left, right = PositionTask("left_tool", gain=50.0), PositionTask("right_tool", gain=50.0)
    posture = PostureTask(weight=1e-3, gain=5.0)
    primary, secondary = (left, right) if first == "left" else (right, left)
    levels = [[primary], [secondary], [posture]] if both else [[primary], [posture]]
    # The secondary is damped (lambda = 1 on its level): at its reach limit its arm is
    # straight, where an undamped pseudo-inverse asks for more than the velocity limits and
    # chatters; the damping changes neither the primary nor where the secondary settles.
    damping = [0.0, 1.0, 0.0] if both else [0.0, 0.0]
    controller = Controller(
        robot, StrictPriority(levels, damping=damping), [ConfigurationLimit(), VelocityLimit()], dt=DT
    )
    model = controller.model
    for task in (left, right, posture):
        task.set_target_from_configuration(model)
    left.set_target(left.target + distance * DIRECTION)
    right.set_target(right.target + distance * DIRECTION * [1.0, -1.0, 1.0])
    q, limits, excess = robot.home.copy(), model.limits, -np.inf
    for _ in range(TICKS):
        result = controller.solve(q)
        assert result.ok, result.message
        q = controller.integrate(q, result.velocity)
        excess = max(excess, (q - limits.upper).max(), (limits.lower - q).max())
    model.update(q)
    errors = {
        name: float(np.linalg.norm(model.frame_position(model.frame(task.frame)) - task.target))
        for name, task in (("left", left), ("right", right))
    }
    return errors, excess


@pytest.mark.parametrize("distance", REACHABLE)
def test_both_hands_reach_reachable_targets(talos, distance):
    errors, excess = _reach(talos, distance)
    assert errors["left"] < 1e-3 and errors["right"] < 1e-3, errors
    assert excess < 1e-9


@pytest.mark.parametrize("first, other", [("left", "right"), ("right", "left")])
def test_the_prioritised_hand_reaches_and_the_other_does_its_best(talos, first, other):
    errors, excess = _reach(talos, CONFLICT, first=first)
    assert errors[first] < 1e-3, errors  # the prioritised hand reaches
    assert 0.01 < errors[other] < 0.06, errors  # the other cannot, but gets close
    alone, _ = _reach(talos, CONFLICT, first=first, both=False)
    assert alone[first] < 1e-3  # (its target is reachable on its own)
    assert errors[other] < 0.1 * alone[other]  # ... and it did try: 10x closer than idle
    assert excess < 1e-9
