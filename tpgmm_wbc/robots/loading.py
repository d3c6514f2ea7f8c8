"""Load a robot by name: its Pinocchio model and its MuJoCo model, in agreement.

Both models are built from the same URDF. MuJoCo's side is edited with ``mujoco.MjSpec``:
a free joint on the base (floating mode) or the base mounted in the world (fixed mode), one
site per definition frame, joint armature/damping/friction and one torque motor per joint,
a floor, lights, a camera, and the scene elements of a scenario. The compiled model is
cached on disk (:mod:`tpgmm_wbc.robots.model_cache`).
"""

from __future__ import annotations

import hashlib
import inspect
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Protocol

import mujoco
import numpy as np
import pinocchio as pin

from ..errors import InputError
from . import collision_groups as cg
from .definition import RobotDefinition, ViewDefinition, load_definition
from .errors import RobotDefinitionError, RobotSourceError, UnknownFrameError
from .joint_map import JointMap
from .kinematics import FramePose
from .model_cache import ModelCache, cache_key
from .robot import BASE_JOINT, Robot
from .source import RobotSource, example_robot_data_version, read_source

#: Physics step of every model, s (1 kHz).
TIMESTEP = 0.001
LIMIT_TIME_CONSTANT = (
    0.002  # s, of the joint-limit constraints (MuJoCo solref); 2 x TIMESTEP, the stiffest MuJoCo allows
)
#: Offscreen framebuffer, pixels (the default 640 x 480 is too small for documentation).
OFFSCREEN_SIZE = (1280, 960)
FRAME_SITE_SIZE = 0.01


@dataclass(frozen=True)
class SceneContext:
    """What a scene element may know while it is added: where the robot's frames are.

    Attributes:
        robot: the robot's definition.
        floating: whether the robot's base is free.
        poses: frame/link name -> world pose at the build configuration (the robot's home).
        attachments: frame name -> (link, position (3,), rotation (3, 3)) in the link frame.
    """

    robot: RobotDefinition
    floating: bool
    poses: dict[str, FramePose]
    attachments: dict[str, tuple[str, np.ndarray, np.ndarray]]

    def pose(self, name: str) -> FramePose:
        if name not in self.poses:
            raise UnknownFrameError(name, self.poses)
        return self.poses[name]

    def attachment(self, name: str) -> tuple[str, np.ndarray, np.ndarray]:
        """The link a frame is on and the frame's offset in it (links map to themselves)."""
        if name not in self.attachments:
            raise UnknownFrameError(name, self.attachments)
        return self.attachments[name]


class SceneElement(Protocol):
    """Something added to a robot's MuJoCo model (see :mod:`tpgmm_wbc.simulation.scene`)."""

    name: str

    def cache_key(self) -> dict[str, Any]:
        """A JSON-serialisable description of everything that shapes the element."""

    def add_to(self, spec: mujoco.MjSpec, context: SceneContext) -> None:
        """Add bodies, geoms, joints, sites and equalities to ``spec``."""


# -- Pinocchio ------------------------------------------------------------------------------


def _fail(definition: RobotDefinition, key: str, problem: str) -> RobotDefinitionError:
    return RobotDefinitionError(definition.path, key, problem)


