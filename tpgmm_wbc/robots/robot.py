"""A loaded robot: its definition, its Pinocchio and MuJoCo models, and the map between them."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np
import pinocchio as pin

from ..errors import InputError
from .definition import RobotDefinition
from .errors import UnknownFrameError
from .joint_map import JointMap
from .kinematics import BACKENDS, Kinematics

#: Name of the free joint added to the base of a floating-base robot in MuJoCo.
BASE_JOINT = "base_free_joint"


@dataclass
class Robot:
    """Everything known about one loaded robot (build with :func:`tpgmm_wbc.robots.load_robot`).

    Attributes:
        definition: the parsed definition file.
        base_mode: ``"fixed"`` or ``"floating"``.
        pin_model: Pinocchio model; definition frames are OP_FRAMEs; a fixed base is mounted at
            ``base_pose`` (world), a floating base has a free-flyer root joint.
        mj_model: compiled MuJoCo model: robot, floor, lights, camera, actuators, scene objects.
        joint_map: canonical <-> Pinocchio <-> MuJoCo index maps.
        home: (nq,) canonical home configuration (floating base: standing on the floor).
        base_pose: (7,) world pose of the base at home, ``[p, e_wxyz]``.
        frame_names: the definition's frames (MuJoCo sites, Pinocchio OP_FRAMEs).
        link_names: the URDF links (MuJoCo bodies, Pinocchio BODY frames).
        mj_body_ids: MuJoCo ids of the robot's bodies (scene objects excluded).
        mj_actuator_ids: (n,) MuJoCo actuator id of each canonical joint.
        velocity_limits: (n,) joint velocity limits from the URDF, rad/s.
        scene: the scene elements compiled into ``mj_model``.
        cache_hit: whether ``mj_model`` came from the on-disk cache.
    """

    definition: RobotDefinition
    base_mode: str
    pin_model: pin.Model
    mj_model: mujoco.MjModel
    joint_map: JointMap
    home: np.ndarray
    base_pose: np.ndarray
    frame_names: tuple[str, ...]
    link_names: tuple[str, ...]
    mj_body_ids: tuple[int, ...]
    mj_actuator_ids: np.ndarray
    velocity_limits: np.ndarray
    scene: tuple[Any, ...] = ()
    cache_hit: bool = False
    _kinematics: dict[str, Kinematics] = field(default_factory=dict, repr=False)

    @property
    def name(self) -> str:
        return self.definition.name

    @property
    def floating(self) -> bool:
        return self.joint_map.floating

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self.joint_map.joint_names

    def kinematics(self, backend: str = "pinocchio") -> Kinematics:
        """The robot's kinematics from ``"pinocchio"`` or ``"mujoco"`` (one instance per backend)."""
        if backend not in BACKENDS:
            raise InputError("backend", f"one of {', '.join(BACKENDS)}", repr(backend))
        if backend not in self._kinematics:
            self._kinematics[backend] = BACKENDS[backend](self)
        return self._kinematics[backend]

    def frames_with_role(self, role: str) -> list[str]:
        """Definition frames of one role: ``"hand"``, ``"foot"``, ``"tool"``."""
        return self.definition.frames_with_role(role)

    def check_frame(self, name: str) -> str:
        """``name`` if it is a definition frame or a link, else :class:`UnknownFrameError`."""
        if name not in self.frame_names and name not in self.link_names:
            raise UnknownFrameError(name, self.frame_names + self.link_names)
        return name

    def joint_indices(self, group: str) -> np.ndarray:
        """Indices, in the joint part of ``q`` (after the base), of a joint group's joints."""
        groups = self.definition.joint_groups
        if group not in groups:
            raise InputError("group", f"one of {', '.join(groups)}", repr(group))
        position = {n: i for i, n in enumerate(self.joint_names)}
        return np.array([position[n] for n in groups[group]], dtype=int)

    def random_configuration(self, rng: np.random.Generator, base_spread: float = 1.0) -> np.ndarray:
        """A random canonical ``q``: joints uniform within their limits, base anywhere within
        ``base_spread`` m of the home base position, with a uniformly random orientation."""
        limits = self.kinematics("pinocchio").joint_limits()
        joints = rng.uniform(limits.lower, limits.upper)
        if not self.floating:
            return joints
        quaternion = rng.normal(size=4)
        quaternion /= np.linalg.norm(quaternion)
        position = self.base_pose[:3] + rng.uniform(-base_spread, base_spread, 3)
        return np.concatenate([position, quaternion, joints])

    def integrate(self, q: np.ndarray, v: np.ndarray, dt: float = 1.0) -> np.ndarray:
        """``q`` moved by velocity ``v`` (nv,) for ``dt`` s (on the manifold, MuJoCo's convention)."""
        qpos = self.mj_model.qpos0.copy()
        self.joint_map.to_mujoco_qpos(np.asarray(q, dtype=float), qpos)
        qvel = np.zeros(self.mj_model.nv)
        qvel[self.joint_map.mj_dof_index] = v
        mujoco.mj_integratePos(self.mj_model, qpos, qvel, dt)
        return self.joint_map.from_mujoco_qpos(qpos)
