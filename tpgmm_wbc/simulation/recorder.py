"""Recorder of a simulation: robot states, frame poses and object poses over time."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..robots import UnknownFrameError
from .simulator import Simulator


class Recorder:
    """Samples a :class:`Simulator` every ``every`` physics steps once attached.

    Args:
        sim: the simulator (the recorder adds itself to ``sim.observers``).
        frames: robot frames to record (sites or bodies), e.g. ``["left_hand", "right_hand"]``.
        objects: scene object frames to record, e.g. ``["broom", "bottle"]``.
        every: sampling period in physics steps (1 = every step, 1 kHz).

    Arrays from :meth:`arrays` (T samples, n joints, nv robot velocity coordinates):
        ``time`` (T,) s; ``q`` (T, nq), ``v`` (T, nv) canonical; ``tau`` (T, n) actuator
        torques, N m; ``ctrl`` (T, n); for each frame or object ``<name>/position`` (T, 3) m and
        ``<name>/quaternion`` (T, 4) ``[w, x, y, z]``, world frame.
    """

    def __init__(self, sim: Simulator, frames: Sequence[str] = (), objects: Sequence[str] = (), every: int = 1):
        if int(every) < 1:
            from ..errors import InputError

            raise InputError("every", "an integer >= 1", repr(every))
        self.sim = sim
        self.every = int(every)
        self.names = list(frames) + list(objects)
        for name in self.names:
            sim.frame_pose(name)  # raises UnknownFrameError listing what exists
        self._count = 0
        self._rows: dict[str, list[np.ndarray]] = {k: [] for k in ("time", "q", "v", "tau", "ctrl")}
        for name in self.names:
            self._rows[f"{name}/position"] = []
            self._rows[f"{name}/quaternion"] = []
        self.capture()
        sim.observers.append(self)

    def __call__(self, sim: Simulator) -> None:
        self._count += 1
        if self._count % self.every == 0:
            self.capture()

    def capture(self) -> None:
        """Record one sample of the current state now."""
        sim = self.sim
        q, v = sim.robot_state()
        rows = self._rows
        rows["time"].append(np.array(sim.time))
        rows["q"].append(q)
        rows["v"].append(v)
        rows["tau"].append(sim.data.actuator_force[sim.robot.mj_actuator_ids].copy())
        rows["ctrl"].append(sim.data.ctrl[sim.robot.mj_actuator_ids].copy())
        for name in self.names:
            pose = sim.frame_pose(name)
            rows[f"{name}/position"].append(pose.position)
            rows[f"{name}/quaternion"].append(pose.quaternion)

    def detach(self) -> None:
        """Stop recording (the samples are kept)."""
        if self in self.sim.observers:
            self.sim.observers.remove(self)

    def __len__(self) -> int:
        return len(self._rows["time"])

    def arrays(self) -> dict[str, np.ndarray]:
        """All samples as arrays, keyed as described in the class docstring."""
        return {k: np.array(v) for k, v in self._rows.items()}

    def series(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Positions (T, 3) and quaternions (T, 4) of one recorded frame or object."""
        if name not in self.names:
            raise UnknownFrameError(name, self.names, kind="recorded frame")
        data = self.arrays()
        return data[f"{name}/position"], data[f"{name}/quaternion"]

    def save(self, path: str | Path) -> Path:
        """Write the arrays to a compressed ``.npz`` file (plus joint names) and return its path."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, joint_names=np.array(self.sim.robot.joint_names), **self.arrays())
        return path
