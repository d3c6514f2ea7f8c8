"""One kinematics interface, two backends: Pinocchio and MuJoCo.

Both take canonical coordinates (see :mod:`tpgmm_wbc.robots.joint_map`) and return the same
quantities in the same frames, so either can serve the learning side (task parameters of
eqs. 5.13-5.18 need poses and Jacobians) and the IK side (eq. 3.58-3.66):

* ``frame_pose(name)``: position (3,) in m and rotation (3, 3), world frame;
* ``frame_jacobian(name)``: (6, nv) world-aligned Jacobian, rows ``[linear; angular]``:
  the velocity of the frame origin and the angular velocity, both in world coordinates,
  such that ``[p_dot; omega] = J v`` for the canonical velocity ``v``;
* ``com()`` (3,) and ``com_jacobian()`` (3, nv): the robot's centre of mass (scene objects
  excluded), world frame;
* ``joint_limits()``: position, velocity and effort limits of the actuated joints.

Usage: ``kin.update(q)`` once per configuration, then any number of queries.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np
import pinocchio as pin

from ..checks import as_array
from ..errors import InputError, QuaternionError
from .errors import UnknownFrameError

if TYPE_CHECKING:
    from .robot import Robot

# A base quaternion further than this from unit norm is an error, not rounding.
QUATERNION_NORM_TOLERANCE = 1e-6


@dataclass(frozen=True)
class FramePose:
    """Pose of a frame in the world: ``position`` (3,) m, ``rotation`` (3, 3)."""

    position: np.ndarray
    rotation: np.ndarray

    @property
    def quaternion(self) -> np.ndarray:
        """Orientation as a unit quaternion ``[w, x, y, z]`` (sign: w >= 0)."""
        out = np.empty(4)
        mujoco.mju_mat2Quat(out, np.ascontiguousarray(self.rotation).ravel())
        return out if out[0] >= 0 else -out

    def as_matrix(self) -> np.ndarray:
        """Homogeneous transform (4, 4)."""
        out = np.eye(4)
        out[:3, :3] = self.rotation
        out[:3, 3] = self.position
        return out


def mujoco_frame_pose(
    data: mujoco.MjData, sites: dict[str, int], bodies: dict[str, int], name: str
) -> FramePose | None:
    """World pose of the site or body ``name`` in MuJoCo's ``data`` (sites first), or None."""
    if name in sites:
        i = sites[name]
        return FramePose(data.site_xpos[i].copy(), data.site_xmat[i].reshape(3, 3).copy())
    if name in bodies:
        i = bodies[name]
        return FramePose(data.xpos[i].copy(), data.xmat[i].reshape(3, 3).copy())
    return None


@dataclass(frozen=True)
class JointLimits:
    """Limits of the actuated joints, canonical order, each (n,): rad, rad/s, N m."""

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray


class Kinematics(ABC):
    """Kinematic queries of one robot at one configuration (set by :meth:`update`)."""

    def __init__(self, robot: Robot):
        self.robot = robot
        self.q: np.ndarray | None = None

    @property
    def nq(self) -> int:
        return self.robot.joint_map.nq

    @property
    def nv(self) -> int:
        return self.robot.joint_map.nv

    def update(self, q: np.ndarray) -> None:
        """Set the configuration ``q`` (nq,), canonical coordinates.

        Raises:
            ShapeError, NonFiniteError: wrong size or NaN.
            QuaternionError: floating base quaternion not of unit norm.
        """
        q = as_array(q, "q", (self.nq,)).copy()
        if self.robot.joint_map.floating:
            norm = np.linalg.norm(q[3:7])
            if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
                raise QuaternionError("q[3:7]", "a unit base quaternion [w, x, y, z]", f"norm {norm:.9g}")
            q[3:7] /= norm
        self.q = q
        self._compute(q)

    def _require(self) -> None:
        if self.q is None:
            raise InputError("q", "a configuration set with update(q) before any query", "none yet")

    @abstractmethod
    def _compute(self, q: np.ndarray) -> None: ...

    @abstractmethod
    def frame_pose(self, name: str) -> FramePose:
        """World pose of a definition frame or a URDF link."""

    @abstractmethod
    def frame_jacobian(self, name: str) -> np.ndarray:
        """World-aligned Jacobian (6, nv) ``[linear; angular]`` of a frame or link."""

    @abstractmethod
    def com(self) -> np.ndarray:
        """Robot centre of mass (3,), world frame, m."""

    @abstractmethod
    def com_jacobian(self) -> np.ndarray:
        """Jacobian (3, nv) of the centre of mass."""

    @abstractmethod
    def joint_limits(self) -> JointLimits:
        """Position, velocity and effort limits of the actuated joints."""

    def _unknown(self, name: str) -> UnknownFrameError:
        return UnknownFrameError(name, list(self.robot.frame_names) + list(self.robot.link_names))