def _build_pinocchio(definition: RobotDefinition, source: RobotSource, floating: bool) -> pin.Model:
    """Pinocchio model from the URDF, with the definition's frames added as OP_FRAMEs."""
    try:
        if floating:
            model = pin.buildModelFromXML(source.text, pin.JointModelFreeFlyer())
        else:
            model = pin.buildModelFromXML(source.text)
    except (RuntimeError, ValueError) as exc:
        raise RobotSourceError(source.path, f"Pinocchio cannot read it ({exc})") from None
    first = 2 if floating else 1
    for j in range(first, model.njoints):
        if model.joints[j].nq != 1 or model.joints[j].nv != 1:
            raise RobotSourceError(
                source.path,
                f"joint {model.names[j]!r} is not a 1-DoF revolute or "
                f"prismatic joint (continuous joints are not supported)",
            )
    links = [f.name for f in model.frames if f.type == pin.FrameType.BODY]
    if definition.base_link not in links:
        raise _fail(definition, "base.link", f"unknown link {definition.base_link!r}; links are {', '.join(links)}")
    base_frame = model.frames[model.getFrameId(definition.base_link)]
    if base_frame.parentJoint != (1 if floating else 0) or not base_frame.placement.isIdentity():
        raise _fail(definition, "base.link", f"{definition.base_link!r} is not the URDF's root link")

    joints = [model.names[j] for j in range(first, model.njoints)]
    for group, names in definition.joint_groups.items():
        for name in names:
            if name not in joints:
                raise _fail(
                    definition, f"joint_groups.{group}", f"unknown joint {name!r}; joints are {', '.join(joints)}"
                )
    for name in definition.home:
        if name not in joints:
            raise _fail(definition, f"home.{name}", f"unknown joint; joints are {', '.join(joints)}")
    for frame in definition.frames.values():
        if frame.link not in links:
            raise _fail(
                definition, f"frames.{frame.name}.link", f"unknown link {frame.link!r}; links are {', '.join(links)}"
            )
        if frame.name in links or model.existFrame(frame.name):
            raise _fail(definition, f"frames.{frame.name}", "name already used by a link or frame of the URDF")
        parent_id = model.getFrameId(frame.link)
        parent = model.frames[parent_id]
        placement = parent.placement * pin.SE3(frame.rotation, frame.position)
        model.addFrame(pin.Frame(frame.name, parent.parentJoint, parent_id, placement, pin.FrameType.OP_FRAME))
    return model


def _mount(model: pin.Model, placement: pin.SE3) -> None:
    """Move a fixed-base Pinocchio model's root from the world origin to ``placement``."""
    for j in range(1, model.njoints):
        if model.parents[j] == 0:
            model.jointPlacements[j] = placement * model.jointPlacements[j]
    for f in range(1, len(model.frames)):
        frame = model.frames[f]
        if frame.parentJoint == 0:
            frame.placement = placement * frame.placement
            model.frames[f] = frame
    model.inertias[0] = model.inertias[0].se3Action(placement)


def _home_joints(
    definition: RobotDefinition, model: pin.Model, joint_names: Sequence[str], joint_map_pin_q: np.ndarray
) -> np.ndarray:
    values = np.array([definition.home.get(n, 0.0) for n in joint_names])
    lower = model.lowerPositionLimit[joint_map_pin_q]
    upper = model.upperPositionLimit[joint_map_pin_q]
    for name, value, lo, hi in zip(joint_names, values, lower, upper):
        if not lo - 1e-12 <= value <= hi + 1e-12:
            raise _fail(definition, f"home.{name}", f"{value} is outside the joint's limits [{lo}, {hi}]")
    return values


# -- MuJoCo ---------------------------------------------------------------------------------


def _camera_frame(view: ViewDefinition) -> tuple[np.ndarray, np.ndarray]:
    """Position and quaternion ``[w, x, y, z]`` of a camera looking at ``view.lookat`` from
    ``distance`` along (azimuth, elevation), as MuJoCo's free camera does. A MuJoCo camera
    looks along its -z axis with y up."""
    az, el = np.radians(view.azimuth), np.radians(view.elevation)
    forward = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    position = np.asarray(view.lookat) - view.distance * forward
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    quaternion = np.empty(4)
    mujoco.mju_mat2Quat(quaternion, np.column_stack([right, up, -forward]).ravel())
    return position, quaternion


