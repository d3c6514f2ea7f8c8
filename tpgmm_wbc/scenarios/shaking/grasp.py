"""The grasp: two welds, palm <-> bottle, switched on once both palms are at their grasp poses.

Grasp poses (bottle frame: origin at the centre of the bottle's base, z along its axis, x
away from the robot at yaw 0; ``docs/method.md``): the left palm on the bottle's +y side
(the robot's left), the right palm on its -y side, at :data:`GRASP_HEIGHT` (mid height),
the fingers along +x and the palms facing the bottle. G1's rubber hand: the palm frames
``left_tool``/``right_tool`` sit 8 cm along the hand link's x axis (the fingers' direction);
the hand is a plate about 3 cm thick along the link's y, the fingers curling towards -y
(left) and +y (right): so the left palm's normal is the hand's -y axis and the right palm's
its +y axis. Both palms therefore have the bottle frame's orientation at their grasp poses,
the left at ``y = +(radius + PALM_OFFSET)``, the right at ``-(radius + PALM_OFFSET)``, where
:data:`PALM_OFFSET` is the distance from the palm frame to the palm's surface.

:class:`Grasp` is called once per control tick (by the teacher and by a learned skill's
reproduction alike). It engages only when *both* hands are within :data:`POSITION_TOLERANCE`
and :data:`ANGLE_TOLERANCE` of their grasp poses on the bottle's current pose and have
settled there (each palm moving slower than :data:`SPEED_TOLERANCE` relative to its grasp
pose, so a hand passing through the tolerance on its way in does not close the grasp early),
and then
enables the two MuJoCo welds, each set to the hand's relative pose of that moment (nothing
jumps). It is never attached from the start (:func:`.scene.place` switches it off).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from ...geometry import quaternion as quat
from ...simulation import Simulator
from .scene import BOTTLE, BOTTLE_HEIGHT, BOTTLE_RADIUS, HAND_FRAMES, WELDS, BottlePose

GRASP_HEIGHT = 0.5 * BOTTLE_HEIGHT  # m above the bottle's base: mid height
PALM_OFFSET = 0.02  # m from the palm frame to the palm's surface (along its normal)
POSITION_TOLERANCE = 0.015  # m: each palm this close to its grasp position...
ANGLE_TOLERANCE = float(np.deg2rad(15.0))  # rad: ...and orientation, for the grasp to engage
SPEED_TOLERANCE = 0.02  # m/s: ...and no palm approaching faster than this (settled on the bottle)
SIDES = ("left", "right")


def grasp_offsets(height: float = GRASP_HEIGHT) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Each palm's grasp pose in the bottle frame: ``{side: (position (3,), quaternion (4,))}``."""
    lateral = BOTTLE_RADIUS + PALM_OFFSET
    return {
        "left": (np.array([0.0, lateral, height]), quat.IDENTITY.copy()),
        "right": (np.array([0.0, -lateral, height]), quat.IDENTITY.copy()),
    }


def grasp_targets(pose: BottlePose, height: float = GRASP_HEIGHT, outward: float = 0.0) -> dict[str, np.ndarray]:
    """World poses of both palms grasping the bottle at ``pose``: ``{side}_position`` (3,),
    ``{side}_orientation`` (4,); ``outward`` m further out along each palm's normal (a pre-grasp)."""
    out = {}
    for side, (p, e) in grasp_offsets(height).items():
        p = p + np.array([0.0, outward if side == "left" else -outward, 0.0])
        out[f"{side}_position"], out[f"{side}_orientation"] = pose.to_world(p, e)
    return out


