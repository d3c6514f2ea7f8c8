"""Joint-level control: PD tracking of commanded positions and velocities with gravity compensation.

Per actuated joint i, the torque is

    tau_i = kp_i (q*_i - q_i) + kd_i (v*_i - v_i) + tau_g,i + tau_ff,i

with soft gains (from the robot definition) so that an external push moves the robot, as on
the thesis's torque-controlled, compliant robots. The PD part is MuJoCo's affine actuator
(``force = kp ctrl - kp q - kd q_dot``, integrated implicitly in velocity, so it stays
stable at 1 kHz); this class picks ``ctrl = q* + (kd v* + tau_g + tau_ff) / kp``.

Gravity compensation ``tau_g``: the actuated rows of MuJoCo's bias force (gravity plus
Coriolis) of the robot's own bodies. Objects mounted on the robot (a broom on a ball joint
at a hand) are loads the robot's model does not know: their weight ``J_c^T m g`` is taken
out of the bias (the robot carries it, as a real robot carries an unmodelled tool; MuJoCo's
bias would otherwise treat a jointed tool as rigidly attached). A floating-base robot
standing on its feet needs more: its legs carry the body.
With support frames (the feet), the base rows of the bias force are balanced by foot wrenches
``f = pinv(J_cb^T) g_b`` (least norm), and the joints supply ``tau_g = g_a - J_ca^T f``.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from ..checks import as_array
from ..errors import InputError
from ..robots import Robot


class JointController:
    """Writes ``data.ctrl`` of a robot's PD actuators from joint targets.

    Args:
        robot: the loaded robot (its ``mj_model`` is the one simulated).
        data: the simulation's ``MjData``.
        gravity_compensation: add ``tau_g``.
        support_frames: frames carrying the robot's weight (floating base only); default:
            the robot's foot frames when floating, none when fixed.

    Attributes:
        q_target: (n,) commanded joint positions, rad (canonical joint order).
        v_target: (n,) commanded joint velocities, rad/s.
        tau_feedforward: (n,) extra joint torques, N m.
    """

    def __init__(
        self,
        robot: Robot,
        data: mujoco.MjData,
        gravity_compensation: bool = True,
        support_frames: Sequence[str] | None = None,
    ):
        self.robot = robot
        self.model = robot.mj_model
        self.data = data
        self.gravity_compensation = gravity_compensation
        n = len(robot.joint_names)
        self.q_target = robot.home[robot.joint_map.n_base_q :].copy()
        self.v_target = np.zeros(n)
        self.tau_feedforward = np.zeros(n)
        jm = robot.joint_map
        self._joint_dofs = jm.mj_dof_index[jm.n_base_v :]
        self._base_dofs = jm.mj_dof_index[: jm.n_base_v]
        self._actuators = robot.mj_actuator_ids
        self._kp = self.model.actuator_gainprm[self._actuators, 0].copy()
        self._kd = -self.model.actuator_biasprm[self._actuators, 2].copy()
        if support_frames is None:
            support_frames = robot.frames_with_role("foot") if robot.floating else ()
        if support_frames and not robot.floating:
            raise InputError("support_frames", "none for a fixed-base robot", repr(list(support_frames)))
        self._support_sites = [
            mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, robot.check_frame(f)) for f in support_frames
        ]
        self._contact_jacobian = np.zeros((6 * len(self._support_sites), self.model.nv))
        self._loads = _mounted_bodies(self.model, robot.mj_body_ids)
        self._load_jacobian = np.zeros((3, self.model.nv))

    @property
    def support_frames(self) -> list[str]:
        return [self.model.site(i).name for i in self._support_sites]

    def set_targets(
        self, q: np.ndarray | None = None, v: np.ndarray | None = None, tau: np.ndarray | None = None
    ) -> None:
        """Command joint positions ``q`` (n,) rad, velocities ``v`` (n,) rad/s, torques ``tau`` (n,) N m."""
        n = len(self.q_target)
        if q is not None:
            self.q_target = as_array(q, "q", (n,)).copy()
        if v is not None:
            self.v_target = as_array(v, "v", (n,)).copy()
        if tau is not None:
            self.tau_feedforward = as_array(tau, "tau", (n,)).copy()

    def gravity_torques(self) -> np.ndarray:
        """``tau_g`` (n,) at the state of the last ``mj_forward``/``mj_step``, N m."""
        bias = self.data.qfrc_bias
        torques = bias[self._joint_dofs].copy()
        for body in self._loads:  # remove the weight of mounted objects (see the module docstring)
            mujoco.mj_jacBodyCom(self.model, self.data, self._load_jacobian, None, body)
            torques += self.model.body_mass[body] * (self.model.opt.gravity @ self._load_jacobian[:, self._joint_dofs])
        if self._support_sites:
            contact = self._contact_jacobian
            for k, site in enumerate(self._support_sites):  # one wrench [force; torque] per frame
                mujoco.mj_jacSite(
                    self.model, self.data, contact[6 * k : 6 * k + 3], contact[6 * k + 3 : 6 * k + 6], site
                )
            base_t = contact[:, self._base_dofs].T  # (6, 6 k), full row rank with a foot down
            # least-norm wrenches balancing the base: f = A^T (A A^T)^-1 g_b, A = J_cb^T
            wrenches = base_t.T @ np.linalg.solve(base_t @ base_t.T, bias[self._base_dofs])
            torques -= contact[:, self._joint_dofs].T @ wrenches
        return torques

    def apply(self) -> None:
        """Write ``data.ctrl`` for the current targets (call once per physics step)."""
        effort = self._kd * self.v_target + self.tau_feedforward
        if self.gravity_compensation:
            effort = effort + self.gravity_torques()
        self.data.ctrl[self._actuators] = self.q_target + effort / self._kp


def _mounted_bodies(model: mujoco.MjModel, robot_bodies: Sequence[int]) -> list[int]:
    """Bodies outside the robot whose parent chain reaches a robot body (mounted objects)."""
    robot = set(int(b) for b in robot_bodies)
    out = []
    for body in range(1, model.nbody):
        if body in robot:
            continue
        parent = int(model.body_parentid[body])
        while parent != 0 and parent not in robot:
            parent = int(model.body_parentid[parent])
        if parent in robot:
            out.append(body)
    return out