def _add_world(spec: mujoco.MjSpec, view: ViewDefinition) -> None:
    """Floor, sky, lights, the overview camera and offscreen size."""
    spec.visual.global_.offwidth, spec.visual.global_.offheight = OFFSCREEN_SIZE
    spec.visual.headlight.ambient = [0.25, 0.25, 0.25]
    spec.visual.headlight.diffuse = [0.3, 0.3, 0.3]
    spec.visual.headlight.specular = [0.1, 0.1, 0.1]
    spec.visual.quality.shadowsize = 8192  # the default map shows acne on a large floor
    spec.visual.map.shadowclip = 3.0  # the shadow map covers the floor seen by the cameras
    spec.add_texture(
        name="sky",
        type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
        rgb1=[0.55, 0.7, 0.9],
        rgb2=[0.95, 0.97, 1.0],
        width=512,
        height=512,
    )
    checker = spec.add_texture(
        name="floor_checker",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=[0.72, 0.72, 0.7],
        rgb2=[0.58, 0.58, 0.56],
        width=512,
        height=512,
    )
    material = spec.add_material(name="floor", texrepeat=[8, 8], reflectance=0.0)
    material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = checker.name
    floor = spec.worldbody.add_geom(
        name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[5.0, 5.0, 0.05], material="floor"
    )
    floor.contype, floor.conaffinity = cg.FLOOR_MASKS
    spec.worldbody.add_light(
        name="sun",
        type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
        pos=[-1.5, -1.0, 5.0],
        dir=[0.3, 0.2, -1.0],
        diffuse=[0.5, 0.5, 0.5],
        castshadow=True,
    )
    spec.worldbody.add_light(
        name="fill",
        type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
        pos=[2.0, 1.5, 5.0],
        dir=[-0.4, -0.3, -1.0],
        diffuse=[0.2, 0.2, 0.2],
        castshadow=False,
    )
    position, quaternion = _camera_frame(view)
    spec.worldbody.add_camera(name="overview", pos=position, quat=quaternion)


def _edit_robot(
    spec: mujoco.MjSpec,
    definition: RobotDefinition,
    joint_names: Sequence[str],
    efforts: np.ndarray,
    floating: bool,
    base_pose: np.ndarray,
) -> None:
    """Base mounting, collision masks, joint dynamics, actuators and frame sites."""
    spec.modelname = definition.name
    spec.option.timestep = TIMESTEP
    # Implicit in velocity: the actuators' damping (kd) and joint damping stay stable at 1 kHz
    # even on light wrist links.
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    base = spec.body(definition.base_link)
    base.pos, base.quat = base_pose[:3], base_pose[3:]
    if floating:
        base.add_freejoint(name=BASE_JOINT)
    for geom in spec.geoms:
        if geom.contype or geom.conaffinity:
            geom.contype, geom.conaffinity = cg.ROBOT_MASKS
            geom.group = cg.COLLISION_GROUP
        else:
            geom.group = cg.VISUAL_GROUP
    for name, effort in zip(joint_names, efforts):
        gains = definition.gains_of(name)
        joint = spec.joint(name)
        joint.armature, joint.frictionloss = gains.armature, gains.frictionloss
        joint.damping = [gains.damping, 0.0, 0.0]  # MuJoCo 4: polynomial damping, linear term first
        # Joint limits as stiff as the 1 kHz step allows (time constant 2 ms instead of
        # MuJoCo's 20 ms): a joint pressed against its stop by gravity or a saturated
        # actuator then stays within about a milliradian of it.
        joint.solref_limit = [LIMIT_TIME_CONSTANT, 1.0]
        # A torque motor (force = ctrl, N m): the simulation's joint controller computes the
        # torque from the model's inverse dynamics every physics step.
        actuator = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        actuator.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        actuator.biastype = mujoco.mjtBias.mjBIAS_NONE
        actuator.gainprm[0] = 1.0
        actuator.forcelimited = False
        if np.isfinite(effort) and 0 < effort < 1e300:
            actuator.ctrllimited = True
            actuator.ctrlrange = [-effort, effort]
        else:
            actuator.ctrllimited = False
    for frame in definition.frames.values():
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, frame.rotation.ravel())
        spec.body(frame.link).add_site(
            name=frame.name,
            pos=frame.position,
            quat=quat,
            size=[FRAME_SITE_SIZE] * 3,
            group=cg.SITE_GROUP,
            rgba=[1.0, 0.2, 0.2, 1.0],
        )


def _code_fingerprint(scene: Sequence[SceneElement]) -> str:
    """Hash of the source of the modules that shape the compiled model."""
    files = sorted(Path(__file__).parent.glob("*.py"))
    files += [Path(inspect.getfile(type(e))) for e in scene]
    digest = hashlib.blake2b(digest_size=16)
    for file in dict.fromkeys(files):
        digest.update(file.read_bytes())
    return digest.hexdigest()


