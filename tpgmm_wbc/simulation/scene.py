"""Scene objects declared with a scenario and compiled into the robot's MuJoCo model.

Pass them to :func:`tpgmm_wbc.robots.load_robot` (``scene=[...]``); each adds its bodies to
the model and a site named after itself that marks its frame (query it with
``Simulator.frame_pose(name)``; record it with a Recorder). A scenario file declares them as
a list of mappings, parsed by :func:`scene_from_config`::

    - {type: broom, name: broom, grip: left_hand, held_by: right_hand, length: 1.3}
    - {type: tray, name: tray, position: [0.5, 0.0, 0.9]}
    - {type: bottle, name: bottle, tray: tray}
    - {type: target, name: goal, position: [0.5, 0.3, 1.0]}
    - {type: floor_area, name: area, center: [0.6, 0.0], size: [0.6, 0.4], yaw: 0.0}
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import mujoco
import numpy as np

from ..checks import as_array, check_positive
from ..errors import InputError
from ..robots import SceneContext
from ..robots import collision_groups as cg

SITE_SIZE = [0.01, 0.01, 0.01]


def _quat(rotation: np.ndarray) -> np.ndarray:
    out = np.empty(4)
    mujoco.mju_mat2Quat(out, np.ascontiguousarray(rotation).ravel())
    return out


def _yaw_quat(yaw: float) -> list[float]:
    return [float(np.cos(yaw / 2)), 0.0, 0.0, float(np.sin(yaw / 2))]


def _frame_site(
    body: mujoco.MjsBody, name: str, pos: Sequence[float] = (0, 0, 0), quat: Sequence[float] = (1, 0, 0, 0)
) -> None:
    body.add_site(
        name=name, pos=list(pos), quat=list(quat), size=SITE_SIZE, group=cg.SITE_GROUP, rgba=[0.2, 0.2, 1.0, 1.0]
    )


def _inertia_from_geoms(body: mujoco.MjsBody) -> None:
    """Give ``body`` the mass and inertia of its geoms (with their ``mass``).

    The robot's model is compiled with ``inertiafromgeom="false"`` (URDF inertias only), so
    a scene body computes its inertia in a scratch model and declares it explicitly.
    """
    scratch = mujoco.MjSpec()
    probe = scratch.worldbody.add_body(name="probe")
    probe.add_freejoint()
    for geom in body.geoms:
        copy = probe.add_geom(type=geom.type, size=geom.size, pos=geom.pos, quat=geom.quat, mass=geom.mass)
        if not np.isnan(geom.fromto[0]):
            copy.fromto = geom.fromto
    model = scratch.compile()
    body.explicitinertial = True
    body.mass = float(model.body_mass[1])
    body.ipos = model.body_ipos[1].copy()
    body.iquat = model.body_iquat[1].copy()
    body.inertia = model.body_inertia[1].copy()


def _vector(value: Any, name: str, size: int) -> tuple[float, ...]:
    return tuple(float(v) for v in as_array(value, name, (size,)))


@dataclass(frozen=True)
class TargetSphere:
    """A visual target (no collision), movable at run time through ``data.mocap_pos``.

    Attributes: name; position (3,) m, world; radius m; rgba.
    """

    name: str
    position: tuple[float, float, float]
    radius: float = 0.03
    rgba: tuple[float, float, float, float] = (0.9, 0.15, 0.15, 0.6)

    def __post_init__(self):
        object.__setattr__(self, "position", _vector(self.position, f"{self.name}.position", 3))
        check_positive(self.radius, f"{self.name}.radius")

    def cache_key(self) -> dict[str, Any]:
        return asdict(self)

    def add_to(self, spec: mujoco.MjSpec, context: SceneContext) -> None:
        body = spec.worldbody.add_body(name=self.name, pos=list(self.position), mocap=True)
        geom = body.add_geom(
            type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[self.radius, 0, 0], rgba=list(self.rgba), group=cg.OBJECT_GROUP
        )
        geom.contype, geom.conaffinity = cg.VISUAL_MASKS
        _frame_site(body, self.name)


@dataclass(frozen=True)
class FloorArea:
    """A marked rectangle on the floor (no collision) with its own frame at its centre.

    Attributes: name; center (2,) m; size (2,) full side lengths, m; yaw rad about z; rgba.
    The frame: origin at the centre on the floor, x along the first side, z up.
    """

    name: str
    center: tuple[float, float]
    size: tuple[float, float] = (0.6, 0.4)
    yaw: float = 0.0
    rgba: tuple[float, float, float, float] = (0.1, 0.55, 0.25, 0.55)

    def __post_init__(self):
        object.__setattr__(self, "center", _vector(self.center, f"{self.name}.center", 2))
        object.__setattr__(self, "size", _vector(self.size, f"{self.name}.size", 2))
        for s in self.size:
            check_positive(s, f"{self.name}.size")

    def cache_key(self) -> dict[str, Any]:
        return asdict(self)

    def add_to(self, spec: mujoco.MjSpec, context: SceneContext) -> None:
        body = spec.worldbody.add_body(name=self.name, pos=[*self.center, 0.0], quat=_yaw_quat(self.yaw))
        sx, sy = self.size[0] / 2, self.size[1] / 2
        # raised a few millimetres: coplanar faces with the floor would z-fight in pictures
        fill = body.add_geom(
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[sx, sy, 0.001],
            pos=[0, 0, 0.0015],
            rgba=list(self.rgba),
            group=cg.OBJECT_GROUP,
        )
        fill.contype, fill.conaffinity = cg.VISUAL_MASKS
        border, rgba = 0.015, [0.05, 0.3, 0.1, 1.0]
        for pos, size in (
            ([0, sy, 0.002], [sx, border, 0.002]),
            ([0, -sy, 0.002], [sx, border, 0.002]),
            ([sx, 0, 0.002], [border, sy, 0.002]),
            ([-sx, 0, 0.002], [border, sy, 0.002]),
        ):
            edge = body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=size, pos=pos, rgba=rgba, group=cg.OBJECT_GROUP)
            edge.contype, edge.conaffinity = cg.VISUAL_MASKS
        _frame_site(body, self.name)


@dataclass(frozen=True)
class Tray:
    """A flat tray: fixed in the world on a stand, or carried rigidly by a robot frame.

    Attributes:
        name: also the tray's frame (centre of its top surface, z up).
        position: (3,) m, world position of the top surface centre (when not carried).
        frame: robot frame that carries the tray (e.g. ``"left_hand"``), or None.
        offset: (3,) m, top surface centre in that frame (when carried).
        size: (3,) full extents x, y, thickness, m.
        mass: kg.
    """

    name: str
    position: tuple[float, float, float] = (0.5, 0.0, 0.8)
    frame: str | None = None
    offset: tuple[float, float, float] = (0.0, 0.0, -0.05)
    size: tuple[float, float, float] = (0.35, 0.25, 0.015)
    mass: float = 0.4
    rgba: tuple[float, float, float, float] = (0.55, 0.35, 0.2, 1.0)

    def __post_init__(self):
        object.__setattr__(self, "position", _vector(self.position, f"{self.name}.position", 3))
        object.__setattr__(self, "offset", _vector(self.offset, f"{self.name}.offset", 3))
        object.__setattr__(self, "size", _vector(self.size, f"{self.name}.size", 3))
        check_positive(self.mass, f"{self.name}.mass")

    def cache_key(self) -> dict[str, Any]:
        return asdict(self)

    def top_pose(self, context: SceneContext) -> tuple[np.ndarray, np.ndarray]:
        """World position (3,) and rotation (3, 3) of the top surface centre at build time."""
        if self.frame is None:
            return np.array(self.position), np.eye(3)
        pose = context.pose(self.frame)
        return pose.position + pose.rotation @ np.array(self.offset), np.eye(3)

    def add_to(self, spec: mujoco.MjSpec, context: SceneContext) -> None:
        half = np.array(self.size) / 2
        if self.frame is None:
            body = spec.worldbody.add_body(name=self.name, pos=list(self.position))
            stand = body.add_geom(
                type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                size=[0.03, self.position[2] / 2, 0],
                pos=[0, 0, -self.position[2] / 2],
                rgba=[0.3, 0.3, 0.3, 1],
                group=cg.OBJECT_GROUP,
            )
            stand.contype, stand.conaffinity = cg.OBJECT_MASKS
        else:
            # Carried: a child of the frame's link, level with the world at build time.
            link = context.attachment(self.frame)[0]
            link_pose = context.pose(link)
            top_world, _ = self.top_pose(context)
            pos = link_pose.rotation.T @ (top_world - link_pose.position)
            body = spec.body(link).add_body(name=self.name, pos=list(pos), quat=list(_quat(link_pose.rotation.T)))
        plate = body.add_geom(
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=list(half),
            pos=[0, 0, -half[2]],
            mass=self.mass,
            rgba=list(self.rgba),
            group=cg.OBJECT_GROUP,
        )
        plate.contype, plate.conaffinity = cg.OBJECT_MASKS
        for sign in (-1, 1):  # rims keep the bottle on
            rim = body.add_geom(
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=[half[0], 0.005, 0.015],
                pos=[0, sign * (half[1] - 0.005), 0.015],
                mass=0.02,
                rgba=list(self.rgba),
                group=cg.OBJECT_GROUP,
            )
            rim.contype, rim.conaffinity = cg.OBJECT_MASKS
        _inertia_from_geoms(body)
        _frame_site(body, self.name)


@dataclass(frozen=True)
class Bottle:
    """A free bottle standing on a tray.

    Attributes:
        name: also its frame (centre of its base, z along its axis).
        tray: the :class:`Tray` it stands on.
        offset: (2,) m, position on the tray's top surface.
        radius, height: m; mass: kg.
    """

    name: str
    tray: Tray
    offset: tuple[float, float] = (0.0, 0.0)
    radius: float = 0.035
    height: float = 0.22
    mass: float = 0.5
    rgba: tuple[float, float, float, float] = (0.15, 0.55, 0.3, 0.9)

    def __post_init__(self):
        object.__setattr__(self, "offset", _vector(self.offset, f"{self.name}.offset", 2))
        for attribute in ("radius", "height", "mass"):
            check_positive(getattr(self, attribute), f"{self.name}.{attribute}")

    def cache_key(self) -> dict[str, Any]:
        key = asdict(self)
        key["tray"] = self.tray.cache_key()
        return key

    def add_to(self, spec: mujoco.MjSpec, context: SceneContext) -> None:
        top, rotation = self.tray.top_pose(context)
        position = top + rotation @ np.array([*self.offset, 0.0])
        body = spec.worldbody.add_body(name=self.name, pos=list(position + [0, 0, 1e-4]))
        body.add_freejoint(name=f"{self.name}_free_joint")
        body_height = 0.72 * self.height
        main = body.add_geom(
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[self.radius, body_height / 2, 0],
            pos=[0, 0, body_height / 2],
            mass=0.9 * self.mass,
            rgba=list(self.rgba),
            group=cg.OBJECT_GROUP,
        )
        neck_height = self.height - body_height
        neck = body.add_geom(
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[0.35 * self.radius, neck_height / 2, 0],
            pos=[0, 0, body_height + neck_height / 2],
            mass=0.1 * self.mass,
            rgba=list(self.rgba),
            group=cg.OBJECT_GROUP,
        )
        for geom in (main, neck):
            geom.contype, geom.conaffinity = cg.OBJECT_MASKS
            geom.condim = 4  # torsional friction: the bottle does not spin on the tray
        _inertia_from_geoms(body)
        _frame_site(body, self.name)


@dataclass(frozen=True)
class Broom:
    """A broom on a passive ball joint in one hand, held by the other.

    At build time (the robot's home) the handle runs from the ``grip`` frame through the
    ``held_by`` frame and on for ``length`` m in total. The ball joint sits at the grip; the
    other hand holds the handle through a ``connect`` equality (a ball-and-socket constraint
    between a site on the handle and the hand's frame), which closes the kinematic chain.
    Broom geoms touch the floor and free objects but not the robot.

    Attributes:
        name: also the broom's frame (at the grip, z along the handle towards the head).
        grip, held_by: robot frames (e.g. ``"left_hand"``, ``"right_hand"``).
        length: handle length, m; head: (3,) full extents of the head, m; mass: kg.
        collides: whether the broom touches the floor and objects (False: a visual broom
            whose head may brush through the floor without friction, for skills that sweep
            just above it).
    """

    name: str
    grip: str
    held_by: str
    length: float = 1.2
    head: tuple[float, float, float] = (0.3, 0.07, 0.05)
    handle_radius: float = 0.013
    mass: float = 0.8
    collides: bool = True

    def __post_init__(self):
        object.__setattr__(self, "head", _vector(self.head, f"{self.name}.head", 3))
        if not isinstance(self.collides, bool):
            raise InputError(f"{self.name}.collides", "true or false", repr(self.collides))
        for attribute in ("length", "handle_radius", "mass"):
            check_positive(getattr(self, attribute), f"{self.name}.{attribute}")

    def cache_key(self) -> dict[str, Any]:
        return asdict(self)

    @property
    def tip_site(self) -> str:
        return f"{self.name}_head"

    def add_to(self, spec: mujoco.MjSpec, context: SceneContext) -> None:
        grip, held = context.pose(self.grip), context.pose(self.held_by)
        axis_world = held.position - grip.position
        span = float(np.linalg.norm(axis_world))
        if span < 1e-3:
            raise InputError(f"{self.name}.held_by", f"a frame away from {self.grip!r}", "frames at the same place")
        if span >= self.length:
            raise InputError(f"{self.name}.length", f"more than the {span:.3f} m between the hands", repr(self.length))
        axis_world /= span
        link, _, _ = context.attachment(self.grip)
        link_pose = context.pose(link)
        # Broom frame: z along the handle; x any perpendicular, chosen with the world's z.
        helper = np.array([0.0, 0.0, 1.0]) if abs(axis_world[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
        x_axis = np.cross(helper, axis_world)
        x_axis /= np.linalg.norm(x_axis)
        rotation_world = np.column_stack([x_axis, np.cross(axis_world, x_axis), axis_world])
        rotation = link_pose.rotation.T @ rotation_world
        position = link_pose.rotation.T @ (grip.position - link_pose.position)
        body = spec.body(link).add_body(name=self.name, pos=list(position), quat=list(_quat(rotation)))
        body.add_joint(name=f"{self.name}_ball_joint", type=mujoco.mjtJoint.mjJNT_BALL, damping=[0.05, 0, 0])
        handle_mass = 0.45 * self.mass
        handle = body.add_geom(
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=[0, 0, -0.05, 0, 0, self.length],
            size=[self.handle_radius, 0, 0],
            mass=handle_mass,
            rgba=[0.75, 0.55, 0.3, 1],
            group=cg.OBJECT_GROUP,
        )
        head = body.add_geom(
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=list(np.array(self.head) / 2),
            pos=[0, 0, self.length + self.head[2] / 2],
            mass=self.mass - handle_mass,
            rgba=[0.85, 0.2, 0.15, 1],
            group=cg.OBJECT_GROUP,
        )
        for geom in (handle, head):
            geom.contype, geom.conaffinity = cg.HELD_TOOL_MASKS if self.collides else cg.VISUAL_MASKS
        _inertia_from_geoms(body)
        _frame_site(body, self.name)
        _frame_site(body, self.tip_site, pos=[0, 0, self.length + self.head[2]])
        _frame_site(body, f"{self.name}_held_point", pos=[0, 0, span])
        spec.add_equality(
            name=f"{self.name}_held",
            type=mujoco.mjtEq.mjEQ_CONNECT,
            objtype=mujoco.mjtObj.mjOBJ_SITE,
            name1=f"{self.name}_held_point",
            name2=self.held_by,
        )


_TYPES = {"target": TargetSphere, "floor_area": FloorArea, "tray": Tray, "bottle": Bottle, "broom": Broom}


def scene_from_config(entries: Sequence[Mapping[str, Any]]) -> list[Any]:
    """Scene elements from a scenario's list of mappings (``type`` plus the class's fields).

    A bottle names its tray (``tray: <name>``), declared earlier in the list.

    Raises:
        InputError: unknown type (lists the known ones), unknown or missing field.
    """
    elements: list[Any] = []
    by_name: dict[str, Any] = {}
    for i, entry in enumerate(entries):
        where = f"scene[{i}]"
        if not isinstance(entry, Mapping) or "type" not in entry:
            raise InputError(where, "a mapping with a 'type' key", repr(entry))
        kind = entry["type"]
        if kind not in _TYPES:
            raise InputError(f"{where}.type", f"one of {', '.join(sorted(_TYPES))}", repr(kind))
        fields = {k: v for k, v in entry.items() if k != "type"}
        if kind == "bottle" and "tray" in fields:
            tray = by_name.get(fields["tray"])
            if not isinstance(tray, Tray):
                trays = [n for n, e in by_name.items() if isinstance(e, Tray)]
                raise InputError(
                    f"{where}.tray", f"a tray declared earlier ({', '.join(trays) or 'none'})", repr(fields["tray"])
                )
            fields["tray"] = tray
        cls = _TYPES[kind]
        allowed = [f.name for f in cls.__dataclass_fields__.values()]
        unknown = sorted(set(fields) - set(allowed))
        if unknown:
            raise InputError(f"{where}.{unknown[0]}", f"a field of {kind}: {', '.join(allowed)}", "an unknown key")
        try:
            element = cls(**fields)
        except TypeError as exc:
            raise InputError(where, f"the fields of {kind}: {', '.join(allowed)}", str(exc)) from None
        elements.append(element)
        by_name[element.name] = element
    return elements


__all__ = ["Bottle", "Broom", "FloorArea", "TargetSphere", "Tray", "scene_from_config"]
