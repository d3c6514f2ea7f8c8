"""External wrenches applied to a body over a time window (pushes, pulls, loads)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ExternalWrench:
    """A constant force and torque on one body during ``[start, start + duration)``.

    Attributes:
        body: MuJoCo body id that receives the wrench.
        site: MuJoCo site id whose origin is the point of application, or -1 for the body's
            centre of mass.
        force: (3,) N, world frame.
        torque: (3,) N m, world frame.
        start: s, simulation time.
        duration: s.
    """

    body: int
    site: int
    force: np.ndarray
    torque: np.ndarray
    start: float
    duration: float

    @property
    def end(self) -> float:
        return self.start + self.duration

    def active(self, time: float) -> bool:
        # Half a step of slack so that a window of k steps applies on exactly k steps.
        return self.start - 1e-9 <= time < self.end - 1e-9

    def at_com(self, point: np.ndarray, com: np.ndarray) -> np.ndarray:
        """The equivalent wrench (6,) ``[force; torque]`` at the body's centre of mass ``com``
        (MuJoCo's ``xfrc_applied`` convention), for the force acting at ``point`` (both world, m)."""
        return np.concatenate([self.force, self.torque + np.cross(point - com, self.force)])