class PinocchioKinematics(Kinematics):
    """Kinematics from the robot's Pinocchio model (definition frames are OP_FRAMEs)."""

    def __init__(self, robot: Robot):
        super().__init__(robot)
        self.model = robot.pin_model
        self.data = self.model.createData()
        self._com_ready = False
        names = list(robot.frame_names) + list(robot.link_names)
        self._frame_ids = {n: self.model.getFrameId(n) for n in names}
        # Mass fixed to the world (links welded to the universe of a fixed-base model) is
        # not in Pinocchio's data.com[0]; add it back so both backends weigh the same bodies.
        self._world_inertia = self.model.inertias[0]

    def _compute(self, q: np.ndarray) -> None:
        self._q_pin = self.robot.joint_map.to_pinocchio_q(q)
        pin.computeJointJacobians(self.model, self.data, self._q_pin)  # includes forward kinematics
        pin.updateFramePlacements(self.model, self.data)
        self._com_ready = False

    def _frame_id(self, name: str) -> int:
        try:
            return self._frame_ids[name]
        except KeyError:
            raise self._unknown(name) from None

    def frame_pose(self, name: str) -> FramePose:
        self._require()
        placement = self.data.oMf[self._frame_id(name)]
        return FramePose(placement.translation.copy(), placement.rotation.copy())

    def frame_jacobian(self, name: str) -> np.ndarray:
        self._require()
        jac = pin.getFrameJacobian(self.model, self.data, self._frame_id(name), pin.LOCAL_WORLD_ALIGNED)
        return self.robot.joint_map.jacobian_from_pinocchio(self.q, jac)

    def _ensure_com(self) -> None:
        if not self._com_ready:
            pin.jacobianCenterOfMass(self.model, self.data, self._q_pin, False)
            self._com_ready = True

    def com(self) -> np.ndarray:
        self._require()
        self._ensure_com()
        m_moving, m_world = self.data.mass[0], self._world_inertia.mass
        return (m_moving * self.data.com[0] + m_world * self._world_inertia.lever) / (m_moving + m_world)

    def com_jacobian(self) -> np.ndarray:
        self._require()
        self._ensure_com()
        m_moving, m_world = self.data.mass[0], self._world_inertia.mass
        jac = self.data.Jcom * (m_moving / (m_moving + m_world))  # world-fixed mass does not move
        return self.robot.joint_map.jacobian_from_pinocchio(self.q, jac)

    def joint_limits(self) -> JointLimits:
        jm = self.robot.joint_map
        return JointLimits(
            lower=self.model.lowerPositionLimit[jm.pin_q_index].copy(),
            upper=self.model.upperPositionLimit[jm.pin_q_index].copy(),
            velocity=self.model.velocityLimit[jm.pin_v_index].copy(),
            effort=self.model.effortLimit[jm.pin_v_index].copy(),
        )


class MujocoKinematics(Kinematics):
    """Kinematics from the robot's MuJoCo model (definition frames are sites).

    Uses its own ``MjData``, so it never disturbs a running simulation. Coordinates of scene
    objects (a broom's ball joint, a bottle's free joint) stay at their initial values.
    """

    def __init__(self, robot: Robot):
        super().__init__(robot)
        self.model = robot.mj_model
        self.data = mujoco.MjData(self.model)
        self._sites = {n: mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, n) for n in robot.frame_names}
        self._bodies = {n: mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, n) for n in robot.link_names}
        self._robot_bodies = np.array(robot.mj_body_ids, dtype=int)
        masses = self.model.body_mass[self._robot_bodies]
        self._mass_bodies = self._robot_bodies[masses > 0]
        self._masses = self.model.body_mass[self._mass_bodies]
        self._jacp = np.zeros((3, self.model.nv))
        self._jacr = np.zeros((3, self.model.nv))

    def _compute(self, q: np.ndarray) -> None:
        self.robot.joint_map.to_mujoco_qpos(q, self.data.qpos)
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)  # cdof and subtree CoM, used by the Jacobians

    def frame_pose(self, name: str) -> FramePose:
        self._require()
        pose = mujoco_frame_pose(self.data, self._sites, self._bodies, name)
        if pose is None:
            raise self._unknown(name)
        return pose

    def frame_jacobian(self, name: str) -> np.ndarray:
        self._require()
        if name in self._sites:
            mujoco.mj_jacSite(self.model, self.data, self._jacp, self._jacr, self._sites[name])
        elif name in self._bodies:
            mujoco.mj_jacBody(self.model, self.data, self._jacp, self._jacr, self._bodies[name])
        else:
            raise self._unknown(name)
        dofs = self.robot.joint_map.mj_dof_index
        return np.vstack([self._jacp[:, dofs], self._jacr[:, dofs]])

    def com(self) -> np.ndarray:
        self._require()
        return self._masses @ self.data.xipos[self._mass_bodies] / self._masses.sum()

    def com_jacobian(self) -> np.ndarray:
        self._require()
        total = np.zeros((3, self.model.nv))
        for body, mass in zip(self._mass_bodies, self._masses):
            mujoco.mj_jac(self.model, self.data, self._jacp, None, self.data.xipos[body], body)
            total += mass * self._jacp
        return total[:, self.robot.joint_map.mj_dof_index] / self._masses.sum()

    def joint_limits(self) -> JointLimits:
        jm = self.robot.joint_map
        ids = [mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in jm.joint_names]
        ranges = self.model.jnt_range[ids]
        limited = self.model.jnt_limited[ids].astype(bool)
        # torque motors of gear 1: the control range is the effort limit
        effort = np.abs(self.robot.mj_model.actuator_ctrlrange[self.robot.mj_actuator_ids, 1])
        effort[~self.model.actuator_ctrllimited[self.robot.mj_actuator_ids].astype(bool)] = np.inf
        return JointLimits(
            lower=np.where(limited, ranges[:, 0], -np.inf),
            upper=np.where(limited, ranges[:, 1], np.inf),
            velocity=self.robot.velocity_limits.copy(),  # MuJoCo models have no velocity limit
            effort=effort,
        )


BACKENDS = {"pinocchio": PinocchioKinematics, "mujoco": MujocoKinematics}
