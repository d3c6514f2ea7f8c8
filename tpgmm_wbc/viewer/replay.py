"""The recorded joint states of a run as robot configurations and MuJoCo body poses.

A run's ``q`` (T, n) holds the measured joints in the robot's joint order (or, with a
metadata ``joints`` list of k names, those k joints: the others stay at the robot's home);
a floating-base run also holds ``base_position`` (T, 3) m and ``base_orientation`` (T, 4)
``(w, x, y, z)``, world frame. Frame ``i`` is the canonical configuration ``(p, e, q_i)``
(:class:`tpgmm_wbc.robots.JointMap`) written into a MuJoCo ``qpos`` and put through
``mj_kinematics``: the body poses the viewer draws and the frame (site) positions it
reports come from that one computation, so :meth:`Replay.frame_position` checks what is
drawn against the run's recorded columns.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ..errors import InputError, ShapeError
from ..robots import Robot
from .source import RunSource

BASE_KEYS = ("base_position", "base_orientation")


def configurations(robot: Robot, source: RunSource) -> np.ndarray:
    """The canonical configurations (T, nq) of a run on ``robot``.

    Raises:
        InputError: the run has no ``q`` (no joint states), or a floating-base robot's run
            has no base pose; ShapeError: ``q``'s width fits neither the robot nor the
            metadata's ``joints``.
    """
    arrays, where = source.arrays, str(source.path)
    if "q" not in arrays:
        raise InputError(
            f"{where}: q", "the run's joint states (T, n) rad", f"no 'q' among {', '.join(sorted(arrays))}"
        )
    q = np.asarray(arrays["q"], dtype=float)
    names = robot.joint_names
    joints = np.tile(robot.home[robot.joint_map.n_base_q :], (len(q), 1))
    listed = source.metadata.get("joints")
    if q.ndim == 2 and q.shape[1] == len(names):
        joints[:] = q
    elif q.ndim == 2 and isinstance(listed, list) and q.shape[1] == len(listed):
        unknown = [n for n in listed if n not in names]
        if unknown:
            raise InputError(f"{where}: metadata['joints']", f"joints of {robot.name}", f"unknown {unknown}")
        joints[:, [names.index(n) for n in listed]] = q
    else:
        raise ShapeError(f"{where}: q", f"shape (T, {len(names)}) ({robot.name}'s joints)", str(q.shape))
    if not robot.floating:
        return joints
    if not all(k in arrays for k in BASE_KEYS):
        raise InputError(f"{where}: base_position, base_orientation", "the floating base's pose (T, 3), (T, 4)", "none")
    return np.hstack([arrays["base_position"], arrays["base_orientation"], joints])


class Replay:
    """A run's frames on its robot's MuJoCo model.

    Args:
        robot: the run's robot (:func:`.scene.robot_of`).
        source: the run.
    """

    def __init__(self, robot: Robot, source: RunSource):
        self.robot = robot
        self.time = np.asarray(source.arrays["time"], dtype=float)
        self.q = configurations(robot, source)
        self.model = robot.mj_model
        self.data = mujoco.MjData(self.model)
        self._qpos0 = self.model.qpos0.copy()
        self.index = -1

    def __len__(self) -> int:
        return len(self.time)

    @property
    def duration(self) -> float:
        """The run's recorded span, s."""
        return float(self.time[-1] - self.time[0])

    def index_at(self, t: float) -> int:
        """The last frame at or before time ``t`` (s, the run's clock), clipped to the run."""
        return int(np.clip(np.searchsorted(self.time, t, side="right") - 1, 0, len(self.time) - 1))

    def update(self, i: int) -> mujoco.MjData:
        """Pose the model at frame ``i``: ``data.xpos``, ``data.xmat`` (bodies) and
        ``data.site_xpos`` (the robot's frames), world frame; returns the data."""
        if i != self.index:
            qpos = self._qpos0.copy()
            self.robot.joint_map.to_mujoco_qpos(self.q[i], qpos)
            self.data.qpos[:] = qpos
            mujoco.mj_kinematics(self.model, self.data)
            self.index = i
        return self.data

    def frame_position(self, i: int, frame: str) -> np.ndarray:
        """World position (3,) m of a robot frame (a MuJoCo site) at frame ``i``."""
        site = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, self.robot.check_frame(frame))
        if site < 0:
            raise InputError("frame", f"a frame of {self.robot.name} with a site", repr(frame))
        return self.update(i).site_xpos[site].copy()


__all__ = ["BASE_KEYS", "Replay", "configurations"]
