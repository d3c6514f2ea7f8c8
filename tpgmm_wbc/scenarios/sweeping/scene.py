"""The sweeping scene: Talos on a fixed base, a broom between its hands, a marked sweep area.

The broom hangs from the right tool frame on a passive ball joint (thesis §4.3.1: a Cardan
joint on the right end-effector) and is held by the left tool frame through a ball-and-
socket ``connect`` equality. The area is a :class:`~tpgmm_wbc.simulation.FloorArea` whose
frame sits at the sweep point. One MuJoCo model serves every area pose: :func:`place` moves
the area (a static body) and puts the robot and the broom at a start posture.

The start posture for a motion and an area comes from inverse kinematics with the sweeping
task stack (``tasks/talos_sweeping.yaml``) on a kinematic plant (:func:`start_posture`).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ...control.stack import TaskStack
from ...errors import InputError
from ...geometry import quaternion as quat
from ...robots import Robot, load_robot
from ...runtime.loop import ControlLoop, KinematicPlant
from ...runtime.stack_file import load_stack
from ...simulation import Broom, FloorArea, Simulator
from .motion import AreaPose, SweepMotion

ROBOT = "talos"
STACK = "talos_sweeping"
PIVOT_FRAME, HELD_FRAME = "right_tool", "left_tool"  # the broom's ball joint, the holding hand
HAND_FRAMES = {"left": HELD_FRAME, "right": PIVOT_FRAME}
HAND_TASKS = {"left": ("left_position", "left_orientation"), "right": ("right_position", "right_orientation")}
BROOM, AREA = "broom", "area"
HEAD_HEIGHT = 0.05  # m, the broom head's height (its box's z extent)
BROOM_MASS = 0.25  # kg: a light broom (the load the joint controller does not compensate stays small)
AREA_SIZE = (0.45, 0.9)  # m, along the area's x (towards the robot) and y (the stroke)

#: The demonstrations' nominal area: in front and to the left, its x axis pointing from
#: the pivot hand to the sweep point (the robot's torso turns right to hold the broom there).
NOMINAL_AREA = AreaPose((0.87, 0.60), float(np.deg2rad(55.0)))
#: The vertical axis the robot turns about (torso_1_joint, at the base origin), m.
TORSO_AXIS = (0.0, 0.0)

IK_TICKS = 400
IK_TOLERANCE = 1e-3  # m / rad: a start posture further than this from its targets is refused


class UnreachableStartError(InputError):
    """The start pose of a sweep cannot be reached by the robot."""


@dataclass
class SweepScene:
    """The compiled scene for one broom (its reach and span) and the rest orientations.

    Attributes:
        robot: Talos (fixed base) with the broom and the area in its MuJoCo model.
        motion: the nominal motion, with the hands' rest orientations (area frame) read from
            the nominal start posture.
        home: (n,) joint angles the scene was compiled at (the nominal start).
    """

    robot: Robot
    motion: SweepMotion
    home: np.ndarray

    def simulator(self) -> Simulator:
        return Simulator(self.robot)

    def stack(self) -> TaskStack:
        return sweeping_stack(self.robot)


def sweeping_stack(robot: Robot | None = None) -> TaskStack:
    """The sweeping task stack (``tasks/talos_sweeping.yaml``) on ``robot``."""
    return load_stack(STACK, robot=robot)


def hand_targets(motion: SweepMotion, area: AreaPose, t: float) -> dict[str, np.ndarray]:
    """Base-frame poses of both hands at time ``t``: ``{side}_position`` (3,), ``{side}_orientation`` (4,)."""
    poses = motion.poses(t)
    out = {}
    for side in ("left", "right"):
        p, e = area.to_base(poses[f"{side}_position"][0], poses[f"{side}_orientation"][0])
        out[f"{side}_position"], out[f"{side}_orientation"] = p, e
    return out


def start_posture(
    motion: SweepMotion, area: AreaPose, stack: TaskStack, q: np.ndarray | None = None, orientation: bool = True
) -> np.ndarray:
    """Joint angles (n,) with both hands at the motion's first poses (:func:`reach`).

    Args:
        stack: the sweeping stack (its own robot model: no scene needed).
        q: initial guess (default the robot's home).
        orientation: also reach the rest orientations (False: positions only).

    Raises:
        UnreachableStartError: a hand stays more than 1 mm / 1 mrad from its target.
    """
    return reach(stack, hand_targets(motion, area, 0.0), q, orientation=orientation)


def reach(
    stack: TaskStack,
    targets: dict[str, np.ndarray],
    q: np.ndarray | None = None,
    orientation: bool = True,
    tolerance: float | None = IK_TOLERANCE,
) -> np.ndarray:
    """Joint angles (n,) with both hands at ``targets`` (``{side}_position``,
    ``{side}_orientation``, base frame): IK with the stack's hand tasks (position weight 10,
    orientation 1 or 0) on a kinematic plant from ``q`` (default the robot's home). The
    hand tasks' gains and weights are restored afterwards.

    Raises:
        UnreachableStartError: with a ``tolerance``, a hand stays further than it (m, rad).
    """
    plant = KinematicPlant(stack, q)
    loop = ControlLoop(stack, plant)
    loop.start()
    saved = {}
    for side, (pos_name, ori_name) in HAND_TASKS.items():
        pos, ori = stack.task(pos_name), stack.task(ori_name)
        saved[pos_name], saved[ori_name] = (pos.gain, pos.weight), (ori.gain, ori.weight)
        pos.gain, ori.gain = 20.0, 20.0
        pos.set_weight(10.0)
        ori.set_weight(1.0 if orientation else 0.0)
        pos.set_target(targets[f"{side}_position"])
        ori.set_target(targets[f"{side}_orientation"])
        pos.set_feedforward(None)
        ori.set_feedforward(None)
    for _ in range(IK_TICKS):
        loop.tick()
    for name, (gain, weight) in saved.items():
        stack.task(name).gain = gain
        stack.task(name).set_weight(weight)
    if tolerance is not None:
        model = loop.model
        model.update(plant.q)
        for side, frame in HAND_FRAMES.items():
            handle = model.frame(frame)
            error = np.linalg.norm(model.frame_position(handle) - targets[f"{side}_position"])
            angle = (
                float(quat.angle_between(model.frame_pose(handle)[:4], targets[f"{side}_orientation"]))
                if orientation
                else 0.0
            )
            if error > tolerance or angle > tolerance:
                raise UnreachableStartError(
                    f"{side} hand start",
                    f"a reachable pose (within {tolerance})",
                    f"{error * 1e3:.1f} mm and {np.rad2deg(angle):.2f} deg away",
                )
    return plant.q.copy()


def build_scene(motion: SweepMotion = SweepMotion(), area: AreaPose = NOMINAL_AREA) -> SweepScene:
    """Compile the scene at the nominal start posture; the hands' rest orientations (area
    frame) are those the position-only IK settles in."""
    stack = sweeping_stack(load_robot(ROBOT, base="fixed"))
    q = start_posture(motion, area, stack, orientation=False)
    model = stack.controller.model
    model.update(q)
    rest = {
        side: quat.multiply(quat.conjugate(area.quaternion), model.frame_pose(model.frame(frame))[:4])
        for side, frame in HAND_FRAMES.items()
    }
    motion = motion.with_rest(rest["right"], rest["left"])
    names = stack.robot.joint_names
    broom = Broom(
        name=BROOM,
        grip=PIVOT_FRAME,
        held_by=HELD_FRAME,
        length=motion.reach - HEAD_HEIGHT,
        head=(0.3, 0.07, HEAD_HEIGHT),
        mass=BROOM_MASS,
        collides=False,
    )
    floor = FloorArea(name=AREA, center=area.center, size=AREA_SIZE, yaw=area.yaw)
    robot = load_robot(ROBOT, base="fixed", scene=[broom, floor], posture=dict(zip(names, map(float, q))))
    return SweepScene(robot, motion, q)


def place(sim: Simulator, area: AreaPose, q: np.ndarray) -> None:
    """Put the area at ``area``, the robot at rest at ``q`` and the broom along its hands.

    The ball joint's quaternion is set so that the handle runs from the pivot through the
    left hand; MuJoCo then starts with the ``connect`` equality satisfied.
    """
    model, data = sim.model, sim.data
    body = sim.body_id(AREA)
    model.body_pos[body] = area.position
    model.body_quat[body] = area.quaternion
    sim.reset(q)
    broom = sim.body_id(BROOM)
    joint = model.body_jntadr[broom]
    if joint < 0 or model.jnt_type[joint] != mujoco.mjtJoint.mjJNT_BALL:
        raise InputError("scene", "a broom on a ball joint", "none")
    adr = model.jnt_qposadr[joint]
    data.qpos[adr : adr + 4] = quat.IDENTITY
    mujoco.mj_kinematics(model, data)
    grip, held = sim.frame_pose(PIVOT_FRAME).position, sim.frame_pose(HELD_FRAME).position
    axis = (held - grip) / np.linalg.norm(held - grip)
    rest = data.xmat[broom].reshape(3, 3)  # broom frame with the joint at identity
    turn = _shortest_rotation(rest[:, 2], axis)  # world rotation: rest z -> the handle
    # R_rest Rj = turn R_rest  =>  Rj = R_rest^T turn R_rest
    data.qpos[adr : adr + 4] = quat.from_matrix(rest.T @ turn @ rest)
    mujoco.mj_forward(model, data)


def _shortest_rotation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The rotation (3, 3) turning unit vector ``a`` onto unit vector ``b`` about ``a x b``."""
    axis = np.cross(a, b)
    s, c = np.linalg.norm(axis), float(np.dot(a, b))
    if s < 1e-12:
        return np.eye(3)
    return quat.to_matrix(quat.exp(0.5 * np.arctan2(s, c) * axis / s))