def _model_inputs(
    definition: RobotDefinition, source: RobotSource, base_mode: str, scene: Sequence[SceneElement]
) -> dict[str, Any]:
    assets = []
    for file in source.asset_files:
        stat = file.stat()
        assets.append([str(file), stat.st_size, stat.st_mtime_ns])
    return {
        "definition": definition.as_dict(),
        "base_mode": base_mode,
        "urdf": hashlib.blake2b(source.text.encode(), digest_size=16).hexdigest(),
        "assets": assets,
        "scene": [[type(e).__name__, e.cache_key()] for e in scene],
        "versions": {
            "mujoco": mujoco.__version__,
            "example-robot-data": example_robot_data_version(),
            "python": sys.version_info[:2],
            "code": _code_fingerprint(scene),
        },
    }


# -- the public entry point -----------------------------------------------------------------


def load_robot(
    robot: str | Path,
    base: str | None = None,
    scene: Sequence[SceneElement] = (),
    posture: Mapping[str, float] | None = None,
    cache: ModelCache | bool = True,
) -> Robot:
    """Build a robot's Pinocchio and MuJoCo models by name (or definition path).

    Args:
        robot: a name from :func:`tpgmm_wbc.robots.available_robots`, or a definition file.
        base: ``"fixed"`` or ``"floating"``; default: the definition's ``base.mode``.
        scene: scene elements to compile into the MuJoCo model (broom, tray, targets...).
        posture: joint name -> angle (rad) replacing the definition's home for these joints
            (a scenario's start posture; scene objects are placed for it).
        cache: a :class:`ModelCache`, True for the default cache folder, False for none.

    Returns:
        the :class:`Robot`. Its home configuration stands on the floor (floating base) or is
        mounted with the feet ``base.fixed_clearance`` above it (fixed base).

    Raises:
        UnknownRobotError: no such robot; lists the available ones.
        RobotDefinitionError: malformed definition, or names absent from the URDF (listed).
        InputError: ``base`` not allowed for this robot.
    """
    definition = load_definition(robot)
    if posture:
        definition = replace(definition, home={**definition.home, **{str(k): float(v) for k, v in posture.items()}})
    base_mode = base or definition.base_mode
    if base_mode not in definition.base_modes:
        raise InputError(
            "base", f"one of {', '.join(definition.base_modes)} for robot {definition.name!r}", repr(base_mode)
        )
    floating = base_mode == "floating"
    source = read_source(definition)
    pin_model = _build_pinocchio(definition, source, floating)
    first = 2 if floating else 1
    pin_joint_names = [pin_model.names[j] for j in range(first, pin_model.njoints)]

    # MuJoCo's joint order (the URDF's depth-first order) is the canonical one; read it from a
    # spec, which parses the URDF without compiling meshes.
    spec = mujoco.MjSpec.from_string(source.mujoco_text())
    joint_names = tuple(j.name for j in spec.joints if j.type != mujoco.mjtJoint.mjJNT_FREE)
    if sorted(joint_names) != sorted(pin_joint_names):
        raise RobotSourceError(source.path, "Pinocchio and MuJoCo read different joints from the URDF")
    pin_q_index = np.array([pin_model.joints[pin_model.getJointId(n)].idx_q for n in joint_names])
    home_joints = _home_joints(definition, pin_model, joint_names, pin_q_index)

    base_pose = _base_pose(definition, pin_model, floating, pin_q_index, home_joints)
    if not floating:
        _mount(pin_model, pin.XYZQUATToSE3(np.concatenate([base_pose[:3], base_pose[[4, 5, 6, 3]]])))
    efforts = pin_model.effortLimit[[pin_model.joints[pin_model.getJointId(n)].idx_v for n in joint_names]]

    _edit_robot(spec, definition, joint_names, efforts, floating, base_pose)
    _add_world(spec, definition.view)
    robot_bodies = [b.name for b in spec.bodies if b.name != "world"]
    _check_scene_names(scene)
    if scene:
        context = _scene_context(definition, pin_model, floating, home_joints, base_pose, pin_q_index)
        for element in scene:
            element.add_to(spec, context)

    model_cache = cache if isinstance(cache, ModelCache) else ModelCache(enabled=bool(cache))
    key = cache_key(_model_inputs(definition, source, base_mode, scene))
    mj_model = model_cache.get_or_compile(key, lambda: _compile(spec, source))

    joint_map = JointMap.build(pin_model, mj_model, joint_names, BASE_JOINT if floating else None)
    home = np.concatenate([base_pose, home_joints]) if floating else home_joints
    links = tuple(f.name for f in pin_model.frames if f.type == pin.FrameType.BODY and f.name != "universe")
    actuators = np.array([mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in joint_names])
    velocity = pin_model.velocityLimit[joint_map.pin_v_index].copy()
    return Robot(
        definition=definition,
        base_mode=base_mode,
        pin_model=pin_model,
        mj_model=mj_model,
        joint_map=joint_map,
        home=home,
        base_pose=base_pose,
        frame_names=tuple(definition.frames),
        link_names=links,
        mj_body_ids=tuple(mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_BODY, b) for b in robot_bodies),
        mj_actuator_ids=actuators,
        velocity_limits=velocity,
        scene=tuple(scene),
        cache_hit=bool(model_cache.last_hit),
    )


