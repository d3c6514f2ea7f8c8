"""The robot's canonical coordinates, and their map to Pinocchio's and MuJoCo's vectors.

Canonical coordinates (used by every public function of :mod:`tpgmm_wbc.robots`):

* configuration ``q`` (nq,): floating base ``[p (3, m, world), e (4, [w, x, y, z]), joints]``,
  fixed base ``[joints]``;
* velocity ``v`` (nv,): floating base ``[p_dot (3, m/s, world), omega (3, rad/s, base frame),
  joint rates]``, fixed base ``[joint rates]``;

with the joints in MuJoCo's order (the URDF's depth-first order). This is MuJoCo's free
joint convention, so ``v`` is what the simulator, mink and the IK QP integrate.

Pinocchio orders joints differently, stores the free-flyer quaternion as ``[x, y, z, w]``
and expresses the base linear velocity in the base frame: ``v_pin[:3] = R^T p_dot``. The map
is built once, by joint name, when a robot is loaded.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin

from .errors import RobotSourceError


def quaternion_to_matrix(quaternion: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of a unit quaternion ``[w, x, y, z]`` (Hamilton convention)."""
    w, x, y, z = quaternion
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


@dataclass(frozen=True)
class JointMap:
    """Index maps between canonical, Pinocchio and MuJoCo vectors of one robot.

    Attributes:
        joint_names: names of the actuated (1-DoF) joints, canonical order, length n.
        floating: whether the base is a free joint (7 configuration, 6 velocity coordinates).
        pin_nq, pin_nv: sizes of Pinocchio's vectors.
        pin_q_index, pin_v_index: (n,) index of each joint in Pinocchio's ``q`` and ``v``.
        mj_qpos_index: (nq,) index in MuJoCo's ``qpos`` of each canonical coordinate.
        mj_dof_index: (nv,) index in MuJoCo's ``qvel`` of each canonical velocity coordinate.
    """

    joint_names: tuple[str, ...]
    floating: bool
    pin_nq: int
    pin_nv: int
    pin_q_index: np.ndarray
    pin_v_index: np.ndarray
    mj_qpos_index: np.ndarray
    mj_dof_index: np.ndarray

    @property
    def n_base_q(self) -> int:
        return 7 if self.floating else 0

    @property
    def n_base_v(self) -> int:
        return 6 if self.floating else 0

    @property
    def nq(self) -> int:
        return self.n_base_q + len(self.joint_names)

    @property
    def nv(self) -> int:
        return self.n_base_v + len(self.joint_names)

    @classmethod
    def build(
        cls, pin_model: pin.Model, mj_model: mujoco.MjModel, joint_names: tuple[str, ...], base_joint: str | None
    ) -> JointMap:
        """Match joints by name. ``base_joint`` is the MuJoCo free joint's name, or None (fixed base).

        Raises:
            RobotSourceError: a joint exists in one model and not the other.
        """
        floating = base_joint is not None
        pin_q, pin_v, mj_q, mj_v = [], [], [], []
        pin_names = list(pin_model.names)
        for name in joint_names:
            if name not in pin_names:
                raise RobotSourceError("pinocchio model", f"joint {name!r} missing")
            joint = pin_model.joints[pin_model.getJointId(name)]
            pin_q.append(joint.idx_q)
            pin_v.append(joint.idx_v)
            mj_id = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, name)
            if mj_id < 0:
                raise RobotSourceError("mujoco model", f"joint {name!r} missing")
            mj_q.append(mj_model.jnt_qposadr[mj_id])
            mj_v.append(mj_model.jnt_dofadr[mj_id])
        if floating:
            base = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, base_joint)
            mj_q = list(range(mj_model.jnt_qposadr[base], mj_model.jnt_qposadr[base] + 7)) + mj_q
            mj_v = list(range(mj_model.jnt_dofadr[base], mj_model.jnt_dofadr[base] + 6)) + mj_v
        return cls(
            tuple(joint_names),
            floating,
            pin_model.nq,
            pin_model.nv,
            np.array(pin_q, dtype=int),
            np.array(pin_v, dtype=int),
            np.array(mj_q, dtype=int),
            np.array(mj_v, dtype=int),
        )

    # -- configurations -------------------------------------------------------------------

    def to_pinocchio_q(self, q: np.ndarray) -> np.ndarray:
        """Canonical ``q`` (nq,) -> Pinocchio ``q`` (pin_nq,) (quaternion ``wxyz`` -> ``xyzw``)."""
        out = np.zeros(self.pin_nq)
        if self.floating:
            out[:3] = q[:3]
            out[3:7] = q[[4, 5, 6, 3]]
        out[self.pin_q_index] = q[self.n_base_q :]
        return out

    def from_pinocchio_q(self, q_pin: np.ndarray) -> np.ndarray:
        """Pinocchio ``q`` (pin_nq,) -> canonical ``q`` (nq,)."""
        out = np.empty(self.nq)
        if self.floating:
            out[:3] = q_pin[:3]
            out[3:7] = q_pin[[6, 3, 4, 5]]
        out[self.n_base_q :] = q_pin[self.pin_q_index]
        return out

    def to_mujoco_qpos(self, q: np.ndarray, qpos: np.ndarray) -> np.ndarray:
        """Write canonical ``q`` into a full MuJoCo ``qpos`` (other coordinates untouched)."""
        qpos[self.mj_qpos_index] = q
        return qpos

    def from_mujoco_qpos(self, qpos: np.ndarray) -> np.ndarray:
        """Canonical ``q`` (nq,) read from a full MuJoCo ``qpos``."""
        return qpos[self.mj_qpos_index].copy()

    # -- velocities and Jacobians ---------------------------------------------------------

    def _base_rotation(self, q: np.ndarray) -> np.ndarray:
        quaternion = q[3:7] / np.linalg.norm(q[3:7])
        return quaternion_to_matrix(quaternion)

    def to_pinocchio_v(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Canonical ``v`` (nv,) at ``q`` -> Pinocchio ``v`` (pin_nv,): base linear velocity to the base frame."""
        out = np.zeros(self.pin_nv)
        if self.floating:
            out[:3] = self._base_rotation(q).T @ v[:3]
            out[3:6] = v[3:6]
        out[self.pin_v_index] = v[self.n_base_v :]
        return out

    def from_pinocchio_v(self, q: np.ndarray, v_pin: np.ndarray) -> np.ndarray:
        """Pinocchio ``v`` (pin_nv,) at canonical ``q`` -> canonical ``v`` (nv,)."""
        out = np.empty(self.nv)
        if self.floating:
            out[:3] = self._base_rotation(q) @ v_pin[:3]
            out[3:6] = v_pin[3:6]
        out[self.n_base_v :] = v_pin[self.pin_v_index]
        return out

    def jacobian_from_pinocchio(self, q: np.ndarray, jacobian_pin: np.ndarray) -> np.ndarray:
        """Columns of a Pinocchio Jacobian (m, pin_nv) re-expressed for canonical ``v``: (m, nv).

        ``J v = J_pin v_pin`` with ``v_pin = T(q) v``, so ``J = J_pin T(q)``; T is a permutation
        with the block ``R^T`` on the base linear velocity.
        """
        out = np.empty((jacobian_pin.shape[0], self.nv))
        if self.floating:
            out[:, :3] = jacobian_pin[:, :3] @ self._base_rotation(q).T
            out[:, 3:6] = jacobian_pin[:, 3:6]
        out[:, self.n_base_v :] = jacobian_pin[:, self.pin_v_index]
        return out
