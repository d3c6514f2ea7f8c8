"""The shaking scene: Unitree G1 on a fixed base, a tray on a stand, a free bottle on it.

Thesis ch. 5 (Fig. 5.3; ``docs/method.md``): the robot reaches for a bottle standing on a
tray in front of it, grasps it between its palms, brings it in front of its chest and
shakes it. The bottle's pose on the tray varies per demonstration (:class:`BottlePose`: a
position on the tray plane and a yaw); the tray is moved with it (its top centre under the
bottle, turned by the same yaw), so that the bottle's *initial* pose is the object frame of
learning. That frame does not move with the bottle once it is grasped: it plays the role of
the tray's frame of thesis §5.3.

Contacts: the bottle touches the tray (and the floor), **not** the robot: the hands pass
through it rather than pushing it over, and the grasp is two weld equalities between the
palms' links and the bottle (:class:`HandWelds`, compiled disabled; :mod:`.grasp` switches
them on). The tray touches the robot like any object.

One MuJoCo model serves every bottle pose: :func:`place` moves the tray (a static body), puts
the bottle on it at rest and the robot at rest at a start posture.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import mujoco
import numpy as np

from ...control.stack import TaskStack
from ...geometry import quaternion as quat
from ...robots import Robot, SceneContext, load_robot
from ...robots import collision_groups as cg
from ...runtime.stack_file import load_stack
from ...simulation import Bottle, Simulator, Tray
from ..sweeping.motion import yaw_quaternion

ROBOT = "g1"
STACK = "g1_shaking"
HAND_FRAMES = {"left": "left_tool", "right": "right_tool"}
HAND_TASKS = {"left": ("left_position", "left_orientation"), "right": ("right_position", "right_orientation")}
BOTTLE, TRAY = "bottle", "tray"
BOTTLE_RADIUS = 0.05  # m: held between two palms
BOTTLE_HEIGHT = 0.25  # m
BOTTLE_MASS = 0.3  # kg
#: Height of the tray's top surface, m: G1's fixed base puts the pelvis at 0.79 m, so the
#: bottle's middle (the grasp height) is about 0.24 m above the pelvis, below the shoulders (1.08 m).
TRAY_TOP = 0.90
TRAY_SIZE = (0.30, 0.30, 0.015)  # m: x (away from the robot), y, thickness
#: The start posture (the rest of the robot's home): forearms raised, the palms at about
#: (0.27, +-0.16, 1.07) m, above the tray and behind its near edge (from G1's home, with the
#: hands low in front of the hips, they would reach up through the tray).
START_POSTURE = {
    "left_shoulder_pitch_joint": 0.0,
    "right_shoulder_pitch_joint": 0.0,
    "left_shoulder_roll_joint": 0.5,
    "right_shoulder_roll_joint": -0.5,
    "left_elbow_joint": -0.6,
    "right_elbow_joint": -0.6,
}
#: The demonstrations' nominal bottle pose: straight in front of the robot.
NOMINAL_X, NOMINAL_Y = 0.36, 0.0


@dataclass(frozen=True)
class BottlePose:
    """Pose of the bottle's base on the tray plane, robot base (world) frame.

    Attributes:
        center: (2,) m, the bottle's axis on the tray's top surface (z = :data:`TRAY_TOP`).
        yaw: rad about the vertical (the bottle frame's x points away from the robot at 0).
    """

    center: tuple[float, float]
    yaw: float

    @property
    def position(self) -> np.ndarray:
        """(3,) m, the centre of the bottle's base."""
        return np.array([self.center[0], self.center[1], TRAY_TOP])

    @property
    def quaternion(self) -> np.ndarray:
        return yaw_quaternion(self.yaw)

    @property
    def rotation(self) -> np.ndarray:
        return quat.to_matrix(self.quaternion)

    def to_world(self, positions: np.ndarray, quaternions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Bottle-frame positions (..., 3) and quaternions (..., 4) into the world frame."""
        return positions @ self.rotation.T + self.position, quat.multiply(self.quaternion, quaternions)

    def to_bottle(self, positions: np.ndarray, quaternions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World-frame positions (..., 3) and quaternions (..., 4) into the bottle frame."""
        return (
            (positions - self.position) @ self.rotation,
            quat.multiply(quat.conjugate(self.quaternion), quaternions),
        )


NOMINAL_BOTTLE = BottlePose((NOMINAL_X, NOMINAL_Y), 0.0)


@dataclass(frozen=True)
class HandWelds:
    """Two weld equalities, hand link <-> bottle, compiled **disabled** (the grasp).

    Also takes the robot out of the bottle's contacts (the bottle's geoms get the held
    tool's masks: they touch the floor and objects such as the tray, not the robot), so a
    palm may touch the bottle's surface, or sink a little into it, without pushing it.
    :class:`.grasp.Grasp` sets each weld's relative pose to the current one and enables it.

    Attributes: name (a prefix of the equalities' names); bottle: the bottle's body;
    frames: the hands' frames (the welds act on the links that carry them).
    """

    name: str
    bottle: str
    frames: tuple[str, str] = ("left_tool", "right_tool")

    def cache_key(self) -> dict[str, Any]:
        return asdict(self)

    def equality(self, side: str) -> str:
        return f"{self.name}_{side}"

    def add_to(self, spec: mujoco.MjSpec, context: SceneContext) -> None:
        body = spec.body(self.bottle)
        for geom in body.geoms:
            geom.contype, geom.conaffinity = cg.HELD_TOOL_MASKS
        for side, frame in zip(("left", "right"), self.frames):
            link = context.attachment(frame)[0]
            spec.add_equality(
                name=self.equality(side),
                type=mujoco.mjtEq.mjEQ_WELD,
                objtype=mujoco.mjtObj.mjOBJ_BODY,
                name1=link,
                name2=self.bottle,
                active=False,
            )


WELDS = HandWelds(name="grasp", bottle=BOTTLE, frames=(HAND_FRAMES["left"], HAND_FRAMES["right"]))


@dataclass
class ShakeScene:
    """The compiled scene.

    Attributes:
        robot: G1 (fixed base) with the tray, the bottle and the grasp's welds in its model.
        home: (n,) joint angles the robot starts every demonstration at.
    """

    robot: Robot
    home: np.ndarray

    def simulator(self) -> Simulator:
        return Simulator(self.robot)

    def stack(self) -> TaskStack:
        return shaking_stack(self.robot)


def shaking_stack(robot: Robot | None = None) -> TaskStack:
    """The shaking task stack (``tasks/g1_shaking.yaml``) on ``robot``."""
    return load_stack(STACK, robot=robot)


def scene_elements(pose: BottlePose = NOMINAL_BOTTLE) -> list:
    """The tray, the bottle on it and the grasp's welds, built at ``pose``."""
    tray = Tray(name=TRAY, position=tuple(pose.position), size=TRAY_SIZE)
    bottle = Bottle(name=BOTTLE, tray=tray, radius=BOTTLE_RADIUS, height=BOTTLE_HEIGHT, mass=BOTTLE_MASS)
    return [tray, bottle, WELDS]


def build_scene() -> ShakeScene:
    """Compile G1 (fixed base, at :data:`START_POSTURE`) with the tray and the bottle at the nominal pose."""
    robot = load_robot(ROBOT, base="fixed", scene=scene_elements(), posture=START_POSTURE)
    return ShakeScene(robot, robot.home.copy())


def place(sim: Simulator, pose: BottlePose, q: np.ndarray) -> None:
    """Tray and bottle at ``pose`` (the bottle upright, at rest), the robot at rest at ``q``,
    the grasp's welds off."""
    model, data = sim.model, sim.data
    tray = sim.body_id(TRAY)
    model.body_pos[tray] = pose.position
    model.body_quat[tray] = pose.quaternion
    for side in ("left", "right"):
        model.eq_active0[model.equality(WELDS.equality(side)).id] = 0
    sim.reset(q)  # resets eq_active to eq_active0
    bottle = sim.body_id(BOTTLE)
    joint = model.body_jntadr[bottle]
    if joint < 0 or model.jnt_type[joint] != mujoco.mjtJoint.mjJNT_FREE:
        from ...errors import InputError

        raise InputError("scene", "a bottle on a free joint", "none")
    adr, dof = model.jnt_qposadr[joint], model.jnt_dofadr[joint]
    data.qpos[adr : adr + 3] = pose.position + [0.0, 0.0, 1e-4]
    data.qpos[adr + 3 : adr + 7] = pose.quaternion
    data.qvel[dof : dof + 6] = 0.0
    mujoco.mj_forward(model, data)


def bottle_pose(sim: Simulator) -> tuple[np.ndarray, np.ndarray]:
    """The bottle's measured world pose: position (3,) of its base centre, quaternion (4,)."""
    pose = sim.frame_pose(BOTTLE)
    return pose.position, pose.quaternion