def _compile(spec: mujoco.MjSpec, source: RobotSource) -> mujoco.MjModel:
    try:
        return spec.compile()
    except ValueError as exc:
        raise RobotSourceError(source.path, f"MuJoCo cannot compile it ({exc})") from None


def _check_scene_names(scene: Sequence[SceneElement]) -> None:
    names = [e.name for e in scene]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise InputError("scene", "elements with distinct names", f"duplicates {', '.join(duplicates)}")


def _pin_home(
    pin_model: pin.Model,
    floating: bool,
    pin_q_index: np.ndarray,
    joints: np.ndarray,
    base_pose: np.ndarray | None = None,
) -> np.ndarray:
    q = pin.neutral(pin_model)
    if floating and base_pose is not None:
        q[:3] = base_pose[:3]
        q[3:7] = base_pose[[4, 5, 6, 3]]
    q[pin_q_index] = joints
    return q


def _base_pose(
    definition: RobotDefinition, pin_model: pin.Model, floating: bool, pin_q_index: np.ndarray, home_joints: np.ndarray
) -> np.ndarray:
    """World pose ``[p, e_wxyz]`` of the base at home: soles on the floor (floating) or
    ``fixed_clearance`` above it (fixed); robots without feet use ``base.position``."""
    position = definition.base_position.copy()
    feet = definition.frames_with_role("foot")
    if feet:
        data = pin_model.createData()
        pin.framesForwardKinematics(pin_model, data, _pin_home(pin_model, floating, pin_q_index, home_joints))
        lowest = min(data.oMf[pin_model.getFrameId(f)].translation[2] for f in feet)
        position[2] = -lowest + (0.0 if floating else definition.fixed_clearance)
    return np.concatenate([position, [1.0, 0.0, 0.0, 0.0]])


def _scene_context(
    definition: RobotDefinition,
    pin_model: pin.Model,
    floating: bool,
    home_joints: np.ndarray,
    base_pose: np.ndarray,
    pin_q_index: np.ndarray,
) -> SceneContext:
    data = pin_model.createData()
    pin.framesForwardKinematics(pin_model, data, _pin_home(pin_model, floating, pin_q_index, home_joints, base_pose))
    poses, attachments = {}, {}
    for frame in pin_model.frames:
        if frame.type not in (pin.FrameType.BODY, pin.FrameType.OP_FRAME) or frame.name == "universe":
            continue
        placement = data.oMf[pin_model.getFrameId(frame.name)]
        poses[frame.name] = FramePose(placement.translation.copy(), placement.rotation.copy())
        if frame.name in definition.frames:
            spec = definition.frames[frame.name]
            attachments[frame.name] = (spec.link, spec.position, spec.rotation)
        elif frame.type == pin.FrameType.BODY:
            attachments[frame.name] = (frame.name, np.zeros(3), np.eye(3))
    return SceneContext(definition, floating, poses, attachments)