@dataclass
class Grasp:
    """The palms' grasp of the bottle (see the module docstring).

    Args:
        sim: the simulator whose model holds the bottle and the welds (:class:`.scene.HandWelds`).
        height: the grasp height on the bottle, m.
        position_tolerance, angle_tolerance: m, rad.

    Attributes:
        engaged: whether the welds are on.
        time: simulation time s at which it engaged (None before).
        errors: ``{side: (position error m, angle error rad)}`` at engagement.
        relative: ``{side: (position (3,), quaternion (4,))}`` each palm's pose in the bottle
            frame at engagement (what the welds hold).
    """

    sim: Simulator
    height: float = GRASP_HEIGHT
    position_tolerance: float = POSITION_TOLERANCE
    angle_tolerance: float = ANGLE_TOLERANCE
    speed_tolerance: float = SPEED_TOLERANCE
    engaged: bool = False
    time: float | None = None
    errors: dict[str, tuple[float, float]] = field(default_factory=dict)
    relative: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        model = self.sim.model
        self._eq = {side: model.equality(WELDS.equality(side)).id for side in SIDES}
        self._bottle = self.sim.body_id(BOTTLE)
        self._hands = {side: int(model.site_bodyid[model.site(HAND_FRAMES[side]).id]) for side in SIDES}
        self.reset()

    def reset(self, height: float | None = None) -> None:
        """Welds off, nothing recorded (call after :func:`.scene.place`)."""
        if height is not None:
            self.height = float(height)
        self.release()
        self.time, self.errors, self.relative = None, {}, {}
        self._last: tuple[float, dict[str, float]] | None = None  # (time, each palm's distance)

    def release(self) -> None:
        """Switch the welds off (the bottle is free again)."""
        for eq in self._eq.values():
            self.sim.data.eq_active[eq] = 0
        self.engaged = False

    def hand_errors(self) -> dict[str, tuple[float, float]]:
        """Each palm's distance (m) and angle (rad) from its grasp pose on the bottle now."""
        bottle = self.sim.frame_pose(BOTTLE)
        out = {}
        for side, (p, e) in grasp_offsets(self.height).items():
            hand = self.sim.frame_pose(HAND_FRAMES[side])
            target_p = bottle.position + bottle.rotation @ p
            target_e = quat.multiply(bottle.quaternion, e)
            out[side] = (
                float(np.linalg.norm(hand.position - target_p)),
                float(quat.angle_between(hand.quaternion, target_e)),
            )
        return out

    def update(self, sim: Simulator | None = None) -> bool:
        """Engage if both palms are within the tolerances (once); returns :attr:`engaged`."""
        if self.engaged:
            return True
        errors = self.hand_errors()
        now, last = self.sim.time, self._last
        self._last = (now, {side: d for side, (d, _) in errors.items()})
        if last is None or now <= last[0]:
            return False
        speed = max(abs(errors[side][0] - last[1][side]) / (now - last[0]) for side in errors)
        close = all(d <= self.position_tolerance and a <= self.angle_tolerance for d, a in errors.values())
        if close and speed <= self.speed_tolerance:
            self._engage(errors)
        return self.engaged

    def _engage(self, errors: dict[str, tuple[float, float]]) -> None:
        model, data = self.sim.model, self.sim.data
        xb, qb = data.xpos[self._bottle], data.xquat[self._bottle]
        bottle = self.sim.frame_pose(BOTTLE)
        for side, eq in self._eq.items():
            hand = self._hands[side]
            xh, qh, rh = data.xpos[hand], data.xquat[hand], data.xmat[hand].reshape(3, 3)
            # MuJoCo's weld (body1 = hand, body2 = bottle): anchor (data[0:3]) a point of the
            # bottle, relpos (data[3:6]) the same point in the hand's frame, relquat
            # (data[6:10]) = q_hand^-1 q_bottle: the current relative pose, zero violation.
            model.eq_data[eq, 0:3] = 0.0
            model.eq_data[eq, 3:6] = rh.T @ (xb - xh)
            model.eq_data[eq, 6:10] = quat.multiply(quat.conjugate(qh), qb)
            data.eq_active[eq] = 1
            palm = self.sim.frame_pose(HAND_FRAMES[side])
            self.relative[side] = (
                bottle.rotation.T @ (palm.position - bottle.position),
                quat.multiply(quat.conjugate(bottle.quaternion), palm.quaternion),
            )
        mujoco.mj_forward(model, data)
        self.engaged, self.time, self.errors = True, self.sim.time, errors
