"""Per-tick kinematics for the controller: one ``update(q)``, then cheap frame queries.

:class:`ControlModel` wraps a :class:`tpgmm_wbc.robots.Robot` with the same canonical
coordinates and frames as :mod:`tpgmm_wbc.robots.kinematics` (world-aligned Jacobians
``[linear; angular]`` (6, nv) for the canonical velocity ``v``), but is built for the control
tick: frames are resolved to integer handles once, only the frames in use are placed, each
Jacobian is computed at most once per update and the configuration is not re-validated
(:class:`tpgmm_wbc.control.Controller` checks finiteness once per tick).

Backends: ``"pinocchio"`` (default, fastest) or ``"mujoco"`` (``mj_kinematics`` +
``mj_comPos``, the computation mink's ``Configuration`` does).
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin

from ..errors import InputError
from ..geometry import se3 as lie
from ..robots import JointLimits, Robot
from ..robots.errors import UnknownFrameError
from .kinematics_kernels import (
    body_jacobian,
    gather,
    gather_columns,
    place_frame,
    place_frame_and_body_jacobian,
)


class ControlModel:
    """Kinematics of one robot at the configuration of the last :meth:`update`.

    Args:
        robot: a loaded robot (fixed or floating base).
        backend: ``"pinocchio"`` or ``"mujoco"``.

    Attributes:
        nq, nv: canonical configuration and velocity sizes.
        n_base_q, n_base_v: 7 and 6 for a floating base, else 0.
        q: (nq,) configuration of the last update (read-only use).
        limits: the robot's joint limits (rad, rad/s, N m), canonical joint order.
    """

    #: Body Jacobians (Pinocchio backend) by one compiled call from the joint Jacobians
    #: ``data.J`` and the frame's placement; False: ``pin.getFrameJacobian(..., LOCAL)`` and a
    #: column gather (the reference; the same columns to rounding, tests/control).
    compiled_jacobians = True

    def __init__(self, robot: Robot, backend: str = "pinocchio"):
        if backend not in ("pinocchio", "mujoco"):
            raise InputError("backend", "'pinocchio' or 'mujoco'", repr(backend))
        self.robot = robot
        self.backend = backend
        jm = robot.joint_map
        self.joint_map = jm
        self.floating = jm.floating
        self.nq, self.nv = jm.nq, jm.nv
        self.n_base_q, self.n_base_v = jm.n_base_q, jm.n_base_v
        self.limits: JointLimits = robot.kinematics("pinocchio").joint_limits()
        self.q = robot.home.copy()
        self._q_bytes = b""  # bytes of the configuration of the last update
        self._names: list[str] = []
        self._handles: dict[str, int] = {}
        self._ids: list[int] = []  # backend ids (pinocchio frame id / mujoco site or body id)
        self._is_site: list[bool] = []
        self._stamp = 0
        self._computed = False  # whether the kinematics hold the quantities of self.q
        self._pose_stamp: list[int] = []
        self._rotation_stamp: list[int] = []
        self._jac_stamp: list[int] = []
        self._poses: list[np.ndarray] = []  # wxyz_xyz (7,) per frame
        self._rotations: list[np.ndarray] = []
        self._positions: list[np.ndarray] = []
        self._jacobians: list[np.ndarray] = []
        self._local_stamp: list[int] = []
        self._local_jacobians: list[np.ndarray] = []
        self._com_stamp = -1
        self._base_stamp = -1
        self._base_matrix = np.eye(3)
        self._com = np.zeros(3)
        self._com_jacobian = np.zeros((3, self.nv))
        if backend == "pinocchio":
            self._pin_model = robot.pin_model
            self._pin_data = self._pin_model.createData()
            self._pin_v_index = np.ascontiguousarray(jm.pin_v_index, dtype=np.int64)
            # Pinocchio columns of canonical columns 3.. (base angular, then the joints)
            self._pin_joint_v = (
                np.concatenate([np.arange(3, 6), self._pin_v_index]).astype(np.int64) if self.floating else None
            )
            self._q_pin = np.zeros(jm.pin_nq)
            self._q_to_pin = self._pin_gather(jm)
            self._world_inertia = self._pin_model.inertias[0]
            self._pin_J = self._pin_data.J  # a view: computeJointJacobians writes in place
            # canonical column of each Pinocchio velocity column (-1: a floating base's linear part)
            self._canonical_v = np.full(self._pin_model.nv, -1, dtype=np.int64)
            if self.floating:
                self._canonical_v[3:6] = (3, 4, 5)
            self._canonical_v[self._pin_v_index] = self.n_base_v + np.arange(len(self._pin_v_index))
            self._support: list[tuple[np.ndarray, np.ndarray]] = []  # per frame: pin and canonical columns
        else:
            self._mj_model = robot.mj_model
            self._mj_data = mujoco.MjData(self._mj_model)
            self._mj_dofs = np.asarray(jm.mj_dof_index)
            self._jacp = np.zeros((3, self._mj_model.nv))
            self._jacr = np.zeros((3, self._mj_model.nv))
            bodies = np.array(robot.mj_body_ids, dtype=int)
            masses = self._mj_model.body_mass[bodies]
            self._mass_bodies = bodies[masses > 0]
            self._masses = masses[masses > 0]
        # Scratch qpos for integrating a floating base on the manifold (MuJoCo's convention).
        self._mj_qpos = robot.mj_model.qpos0.copy()
        self._mj_qvel = np.zeros(robot.mj_model.nv)
        mj = robot.mj_model
        self._mj_is_canonical = (
            mj.nq == self.nq
            and mj.nv == self.nv
            and np.array_equal(jm.mj_qpos_index, np.arange(self.nq))
            and np.array_equal(jm.mj_dof_index, np.arange(self.nv))
        )
        self.update(self.q)

    @staticmethod
    def _pin_gather(jm) -> np.ndarray | None:
        """Index (pin_nq,) with ``q_pin = q[index]`` (base ``[p, wxyz]`` -> ``[p, xyzw]``, joints
        permuted), or None when Pinocchio's q is not a permutation of ours."""
        index = np.full(jm.pin_nq, -1)
        if jm.floating:
            index[:7] = (0, 1, 2, 4, 5, 6, 3)
        index[np.asarray(jm.pin_q_index)] = jm.n_base_q + np.arange(len(jm.pin_q_index))
        permutation = jm.pin_nq == jm.nq and np.array_equal(np.sort(index), np.arange(jm.nq))
        return index.astype(np.int64) if permutation else None

    # -- frames ---------------------------------------------------------------------------

    def frame(self, name: str) -> int:
        """Integer handle of a definition frame or URDF link (resolve once, query per tick).

        Raises:
            UnknownFrameError: the robot has no such frame or link.
        """
        handle = self._handles.get(name)
        if handle is not None:
            return handle
        robot = self.robot
        if name not in robot.frame_names and name not in robot.link_names:
            raise UnknownFrameError(name, robot.frame_names + robot.link_names)
        if self.backend == "pinocchio":
            ident, site = self._pin_model.getFrameId(name), False
        elif name in robot.frame_names:
            ident, site = mujoco.mj_name2id(self._mj_model, mujoco.mjtObj.mjOBJ_SITE, name), True
        else:
            ident, site = mujoco.mj_name2id(self._mj_model, mujoco.mjtObj.mjOBJ_BODY, name), False
        handle = len(self._names)
        self._names.append(name)
        self._handles[name] = handle
        self._ids.append(ident)
        self._is_site.append(site)
        self._pose_stamp.append(-1)
        self._rotation_stamp.append(-1)
        self._jac_stamp.append(-1)
        self._poses.append(np.zeros(7))
        self._rotations.append(np.eye(3))
        self._positions.append(np.zeros(3))
        world = np.zeros((6, self.nv))
        if self.floating and self.backend == "pinocchio":
            world[:3, :3] = np.eye(3)  # base linear columns of the world-aligned Jacobian
        self._jacobians.append(world)
        self._local_stamp.append(-1)
        self._local_jacobians.append(np.zeros((6, self.nv)))
        if self.backend == "pinocchio":
            # the velocity columns that move the frame: its parent joint's, then up the tree
            joint = self._pin_model.joints[self._pin_model.frames[ident].parentJoint]
            parents, column, support = self._pin_data.parents_fromRow, joint.idx_v + joint.nv - 1, []
            while column >= 0:
                support.append(column)
                column = parents[column]
            support = np.array(support, dtype=np.int64)
            self._support.append((support, self._canonical_v[support]))
        return handle

    def frame_name(self, handle: int) -> str:
        return self._names[handle]

    def joint_index(self, name: str) -> int:
        """Index of an actuated joint in the joint part of ``q`` / ``v`` (after the base)."""
        try:
            return self.joint_map.joint_names.index(name)
        except ValueError:
            raise InputError("joint", f"one of {', '.join(self.joint_map.joint_names)}", repr(name)) from None

    # -- update ---------------------------------------------------------------------------

    def update(self, q: np.ndarray) -> None:
        """Forward kinematics at ``q`` (nq,), canonical coordinates (not validated here).

        A second call with the same configuration is free (the control loop updates the
        kinematics for its targets, then the controller asks again for the QP).
        """
        q = np.asarray(q, dtype=float)
        key = q.tobytes()  # the same bytes: the same configuration (a 20x cheaper test)
        if self._computed and key == self._q_bytes:
            return
        self.q = q.copy()  # a copy: the caller may reuse its array
        self._q_bytes = key
        self._computed = False  # until the backend has succeeded
        self._stamp += 1
        if self.backend == "pinocchio":
            qp = self._q_pin
            if self._q_to_pin is not None:
                gather(q, self._q_to_pin, qp)
            elif self.floating:
                qp[:3] = q[:3]
                qp[3:6] = q[4:7]
                qp[6] = q[3]
                qp[self.joint_map.pin_q_index] = q[7:]
            else:
                qp[self.joint_map.pin_q_index] = q
            pin.computeJointJacobians(self._pin_model, self._pin_data, qp)  # includes forward kinematics
        else:
            self._mj_data.qpos[self.joint_map.mj_qpos_index] = q
            mujoco.mj_kinematics(self._mj_model, self._mj_data)
            mujoco.mj_comPos(self._mj_model, self._mj_data)
        self._computed = True

    def _place(self, handle: int) -> None:
        ident = self._ids[handle]
        if self.backend == "pinocchio":
            placement = pin.updateFramePlacement(self._pin_model, self._pin_data, ident)
            # New arrays every update (a caller may keep last tick's): the pose wxyz_xyz with
            # the quaternion of SE3ToXYZQUAT (Eigen's conversion), the rotation and position.
            pose, rotation, position = np.empty(7), np.empty((3, 3)), np.empty(3)
            place_frame(placement.homogeneous, pose, rotation, position)
            self._poses[handle] = pose
            self._rotations[handle] = rotation
            self._positions[handle] = position
            self._pose_stamp[handle] = self._rotation_stamp[handle] = self._stamp
            return
        if self._is_site[handle]:
            rotation = self._mj_data.site_xmat[ident].reshape(3, 3).copy()
            position = self._mj_data.site_xpos[ident].copy()
        else:
            rotation = self._mj_data.xmat[ident].reshape(3, 3).copy()
            position = self._mj_data.xpos[ident].copy()
        self._rotations[handle] = rotation
        self._positions[handle] = position
        self._poses[handle] = lie.pose_from_matrix(rotation, position)
        self._pose_stamp[handle] = self._rotation_stamp[handle] = self._stamp

    def frame_pose(self, handle: int) -> np.ndarray:
        """World pose ``wxyz_xyz`` (7,) of a frame (do not modify)."""
        if self._pose_stamp[handle] != self._stamp:
            self._place(handle)
        return self._poses[handle]

    def frame_rotation(self, handle: int) -> np.ndarray:
        """World rotation (3, 3) of a frame (do not modify)."""
        if self._rotation_stamp[handle] != self._stamp:
            self._place(handle)
        return self._rotations[handle]

    def frame_position(self, handle: int) -> np.ndarray:
        """World position (3,) m of a frame origin (do not modify)."""
        if self._rotation_stamp[handle] != self._stamp:
            self._place(handle)
        return self._positions[handle]

    def frame_jacobian(self, handle: int) -> np.ndarray:
        """World-aligned Jacobian (6, nv) ``[linear; angular]`` of a frame (do not modify)."""
        if self._jac_stamp[handle] == self._stamp:
            return self._jacobians[handle]
        out = self._jacobians[handle]
        ident = self._ids[handle]
        if self.backend == "pinocchio":
            jac = pin.getFrameJacobian(self._pin_model, self._pin_data, ident, pin.LOCAL_WORLD_ALIGNED)
            if self.floating:
                # Pinocchio's base columns are the base-frame twist; ours take the linear part
                # in world: J[:, :3] R_b^T, here exactly [I; 0] (R_b R_b^T), set at creation.
                gather_columns(jac, self._pin_joint_v, out, 3)
            else:
                gather_columns(jac, self._pin_v_index, out, 0)
        else:
            if self._is_site[handle]:
                mujoco.mj_jacSite(self._mj_model, self._mj_data, self._jacp, self._jacr, ident)
            else:
                mujoco.mj_jacBody(self._mj_model, self._mj_data, self._jacp, self._jacr, ident)
            np.take(self._jacp, self._mj_dofs, axis=1, out=out[:3])
            np.take(self._jacr, self._mj_dofs, axis=1, out=out[3:])
        self._jac_stamp[handle] = self._stamp
        return out

    def frame_jacobian_local(self, handle: int) -> np.ndarray:
        """Body Jacobian (6, nv) ``blkdiag(R^T, R^T) J_w``: the frame's twist in its own axes
        (mink's ``get_frame_jacobian``) (do not modify)."""
        if self._local_stamp[handle] == self._stamp:
            return self._local_jacobians[handle]
        out = self._local_jacobians[handle]
        if self.backend == "pinocchio" and self.compiled_jacobians:
            if self._pose_stamp[handle] != self._stamp:
                self._place(handle)
            pin_columns, columns = self._support[handle]
            body_jacobian(self._pin_J, self._rotations[handle], self._positions[handle], pin_columns, columns, out)
        elif self.backend == "pinocchio":
            jac = pin.getFrameJacobian(self._pin_model, self._pin_data, self._ids[handle], pin.LOCAL)
            if self.floating:
                # base linear columns, the base-frame velocity -> world velocity: J[:3, :3] R_b^T
                # = R_f^T R_b R_b^T = R_f^T, and J[3:, :3] = 0 (set at creation)
                out[:3, :3] = self.frame_rotation(handle).T
                gather_columns(jac, self._pin_joint_v, out, 3)
            else:
                gather_columns(jac, self._pin_v_index, out, 0)
        else:
            world = self.frame_jacobian(handle)
            rotation_t = self.frame_rotation(handle).T
            np.matmul(rotation_t, world[:3], out=out[:3])
            np.matmul(rotation_t, world[3:], out=out[3:])
        self._local_stamp[handle] = self._stamp
        return out

    def placement_inputs(self, handle: int) -> tuple | None:
        """The inputs of a compiled placement of a frame not yet placed this update, or None.

        ``(homogeneous (4, 4), pose (7,), rotation (3, 3), position (3,), data.J, support
        columns (Pinocchio's, canonical), body Jacobian (6, nv))``: the caller must run
        :func:`~tpgmm_wbc.control.kinematics_kernels.place_frame_and_body_jacobian` on them
        right away (the frame counts as placed: its new arrays are the model's). None on the
        MuJoCo backend, the reference path, or when the frame is already placed.
        """
        stamp = self._stamp
        if self.backend != "pinocchio" or not self.compiled_jacobians or self._pose_stamp[handle] == stamp:
            return None
        placement = pin.updateFramePlacement(self._pin_model, self._pin_data, self._ids[handle])
        pose, rotation, position = np.empty(7), np.empty((3, 3)), np.empty(3)
        self._poses[handle] = pose
        self._rotations[handle] = rotation
        self._positions[handle] = position
        self._pose_stamp[handle] = self._rotation_stamp[handle] = self._local_stamp[handle] = stamp
        pin_columns, columns = self._support[handle]
        return (
            placement.homogeneous,
            pose,
            rotation,
            position,
            self._pin_J,
            pin_columns,
            columns,
            self._local_jacobians[handle],
        )

    def frame_pose_and_body_jacobian(self, handle: int) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`frame_pose` and :meth:`frame_jacobian_local` in one call (the fused pose
        task's inputs: one compiled call for both on the Pinocchio backend)."""
        stamp = self._stamp
        if self._local_stamp[handle] == stamp:
            return self._poses[handle], self._local_jacobians[handle]
        if self.backend != "pinocchio" or not self.compiled_jacobians or self._pose_stamp[handle] == stamp:
            return self.frame_pose(handle), self.frame_jacobian_local(handle)
        placement = pin.updateFramePlacement(self._pin_model, self._pin_data, self._ids[handle])
        pose, rotation, position = np.empty(7), np.empty((3, 3)), np.empty(3)
        out = self._local_jacobians[handle]
        pin_columns, columns = self._support[handle]
        place_frame_and_body_jacobian(
            placement.homogeneous, pose, rotation, position, self._pin_J, pin_columns, columns, out
        )
        self._poses[handle] = pose
        self._rotations[handle] = rotation
        self._positions[handle] = position
        self._pose_stamp[handle] = self._rotation_stamp[handle] = self._local_stamp[handle] = stamp
        return pose, out

    def _base_rotation(self) -> np.ndarray:
        """World rotation R_b (3, 3) of the floating base at this update (computed once)."""
        if self._base_stamp == self._stamp:
            return self._base_matrix
        # the free-flyer's placement from the update (q's quaternion is unit: the same matrix
        # as from the normalised q[3:7], to rounding); only the Pinocchio backend uses it
        self._base_matrix = np.array(self._pin_data.oMi[1].rotation)
        self._base_stamp = self._stamp
        return self._base_matrix

    # -- centre of mass -------------------------------------------------------------------

    def _compute_com(self) -> None:
        if self.backend == "pinocchio":
            model, data = self._pin_model, self._pin_data
            pin.jacobianCenterOfMass(model, data, self._q_pin, False)
            # Mass welded to the world (fixed base) is not in data.com[0]: weigh it back in.
            m_moving, m_world = data.mass[0], self._world_inertia.mass
            total = m_moving + m_world
            self._com[:] = (m_moving * data.com[0] + m_world * self._world_inertia.lever) / total
            jac = data.Jcom * (m_moving / total)
            if self.floating:
                self._com_jacobian[:, :3] = jac[:, :3] @ self._base_rotation().T
                self._com_jacobian[:, 3:6] = jac[:, 3:6]
                self._com_jacobian[:, 6:] = jac[:, self._pin_v_index]
            else:
                np.take(jac, self._pin_v_index, axis=1, out=self._com_jacobian)
        else:
            model, data = self._mj_model, self._mj_data
            self._com[:] = self._masses @ data.xipos[self._mass_bodies] / self._masses.sum()
            total = np.zeros((3, model.nv))
            for body, mass in zip(self._mass_bodies, self._masses):
                mujoco.mj_jac(model, data, self._jacp, None, data.xipos[body], body)
                total += mass * self._jacp
            self._com_jacobian[:] = total[:, self._mj_dofs] / self._masses.sum()
        self._com_stamp = self._stamp

    def com(self) -> np.ndarray:
        """Robot centre of mass (3,), world frame, m (scene objects excluded)."""
        if self._com_stamp != self._stamp:
            self._compute_com()
        return self._com

    def com_jacobian(self) -> np.ndarray:
        """Jacobian (3, nv) of the centre of mass."""
        if self._com_stamp != self._stamp:
            self._compute_com()
        return self._com_jacobian

    # -- integration ----------------------------------------------------------------------

    def integrate(self, q: np.ndarray, v: np.ndarray, dt: float) -> np.ndarray:
        """``q`` moved by the canonical velocity ``v`` (nv,) during ``dt`` s (a new array).

        Fixed base: ``q + v dt``. Floating base: MuJoCo's ``mj_integratePos`` (base
        position by the world velocity, quaternion by the base-frame angular velocity).
        """
        if not self.floating:
            return q + v * dt
        if self._mj_is_canonical:  # MuJoCo's qpos and qvel are q and v: no scatter, no gather
            qpos = np.array(q, dtype=float)
            mujoco.mj_integratePos(self.robot.mj_model, qpos, np.ascontiguousarray(v, dtype=float), dt)
            return qpos
        qpos, qvel, jm = self._mj_qpos, self._mj_qvel, self.joint_map
        qpos[jm.mj_qpos_index] = q
        qvel[jm.mj_dof_index] = v
        mujoco.mj_integratePos(self.robot.mj_model, qpos, qvel, dt)
        return qpos[jm.mj_qpos_index]
