"""The scripted teacher's sweeping motion: a parametric broom swing relative to the sweep area.

The broom hangs from the right hand (the pivot, a ball joint, as the Cardan joint of thesis
§4.3.1) and passes through the left hand, which swings it like a pendulum about the
vertical through the pivot: the handle keeps a constant tilt ``theta`` from the vertical
and its azimuth ``psi(t)`` oscillates, so the broom head moves on an arc just above the
floor, through the sweep point (the area frame's origin) at the middle of each stroke.

Everything is expressed in the **area frame** (origin: the sweep point on the floor; x: the
horizontal direction from the pivot to the sweep point; z: up), so that a demonstration for
any area pose is the same motion moved with the area: what TP-GMM frame 2 captures. The
left hand's pose follows the handle (it is the left hand that moves it), which is what frame
1 (the other hand) captures.

Conventions: positions in m, quaternions ``[w, x, y, z]``, time in s.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ...checks import check_positive
from ...errors import InputError
from ...geometry import quaternion as quat


def yaw_quaternion(yaw: object) -> np.ndarray:
    """Rotation by ``yaw`` rad about z, ``[w, x, y, z]``: shape ``(..., 4)`` for ``yaw`` ``(...)``."""
    half = 0.5 * np.asarray(yaw, dtype=float)
    zero = np.zeros_like(half)
    return np.stack([np.cos(half), zero, zero, np.sin(half)], axis=-1)


@dataclass(frozen=True)
class AreaPose:
    """Pose of the sweep area's frame in the robot's base (world) frame.

    Attributes:
        center: (2,) m, the sweep point on the floor (z = 0).
        yaw: rad, rotation of the area frame about the vertical.
    """

    center: tuple[float, float]
    yaw: float

    @property
    def position(self) -> np.ndarray:
        """(3,) m, on the floor."""
        return np.array([self.center[0], self.center[1], 0.0])

    @property
    def quaternion(self) -> np.ndarray:
        return yaw_quaternion(self.yaw)

    @property
    def rotation(self) -> np.ndarray:
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def rotated_about(self, point: object, angle: float) -> AreaPose:
        """The area turned by ``angle`` rad about the vertical through ``point`` (2,) m."""
        p = np.asarray(point, dtype=float)[:2]
        c, s = np.cos(angle), np.sin(angle)
        d = np.asarray(self.center) - p
        centre = p + np.array([c * d[0] - s * d[1], s * d[0] + c * d[1]])
        return AreaPose((float(centre[0]), float(centre[1])), float(self.yaw + angle))

    def to_base(self, positions: np.ndarray, quaternions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Area-frame positions (..., 3) and quaternions (..., 4) into the base frame."""
        return positions @ self.rotation.T + self.position, quat.multiply(self.quaternion, quaternions)

    def to_area(self, positions: np.ndarray, quaternions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Base-frame positions (..., 3) and quaternions (..., 4) into the area frame."""
        return (positions - self.position) @ self.rotation, quat.multiply(quat.conjugate(self.quaternion), quaternions)


@dataclass(frozen=True)
class SweepMotion:
    """One demonstration's parametric sweep, in the area frame.

    Attributes:
        reach: pivot to the bottom of the broom head, m (the broom's working length).
        span: pivot to the left hand along the handle, m (fixed by the broom's grip).
        pivot_height: m above the floor.
        clearance: height of the head's bottom over the floor, m (it sweeps just above it).
        amplitude: stroke amplitude of the azimuth, rad.
        frequency: strokes per second (one back-and-forth), Hz.
        duration: s; ramp: s of smooth start and stop (the motion starts and ends at rest).
        sway: the pivot's lateral counter-motion, m (a human's upper hand gives a little).
        pivot_turn: fraction of the azimuth the right hand turns with (the left turns fully).
        right_rest, left_rest: the hands' orientations at rest, area frame (4,).
    """

    reach: float = 1.35
    span: float = 0.40
    pivot_height: float = 1.08
    clearance: float = 0.03
    amplitude: float = 0.30
    frequency: float = 0.375
    duration: float = 8.0
    ramp: float = 1.0
    sway: float = 0.02
    pivot_turn: float = 0.3
    right_rest: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    left_rest: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        for name in ("reach", "span", "pivot_height", "frequency", "duration", "ramp"):
            check_positive(getattr(self, name), f"SweepMotion.{name}")
        if self.pivot_height - self.clearance >= self.reach:
            raise InputError(
                "SweepMotion.reach",
                f"more than the pivot's height over the head ({self.pivot_height - self.clearance:.3f} m)",
                repr(self.reach),
            )
        if self.span >= self.reach:
            raise InputError("SweepMotion.span", f"less than the reach {self.reach}", repr(self.span))
        if 2 * self.ramp > self.duration:
            raise InputError("SweepMotion.ramp", f"at most half the duration {self.duration}", repr(self.ramp))

    @property
    def tilt(self) -> float:
        """Angle of the handle from the vertical, rad."""
        return float(np.arccos((self.pivot_height - self.clearance) / self.reach))

    @property
    def radius(self) -> float:
        """Horizontal distance from the pivot to the head, m."""
        return self.reach * np.sin(self.tilt)

    def with_rest(self, right: np.ndarray, left: np.ndarray) -> SweepMotion:
        return replace(self, right_rest=tuple(map(float, right)), left_rest=tuple(map(float, left)))

    def envelope(self, t: np.ndarray) -> np.ndarray:
        """Smooth 0 -> 1 -> 0 window (C2 smoothstep ramps of ``ramp`` s)."""
        up = np.clip(t / self.ramp, 0.0, 1.0)
        down = np.clip((self.duration - t) / self.ramp, 0.0, 1.0)
        s = np.minimum(up, down)
        return s**3 * (10 - 15 * s + 6 * s**2)

    def azimuth(self, t: np.ndarray) -> np.ndarray:
        """Stroke angle ``psi(t) - psi_0`` (rad) of the handle about the pivot's vertical."""
        return self.amplitude * self.envelope(t) * np.sin(2 * np.pi * self.frequency * t)

    def poses(self, t: object) -> dict[str, np.ndarray]:
        """Poses at times ``t`` (T,), area frame.

        Returns:
            ``right_position``, ``left_position``, ``head`` (T, 3) m; ``right_orientation``,
            ``left_orientation`` (T, 4).
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        psi = self.azimuth(t)
        st, ct = np.sin(self.tilt), np.cos(self.tilt)
        u = np.column_stack([st * np.cos(psi), st * np.sin(psi), -ct * np.ones_like(psi)])  # handle direction
        pivot = np.column_stack(
            [
                -self.radius * np.ones_like(psi),
                -self.sway * np.sin(psi) / max(self.amplitude, 1e-9),
                self.pivot_height * np.ones_like(psi),
            ]
        )
        return {
            "right_position": pivot,
            "left_position": pivot + self.span * u,
            "head": pivot + self.reach * u,
            "right_orientation": quat.multiply(yaw_quaternion(self.pivot_turn * psi), np.asarray(self.right_rest)),
            "left_orientation": quat.multiply(yaw_quaternion(psi), np.asarray(self.left_rest)),
        }

    def velocities(self, t: float, h: float = 1e-4) -> dict[str, np.ndarray]:
        """Linear (3,) m/s and angular (3,) rad/s velocities at ``t``, area frame (central
        differences of :meth:`poses`)."""
        a, b = self.poses(t - h), self.poses(t + h)
        out = {}
        for side in ("right", "left"):
            out[f"{side}_position"] = (b[f"{side}_position"][0] - a[f"{side}_position"][0]) / (2 * h)
            out[f"{side}_orientation"] = quat.angular_velocity_between(
                a[f"{side}_orientation"][0], b[f"{side}_orientation"][0], 2 * h
            )
        return out


def varied(motion: SweepMotion, rng: np.random.Generator) -> SweepMotion:
    """A human-like variation of ``motion``: amplitude, tempo, pivot height, sway and the
    hands' rest orientations differ a little from one demonstration to the next."""

    def tilt() -> np.ndarray:
        return quat.exp(0.5 * rng.normal(0.0, np.deg2rad(2.0), 3))

    return replace(
        motion,
        amplitude=motion.amplitude * (1 + 0.08 * rng.uniform(-1, 1)),
        frequency=motion.frequency
        * (1 + 0.01 * rng.uniform(-1, 1)),  # a steady rhythm: GMR on time cannot align phases
        pivot_height=motion.pivot_height + 0.015 * rng.uniform(-1, 1),
        sway=motion.sway * (1 + 0.3 * rng.uniform(-1, 1)),
        right_rest=tuple(quat.multiply(tilt(), np.asarray(motion.right_rest))),
        left_rest=tuple(quat.multiply(tilt(), np.asarray(motion.left_rest))),
    )
