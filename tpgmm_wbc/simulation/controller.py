"""Joint-level control: impedance through the model's own inverse dynamics.

Every physics step, with the state of the step (MuJoCo's ``mj_step1`` has computed the mass
matrix, the bias force and the kinematics), each actuated joint gets the acceleration

    a = qdd* + Kd (v* - v) + Kp (q_ref(t) - q),      Kp = omega^2, Kd = 2 zeta omega,

(``omega = 2 pi frequency`` and ``zeta`` from the robot definition's ``actuators``) and the
torque is computed by inverse dynamics (``docs/robots.md``, "Joint layer"):

    tau = [M(q) a]_a + h_a(q, v) + tau_ff,

with ``M`` MuJoCo's joint-space inertia (armature included) and ``h`` its bias force (gravity,
Coriolis and centrifugal terms), so that every joint's error is a critically damped
(``zeta = 1``) second-order system of the same natural frequency, whatever the inertia of the
links it carries. ``[M a]_a`` takes the actuated rows of ``M`` times an acceleration that is
zero on the base and on objects' joints: the fixed-base inertia, exact for a mounted robot.
The position reference follows the
commanded velocity within a control tick, ``q_ref(t) = q* + v* (t - t*)`` where ``q*`` is the
pose commanded for the time ``t*`` (the end of the tick).

Torque limits: where ``u + h`` (``u`` the commanded part, all but the bias) would exceed a
motor's limit, ``u`` is scaled down as a whole, ``tau = s u + h`` with the largest ``s`` in
[0, 1] that fits; the joints then accelerate more slowly but in the commanded direction
(clipping each motor on its own distorts the motion; on the robustness run it doubled the
ticks with a joint past its limit). ``saturated_steps`` counts these steps.

Cartesian impedances (:class:`~tpgmm_wbc.simulation.cartesian_impedance.CartesianImpedance`,
``impedances``), when set, replace the joint impedance in the frames' directions: with ``J``
the stacked frame Jacobians (actuated columns) and ``W`` their spring–damper wrenches,

    tau = J^T W + N^T [M a]_a + h_a + tau_ff,    N^T = I - J^T Lambda J M_aa^-1,
    Lambda = (J M_aa^-1 J^T)^-1,

so that the joint impedance acts only in the dynamically consistent null space of the
frames: at rest under an external force ``F`` on a frame, ``W + F = 0``, i.e. the frame is
displaced by ``K^-1 F`` (the torque-controlled robots' impedance of the thesis, 4.6 and 4.8).
The projection is taken over the joints that move the frames (the columns of ``J`` that are
not zero: torso and arms for the hands), ``M_aa`` being their block of the inertia; the
other joints keep the joint impedance (a gripper resting on its stop then pushes on no hand).

Gravity compensation ``h_a``: the actuated rows of MuJoCo's bias force of the robot's own
bodies. Objects mounted on the robot (a broom on a ball joint at a hand) are loads the
robot's model does not know: their weight ``J_c^T m g`` is taken out of the bias (the robot
carries it, as a real robot carries an unmodelled tool). A floating-base robot standing on
its feet needs more: its legs carry the body. With support frames (the feet), the base rows
of the bias force are balanced by foot wrenches ``f = pinv(J_cb^T) h_b`` (least norm), and
the joints supply ``h_a - J_ca^T f``.

Standing robots (support frames): whole-body inverse dynamics. The fixed-base inertia is
wrong for a robot on its feet: its tree is rooted at the pelvis, so ``[M]_aa`` of an ankle
is a foot's (G1: 0.03 kg m^2) while, the foot on the floor, the ankle turns the whole body
(17 kg m^2). The legs' impedance then acts on the body at ``omega sqrt(0.03 / 17)``, about
0.4 Hz with a damping ratio near 0.05 on G1 and Talos: the body swayed fore and aft after
any excitation (a push, the arms' reaction), ±15 mm of CoM at 0.7 Hz under the QP's hand
tasks. With support frames the commanded accelerations are made consistent with the feet
at rest, ``J_c a = -Jdot_c v`` (``J_c`` the stacked support Jacobians): the joints' part is
the nearest to the impedance's ``a*`` (least squares), the base's follows from it,

    a_a = a* - B^+ (B a* - P r),  B = P J_ca,  P = I - J_cb J_cb^+,  r = -Jdot_c v,
    a_b = J_cb^+ (r - J_ca a_a),

and the torques carry the whole body: ``tau = [M a]_a - J_ca^T f_a + h_a - J_ca^T f``
with the inertial foot wrenches ``f_a = pinv(J_cb^T) [M a]_b`` (least norm, like the
gravity's). The joints between the base and the supports (the legs) then move the body at
their own impedance: at 8 Hz that would take 40 N m per mrad at G1's ankles (limit 35 N m)
and the feet chattered and crept (G1 from 3 Hz, Talos from 1.5 Hz); they take ``support_frequency`` (default
:data:`SUPPORT_FREQUENCY`, critically damped) instead. Without support frames (a mounted
robot) nothing of this applies.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np
from scipy.linalg import cho_factor, cho_solve

from ..checks import as_array, check_positive
from ..errors import InputError
from ..robots import Robot
from .cartesian_impedance import CartesianImpedance

#: Added to ``J M^-1 J^T`` (m^2/(kg) scale) before it is solved: keeps the null-space
#: projector defined at a singular arm pose.
LAMBDA_REGULARISATION = 1e-9
#: Natural frequency (Hz, critically damped) of the joints that carry a standing robot (those
#: between its base and its support frames) under whole-body inverse dynamics: the body's
#: motion over the feet. After a push G1 settles up to 2 Hz, Talos up to 1 Hz; above (G1
#: from 3 Hz, Talos from 1.5 Hz) the ankle motors saturate and the feet creep. At 1 Hz the
#: Talos standing run's CoM swings 17 mm under its soft CoM task (gain 50); at 0.75 Hz 1.5 mm.
SUPPORT_FREQUENCY = 0.75


class JointController:
    """Writes the torques ``data.ctrl`` of a robot's joint motors (see the module docstring).

    Args:
        robot: the loaded robot (its ``mj_model`` is the one simulated).
        data: the simulation's ``MjData``.
        gravity_compensation: add ``h_a`` (without it only ``M a`` and ``tau_ff`` are applied).
        support_frames: frames carrying the robot's weight (floating base only); default:
            the robot's foot frames when floating, none when fixed.
        support_frequency: Hz, the impedance of the joints between the base and the
            support frames (whole-body inverse dynamics, the module docstring).

    Attributes:
        q_target: (n,) commanded joint positions, rad (canonical joint order), for the time
            ``target_time``.
        v_target: (n,) commanded joint velocities, rad/s.
        a_target: (n,) commanded joint accelerations (feed-forward), rad/s^2.
        target_time: s of simulation time at which ``q_target`` holds.
        tau_feedforward: (n,) extra joint torques, N m.
        stiffness: (n,) ``omega^2`` per joint, 1/s^2; damping: (n,) ``2 zeta omega``, 1/s
            (the support chains' at ``support_frequency`` when standing).
        impedances: Cartesian impedances of frames (empty: joint impedance only).
        torque: (n,) the last torques computed (before the motors' limits), N m.
        effort: (n,) the motors' torque limits, N m (inf where the URDF gives none).
        saturated_steps: physics steps so far in which the commanded torque would have
            exceeded a motor's limit: the commanded part ``u`` (all but ``h``) was then scaled
            down as a whole to fit, ``tau = s u + h`` (the joints got a slower acceleration
            in the commanded direction).
    """

    def __init__(
        self,
        robot: Robot,
        data: mujoco.MjData,
        gravity_compensation: bool = True,
        support_frames: Sequence[str] | None = None,
        support_frequency: float = SUPPORT_FREQUENCY,
    ):
        self.robot = robot
        self.model = robot.mj_model
        self.data = data
        self.gravity_compensation = gravity_compensation
        n = len(robot.joint_names)
        self.q_target = robot.home[robot.joint_map.n_base_q :].copy()
        self.v_target = np.zeros(n)
        self.a_target = np.zeros(n)
        self.target_time = 0.0
        self.tau_feedforward = np.zeros(n)
        self.torque = np.zeros(n)
        self.impedances: list[CartesianImpedance] = []
        gains = [robot.definition.gains_of(name) for name in robot.joint_names]
        self.stiffness = np.array([g.stiffness for g in gains])
        self.damping = np.array([g.damping_gain for g in gains])
        jm = robot.joint_map
        self._joint_dofs = jm.mj_dof_index[jm.n_base_v :]
        self._base_dofs = jm.mj_dof_index[: jm.n_base_v]
        self._qpos = jm.mj_qpos_index[jm.n_base_q :]
        self._actuators = robot.mj_actuator_ids
        limited = self.model.actuator_ctrllimited[self._actuators].astype(bool)
        self.effort = np.where(limited, np.abs(self.model.actuator_ctrlrange[self._actuators, 1]), np.inf)
        self.saturated_steps = 0
        self._acceleration = np.zeros(self.model.nv)
        self._inertia_times_a = np.zeros(self.model.nv)
        self._full_inertia = np.zeros((self.model.nv, self.model.nv))
        if support_frames is None:
            support_frames = robot.frames_with_role("foot") if robot.floating else ()
        if support_frames and not robot.floating:
            raise InputError("support_frames", "none for a fixed-base robot", repr(list(support_frames)))
        self._support_sites = [
            mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, robot.check_frame(f)) for f in support_frames
        ]
        self._support_jacobian = np.zeros((6 * len(self._support_sites), self.model.nv))
        self._support_jacobian_dot = np.zeros_like(self._support_jacobian)
        if self._support_sites:  # the legs: joints that move a support frame
            chain = _support_chain(self.model, self._joint_dofs, self._support_sites)
            omega = 2.0 * np.pi * float(check_positive(support_frequency, "support_frequency"))
            self.stiffness[chain] = omega**2
            self.damping[chain] = 2.0 * omega
        self._loads = _mounted_bodies(self.model, robot.mj_body_ids)
        self._load_jacobian = np.zeros((3, self.model.nv))

    @property
    def support_frames(self) -> list[str]:
        return [self.model.site(i).name for i in self._support_sites]

    def set_targets(
        self,
        q: np.ndarray | None = None,
        v: np.ndarray | None = None,
        tau: np.ndarray | None = None,
        a: np.ndarray | None = None,
        at: float | None = None,
    ) -> None:
        """Command joint positions ``q`` (n,) rad for the time ``at`` (s, default now),
        velocities ``v`` (n,) rad/s, accelerations ``a`` (n,) rad/s^2, torques ``tau`` (n,) N m."""
        n = len(self.q_target)
        if q is not None:
            self.q_target = as_array(q, "q", (n,)).copy()
            self.target_time = float(self.data.time if at is None else at)
        if v is not None:
            self.v_target = as_array(v, "v", (n,)).copy()
        if a is not None:
            self.a_target = as_array(a, "a", (n,)).copy()
        if tau is not None:
            self.tau_feedforward = as_array(tau, "tau", (n,)).copy()

    def hold(self) -> None:
        """Stay at the commanded position of now: zero velocity and acceleration targets."""
        self.q_target = self.position_reference()
        self.target_time = float(self.data.time)
        self.v_target[:] = 0.0
        self.a_target[:] = 0.0

    def position_reference(self) -> np.ndarray:
        """``q_ref(t)`` (n,) rad at the current simulation time."""
        return self.q_target + self.v_target * (self.data.time - self.target_time)

    def gravity_torques(self) -> np.ndarray:
        """``h_a`` (n,) at the state of the last ``mj_step1``/``mj_forward``, N m."""
        return self._gravity_torques(self._update_support_jacobian() if self._support_sites else None)

    def _gravity_torques(self, support_jacobian: np.ndarray | None) -> np.ndarray:
        """``h_a`` with the support Jacobians ``J_c`` of the current state (None: no supports)."""
        bias = self.data.qfrc_bias
        torques = bias[self._joint_dofs].copy()
        for body in self._loads:  # remove the weight of mounted objects (see the module docstring)
            mujoco.mj_jacBodyCom(self.model, self.data, self._load_jacobian, None, body)
            torques += self.model.body_mass[body] * (self.model.opt.gravity @ self._load_jacobian[:, self._joint_dofs])
        if support_jacobian is not None:
            torques -= self._carried_by_supports(support_jacobian, bias[self._base_dofs])
        return torques

    def joint_acceleration(self) -> np.ndarray:
        """The commanded joint acceleration ``a`` (n,) rad/s^2 at the current state."""
        q = self.data.qpos[self._qpos]
        v = self.data.qvel[self._joint_dofs]
        return self.a_target + self.damping * (self.v_target - v) + self.stiffness * (self.position_reference() - q)

    def apply(self) -> None:
        """Write ``data.ctrl`` for the current targets and state (once per physics step,
        after ``mj_step1``)."""
        acceleration = self._acceleration
        acceleration[self._joint_dofs] = self.joint_acceleration()
        support = self._update_support_jacobian() if self._support_sites else None
        if support is not None:
            self._supported_acceleration(acceleration, support)
        mujoco.mj_mulM(self.model, self.data, self._inertia_times_a, acceleration)
        torque = self._inertia_times_a[self._joint_dofs]
        if support is not None:  # the feet carry the base's inertial wrench
            torque = torque - self._carried_by_supports(support, self._inertia_times_a[self._base_dofs])
        if self.impedances:
            torque = self._with_impedances(torque)
        torque = torque + self.tau_feedforward
        bias = self._gravity_torques(support) if self.gravity_compensation else np.zeros_like(torque)
        if (np.abs(torque + bias) > self.effort).any():
            # Beyond a motor's limit: scale the commanded part down as a whole (the largest
            # s in [0, 1] with |s u + h| <= effort), so the joints keep the direction of their
            # motion instead of each motor clipping on its own.
            torque = _within_limits(torque, bias, self.effort) * torque
            self.saturated_steps += 1
        self.torque = torque + bias
        self.data.ctrl[self._actuators] = self.torque

    def _update_support_jacobian(self) -> np.ndarray:
        """The stacked support Jacobians ``J_c`` (6 k, nv), [linear; angular] per frame, at the
        current state."""
        J = self._support_jacobian
        for k, site in enumerate(self._support_sites):
            mujoco.mj_jacSite(self.model, self.data, J[6 * k : 6 * k + 3], J[6 * k + 3 : 6 * k + 6], site)
        return J

    def _carried_by_supports(self, J: np.ndarray, base_force: np.ndarray) -> np.ndarray:
        """``J_ca^T f`` (n,): the joint torques of the least-norm support wrenches ``f`` (one
        [force; torque] per frame) that balance ``base_force`` (6,) on the base,
        ``f = A^T (A A^T)^-1 base_force`` with ``A = J_cb^T`` (full row rank with a foot down)."""
        base_t = J[:, self._base_dofs].T
        wrenches = base_t.T @ np.linalg.solve(base_t @ base_t.T, base_force)
        return J[:, self._joint_dofs].T @ wrenches

    def _supported_acceleration(self, acceleration: np.ndarray, J: np.ndarray) -> None:
        """Make ``acceleration`` (nv,), whose joint part is the impedance's, consistent with
        the supports at rest (the module docstring), in place; ``J`` the support Jacobians."""
        Jd = self._support_jacobian_dot
        for k, site in enumerate(self._support_sites):
            body = int(self.model.site_bodyid[site])
            mujoco.mj_jacDot(
                self.model, self.data, Jd[6 * k : 6 * k + 3], Jd[6 * k + 3 : 6 * k + 6], self.data.site_xpos[site], body
            )
        joints, base = self._joint_dofs, self._base_dofs
        J_b, J_a = J[:, base], J[:, joints]
        r = -Jd @ self.data.qvel
        J_b_pinv = np.linalg.pinv(J_b)
        projector = np.eye(J.shape[0]) - J_b @ J_b_pinv  # what the base cannot absorb
        B = projector @ J_a
        wanted = acceleration[joints]
        a = wanted - np.linalg.pinv(B, rcond=1e-10) @ (B @ wanted - projector @ r)
        acceleration[joints] = a
        acceleration[base] = J_b_pinv @ (r - J_a @ a)

    def _with_impedances(self, joint_torque: np.ndarray) -> np.ndarray:
        """``J^T W + N^T joint_torque`` on the joints that move the frames (the module
        docstring); the other joints (grippers, legs, head) keep their joint impedance."""
        evaluated = [imp.evaluate(self.model, self.data) for imp in self.impedances]
        jacobian = np.vstack([J[:, self._joint_dofs] for J, _ in evaluated])
        wrench = np.concatenate([W for _, W in evaluated])
        chain = np.flatnonzero(np.abs(jacobian).sum(axis=0) > 0.0)
        J = jacobian[:, chain]
        mujoco.mj_fullM(self.model, self.data, self._full_inertia)
        dofs = self._joint_dofs[chain]
        inv_m_jt = cho_solve(cho_factor(self._full_inertia[np.ix_(dofs, dofs)]), J.T)  # M^-1 J^T (Cholesky)
        # Lambda^-1 = J M^-1 J^T; a tiny regulariser keeps it invertible at a singular pose
        inverse_lambda = J @ inv_m_jt + LAMBDA_REGULARISATION * np.eye(J.shape[0])
        torque = joint_torque.copy()
        tau = joint_torque[chain]
        # N^T tau = tau - J^T Lambda J M^-1 tau
        torque[chain] = J.T @ wrench + tau - J.T @ np.linalg.solve(inverse_lambda, inv_m_jt.T @ tau)
        return torque


def _within_limits(command: np.ndarray, bias: np.ndarray, effort: np.ndarray) -> float:
    """The largest ``s`` in [0, 1] with ``|s command + bias| <= effort`` for every joint
    (0 where the bias alone exceeds a limit: the motors then clip)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = np.where(command > 0, (effort - bias) / command, (-effort - bias) / command)
    bound = np.where(command == 0.0, np.inf, bound)
    return float(np.clip(bound.min(), 0.0, 1.0))


def _support_chain(model: mujoco.MjModel, dofs: np.ndarray, sites: Sequence[int]) -> np.ndarray:
    """Indices into ``dofs`` of the joints on the path from the root to the sites' bodies."""
    ancestors = set()
    for site in sites:
        body = int(model.site_bodyid[site])
        while body != 0:
            ancestors.add(body)
            body = int(model.body_parentid[body])
    return np.array([i for i, dof in enumerate(dofs) if int(model.dof_bodyid[dof]) in ancestors], dtype=int)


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
