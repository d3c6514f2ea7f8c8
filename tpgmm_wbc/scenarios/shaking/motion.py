"""The scripted teacher's shaking motion: its phases, their durations and the shake.

One demonstration (thesis ch. 5, Fig. 5.3; ``docs/method.md``), after a short settling:

1. *reach*: both palms from the start posture to pre-grasp poses :attr:`ShakeMotion.outward`
   m outward of their grasp poses (minimum jerk, operational space);
2. *grasp*: in to the grasp poses (minimum jerk over :data:`GRASP_MOVE` of the phase, then
   held); the weld grasp engages on the way (:class:`.grasp.Grasp`);
3. *bring*: the bottle carried, upright, to :data:`CARRY_POSE` in front of the chest (the
   same in every demonstration), the palms keeping their relative pose to it;
4. *shake*: both shoulder pitch joints on ``q0 + a r(t) sin(2 pi f (t - t_s))`` (configuration
   space, the same phase on both arms), every other arm and waist joint held, ``r`` a
   minimum-jerk ramp from 0 to 1 over :attr:`ShakeMotion.ramp` s (no velocity jump).

Positions in m, quaternions ``[w, x, y, z]``, time in s.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ...geometry import quaternion as quat
from .grasp import GRASP_HEIGHT

#: Where the bottle's base is carried to (world frame), upright, facing away from the robot:
#: 0.25 m in front of the torso, its middle (the palms) 1.185 m high, above the shoulders'
#: height (1.08 m), 0.16 m above the tray: shaking lowers it by up to about 9 cm.
CARRY_POSITION = (0.25, 0.0, 1.06)
CARRY_ORIENTATION = (1.0, 0.0, 0.0, 0.0)
GRASP_MOVE = 0.8  # share of the grasp phase spent moving in (the rest: held at the grasp poses)
SHAKE_JOINTS = ("left_shoulder_pitch_joint", "right_shoulder_pitch_joint")


@dataclass(frozen=True)
class ShakeMotion:
    """The phases' durations (s) and the shake's parameters.

    Attributes:
        settle: s at the start posture before recording starts.
        reach, grasp, bring, shake: the phases' durations, s.
        amplitude: rad, of the shoulder pitch sine; frequency: Hz; ramp: s of its amplitude ramp.
        grasp_height: m above the bottle's base; outward: m, the pre-grasp's distance from the grasp.
    """

    settle: float = 0.3
    reach: float = 3.5
    grasp: float = 1.5
    bring: float = 1.5
    shake: float = 6.0
    amplitude: float = 0.25
    frequency: float = 0.25
    ramp: float = 0.5
    grasp_height: float = GRASP_HEIGHT
    outward: float = 0.08

    @property
    def duration(self) -> float:
        """Recorded duration (without the settling), s."""
        return self.reach + self.grasp + self.bring + self.shake

    @property
    def phase_starts(self) -> dict[str, float]:
        """Each phase's start, s from the recording's start (``end``: its end)."""
        t, out = 0.0, {}
        for name in ("reach", "grasp", "bring", "shake"):
            out[name] = t
            t += getattr(self, name)
        out["end"] = t
        return out

    def shake_offset(self, tau: float) -> tuple[float, float]:
        """Shoulder pitch offset (rad) and its rate (rad/s), ``tau`` s after the shake started."""
        if tau <= 0.0:
            return 0.0, 0.0
        r, dr = minimum_jerk(tau / self.ramp)
        dr /= self.ramp
        w = 2.0 * np.pi * self.frequency
        s, c = np.sin(w * tau), np.cos(w * tau)
        return self.amplitude * r * s, self.amplitude * (dr * s + r * w * c)


def varied(motion: ShakeMotion, rng: np.random.Generator) -> ShakeMotion:
    """A human-like variation: durations x U(0.9, 1.1) each, amplitude x U(0.9, 1.1),
    frequency x U(0.97, 1.03), grasp height + U(-1.5, 1.5) cm."""
    scale = rng.uniform(0.9, 1.1, 4)
    return replace(
        motion,
        reach=motion.reach * scale[0],
        grasp=motion.grasp * scale[1],
        bring=motion.bring * scale[2],
        shake=motion.shake * scale[3],
        amplitude=motion.amplitude * rng.uniform(0.9, 1.1),
        frequency=motion.frequency * rng.uniform(0.97, 1.03),
        grasp_height=motion.grasp_height + rng.uniform(-0.015, 0.015),
    )


def minimum_jerk(s: float) -> tuple[float, float]:
    """The minimum-jerk profile ``10 s^3 - 15 s^4 + 6 s^5`` and its derivative at ``s`` (clipped to [0, 1])."""
    if s <= 0.0:
        return 0.0, 0.0
    if s >= 1.0:
        return 1.0, 0.0
    return s**3 * (10.0 - 15.0 * s + 6.0 * s * s), 30.0 * s * s * (1.0 - s) ** 2


@dataclass(frozen=True)
class PoseSegment:
    """A minimum-jerk move of a pose from ``start`` to ``end`` over ``duration`` s from ``t0``.

    ``start``/``end``: (position (3,), quaternion (4,)); the rotation turns about one fixed
    world axis (the shortest rotation between them).
    """

    t0: float
    duration: float
    start: tuple[np.ndarray, np.ndarray]
    end: tuple[np.ndarray, np.ndarray]

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Position (3,), quaternion (4,), linear (3,) and angular velocity (3,) (world) at ``t``."""
        s, ds = minimum_jerk((t - self.t0) / self.duration)
        ds /= self.duration
        (p0, e0), (p1, e1) = self.start, self.end
        e1 = quat.nearest_sign(e1, e0)
        turn = 2.0 * quat.log(quat.normalize(quat.multiply(e1, quat.conjugate(e0))))  # rotation vector, world
        e = quat.multiply(quat.exp(0.5 * s * turn), e0)
        return p0 + s * (p1 - p0), e, ds * (p1 - p0), ds * turn
