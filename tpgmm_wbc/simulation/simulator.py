"""The physics loop: a robot in MuJoCo at 1 kHz under its joint controller.

>>> sim = Simulator(load_robot("talos"))
>>> sim.push("left_hand", force=[0, 0, 20], duration=0.5)   # 20 N for 0.5 s, from now
>>> sim.run(2.0)
>>> sim.frame_pose("left_hand").position
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import mujoco
import numpy as np

from ..checks import as_array, check_positive
from ..errors import InputError
from ..robots import FramePose, Robot, UnknownFrameError
from ..robots.kinematics import mujoco_frame_pose
from .controller import SUPPORT_FREQUENCY, JointController
from .disturbance import ExternalWrench


class Simulator:
    """Steps a robot's MuJoCo model with its :class:`JointController` (joint impedance by inverse dynamics).

    Args:
        robot: a loaded robot; its ``mj_model`` (with scene objects) is simulated.
        gravity_compensation: passed to the controller.
        support_frames: passed to the controller (default: feet when floating).
        support_frequency: passed to the controller (Hz, the legs of a standing robot).

    Attributes:
        model, data: MuJoCo's model and state.
        controller: the joint controller; set its targets to command the robot.
        observers: callables ``f(sim)`` run after every physics step (e.g. a Recorder).
    """

    def __init__(
        self,
        robot: Robot,
        gravity_compensation: bool = True,
        support_frames: Sequence[str] | None = None,
        support_frequency: float = SUPPORT_FREQUENCY,
    ):
        self.robot = robot
        self.model = robot.mj_model
        self.data = mujoco.MjData(self.model)
        self.controller = JointController(robot, self.data, gravity_compensation, support_frames, support_frequency)
        self.observers: list[Callable[[Simulator], None]] = []
        self._wrenches: list[ExternalWrench] = []
        self._sites = {self.model.site(i).name: i for i in range(self.model.nsite)}
        self._bodies = {self.model.body(i).name: i for i in range(self.model.nbody)}
        self.reset()

    @property
    def time(self) -> float:
        """Simulation time, s."""
        return float(self.data.time)

    @property
    def timestep(self) -> float:
        return float(self.model.opt.timestep)

    def reset(self, q: np.ndarray | None = None) -> None:
        """Robot at ``q`` (canonical, default home) and at rest, objects at their initial poses,
        joint targets at ``q``, no external wrench, time 0."""
        jm = self.robot.joint_map
        q = self.robot.home if q is None else as_array(q, "q", (jm.nq,))
        mujoco.mj_resetData(self.model, self.data)
        jm.to_mujoco_qpos(q, self.data.qpos)
        self._wrenches.clear()
        self.controller.set_targets(
            q=q[jm.n_base_q :], v=np.zeros(len(jm.joint_names)), tau=np.zeros(len(jm.joint_names))
        )
        mujoco.mj_forward(self.model, self.data)

    # -- state ------------------------------------------------------------------------------

    def robot_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Canonical ``(q (nq,), v (nv,))`` of the robot."""
        jm = self.robot.joint_map
        return jm.from_mujoco_qpos(self.data.qpos), self.data.qvel[jm.mj_dof_index].copy()

    def frame_pose(self, name: str) -> FramePose:
        """World pose of a site (robot frame or object frame) or body, in the current state."""
        pose = mujoco_frame_pose(self.data, self._sites, self._bodies, name)
        if pose is None:
            raise UnknownFrameError(name, list(self._sites) + list(self._bodies))
        return pose

    def body_id(self, name: str) -> int:
        if name not in self._bodies:
            raise UnknownFrameError(name, self._bodies, kind="body")
        return self._bodies[name]

    # -- disturbances -----------------------------------------------------------------------

    def apply_wrench(
        self,
        target: str,
        force: Sequence[float] = (0.0, 0.0, 0.0),
        torque: Sequence[float] = (0.0, 0.0, 0.0),
        duration: float = 0.5,
        start: float | None = None,
    ) -> ExternalWrench:
        """Apply a force (N) and torque (N m), world frame, to ``target`` over a time window.

        Args:
            target: a site (the force acts at its origin, e.g. ``"left_hand"``) or a body (the
                force acts at its centre of mass).
            duration: s; start: s of simulation time (default: now).
        """
        force_v = as_array(force, "force", (3,))
        torque_v = as_array(torque, "torque", (3,))
        check_positive(duration, "duration")
        start = self.time if start is None else float(start)
        if start < self.time - 1e-12:
            raise InputError("start", f"a time >= now ({self.time:.4f} s)", repr(start))
        if target in self._sites:
            site = self._sites[target]
            body = int(self.model.site_bodyid[site])
        elif target in self._bodies:
            site, body = -1, self._bodies[target]
        else:
            raise UnknownFrameError(target, list(self._sites) + list(self._bodies), kind="target")
        wrench = ExternalWrench(body, site, force_v, torque_v, start, float(duration))
        self._wrenches.append(wrench)
        self._apply_wrenches()
        return wrench

    push = apply_wrench

    def _apply_wrenches(self) -> None:
        """Set ``xfrc_applied`` to the wrenches active at the current time (so that the data
        always shows what acts during the next step)."""
        self.data.xfrc_applied[:] = 0.0
        now = self.time
        self._wrenches = [w for w in self._wrenches if now < w.end - 1e-9]
        for w in self._wrenches:
            if w.active(now):
                com = self.data.xipos[w.body]
                point = self.data.site_xpos[w.site] if w.site >= 0 else com
                self.data.xfrc_applied[w.body] += w.at_com(point, com)

    # -- stepping ---------------------------------------------------------------------------

    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps (``timestep`` each), controller and wrenches every step."""
        for _ in range(int(n)):
            # the controller reads the state of this step (mass matrix, bias, kinematics)
            mujoco.mj_step1(self.model, self.data)
            self.controller.apply()
            mujoco.mj_step2(self.model, self.data)
            if self.observers:  # they read frames: at the integrated state, like q
                mujoco.mj_kinematics(self.model, self.data)
            self._apply_wrenches()
            for observer in self.observers:
                observer(self)
        if not self.observers:
            # frames at the integrated state (mj_step2 leaves them one step behind q)
            mujoco.mj_kinematics(self.model, self.data)

    def run(self, duration: float) -> None:
        """Advance ``duration`` s of simulation time."""
        self.step(int(round(check_positive(duration, "duration") / self.timestep)))

    def is_fallen(self, min_base_height: float | None = None) -> bool:
        """Floating base only: True if the base dropped below ``min_base_height`` (default
        half its home height), i.e. the robot fell."""
        if not self.robot.floating:
            return False
        threshold = 0.5 * self.robot.base_pose[2] if min_base_height is None else min_base_height
        return bool(self.robot_state()[0][2] < threshold)
