"""Robot definitions: the YAML files in ``robots/``, parsed and validated.

A definition says where the robot's model comes from (a URDF in the installed
``example-robot-data`` wheel, or a file shipped in ``robots/``), how its base is mounted,
its named joint groups, its hand/foot/tool frames (a link plus an optional offset), its home
posture and its joint-level actuator gains. See ``docs/robots.md`` for the keys.

Checks here are the ones that need only the file; names of joints and links are checked
against the model when it is loaded (:mod:`tpgmm_wbc.robots.loading`).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..resources import robots_dir
from .errors import RobotDefinitionError, UnknownRobotError

BASE_MODES = ("fixed", "floating")
FRAME_ROLES = ("hand", "foot", "tool", "other")
SOURCE_PACKAGES = ("example-robot-data", "project")
#: Highest joint natural frequency, Hz: the explicit 1 kHz torque loop stays well inside its
#: stability bound (omega dt = 0.31 at 50 Hz).
MAX_FREQUENCY = 50.0
GAIN_KEYS = ("frequency", "damping_ratio", "armature", "damping", "frictionloss")
TOP_KEYS = ("name", "description", "source", "base", "joint_groups", "frames", "home", "actuators", "view")


def available_robots(directory: Path | None = None) -> list[str]:
    """Names of the robots defined in ``directory`` (default :func:`robots_dir`), sorted."""
    folder = directory or robots_dir()
    return sorted(p.stem for p in folder.glob("*.yaml"))


@dataclass(frozen=True)
class FrameDefinition:
    """A named frame rigidly attached to a link.

    Attributes:
        name: frame name (e.g. ``"left_hand"``).
        link: URDF link it is attached to.
        role: ``"hand"``, ``"foot"``, ``"tool"`` or ``"other"``.
        position: (3,) offset of the frame origin in the link frame, metres.
        rotation: (3, 3) orientation of the frame in the link frame (from ``rpy``, radians,
            URDF convention: R = Rz(yaw) Ry(pitch) Rx(roll)).
    """

    name: str
    link: str
    role: str
    position: np.ndarray
    rotation: np.ndarray

    def as_dict(self) -> dict[str, Any]:
        return {
            "link": self.link,
            "role": self.role,
            "position": self.position.tolist(),
            "rotation": self.rotation.round(15).tolist(),
        }


@dataclass(frozen=True)
class JointGains:
    """Joint-level impedance of one joint, and its passive properties.

    The joint controller (:class:`tpgmm_wbc.simulation.JointController`) commands the
    acceleration ``qdd* + 2 zeta omega (v* - v) + omega^2 (q* - q)`` through the model's own
    inertia, so each joint's error behaves like a mass–spring–damper of natural frequency
    ``frequency`` and damping ratio ``damping_ratio`` whatever the link's inertia
    (``docs/robots.md``, "Joint layer").

    Attributes:
        frequency: natural frequency of the joint's tracking error, Hz; > 0.
        damping_ratio: of that error, dimensionless (1: critically damped, the default); >= 0.
        armature: reflected rotor inertia added to the joint, kg m^2; >= 0.
        damping: passive viscous damping, N m s/rad; >= 0.
        frictionloss: passive dry friction, N m; >= 0.
    """

    frequency: float
    damping_ratio: float = 1.0
    armature: float = 0.0
    damping: float = 0.0
    frictionloss: float = 0.0

    @property
    def stiffness(self) -> float:
        """``omega^2`` (1/s^2): acceleration per radian of error."""
        return (2.0 * np.pi * self.frequency) ** 2

    @property
    def damping_gain(self) -> float:
        """``2 zeta omega`` (1/s): acceleration per rad/s of velocity error."""
        return 2.0 * self.damping_ratio * 2.0 * np.pi * self.frequency


@dataclass(frozen=True)
class ViewDefinition:
    """A camera looking at the robot: target point (m, world), distance (m), angles (deg)."""

    lookat: tuple[float, float, float] = (0.0, 0.0, 0.8)
    distance: float = 3.0
    azimuth: float = 150.0
    elevation: float = -15.0


@dataclass(frozen=True)
class RobotDefinition:
    """A parsed robot definition file.

    Attributes:
        name: robot name (the file's stem).
        path: the definition file.
        description: one line for humans.
        source_package: ``"example-robot-data"`` or ``"project"`` (a file next to the definition).
        source_path: path of the URDF inside the package (or relative to ``robots/``).
        base_link: the URDF root link.
        base_mode: default mounting, ``"fixed"`` or ``"floating"``.
        base_modes: the modes this robot may be loaded in.
        base_position: (3,) world position of the base in fixed mode when the robot has no
            feet; humanoids are placed so that their feet are ``fixed_clearance`` above the floor.
        fixed_clearance: gap between soles and floor in fixed mode, metres.
        joint_groups: group name -> joint names, in the order given.
        frames: frame name -> :class:`FrameDefinition`.
        home: joint name -> angle (rad); unlisted joints are 0.
        default_gains: gains of joints in no listed group.
        group_gains: group name -> gains overriding the default for the group's joints.
        view: camera for pictures of this robot.
    """

    name: str
    path: Path
    description: str
    source_package: str
    source_path: str
    base_link: str
    base_mode: str
    base_modes: tuple[str, ...]
    base_position: np.ndarray
    fixed_clearance: float
    joint_groups: dict[str, tuple[str, ...]]
    frames: dict[str, FrameDefinition]
    home: dict[str, float]
    default_gains: JointGains
    group_gains: dict[str, JointGains]
    view: ViewDefinition = field(default_factory=ViewDefinition)

    def frames_with_role(self, role: str) -> list[str]:
        """Names of the frames of one role (``"hand"``, ``"foot"``, ``"tool"``), in file order."""
        return [name for name, frame in self.frames.items() if frame.role == role]

    def gains_of(self, joint: str) -> JointGains:
        """Gains of one joint: those of the last listed group containing it, else the default."""
        gains = self.default_gains
        for group, joints in self.joint_groups.items():
            if joint in joints and group in self.group_gains:
                gains = self.group_gains[group]
        return gains

    def as_dict(self) -> dict[str, Any]:
        """A plain, deterministic dictionary of everything that shapes the models (for cache keys)."""
        return {
            "name": self.name,
            "source": [self.source_package, self.source_path],
            "base": [
                self.base_link,
                self.base_mode,
                list(self.base_modes),
                self.base_position.tolist(),
                self.fixed_clearance,
            ],
            "joint_groups": {k: list(v) for k, v in self.joint_groups.items()},
            "frames": {k: v.as_dict() for k, v in self.frames.items()},
            "home": dict(sorted(self.home.items())),
            "default_gains": self.default_gains.__dict__,
            "group_gains": {k: v.__dict__ for k, v in sorted(self.group_gains.items())},
        }


def rpy_to_matrix(rpy: np.ndarray) -> np.ndarray:
    """URDF roll-pitch-yaw (rad) to a rotation matrix, R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def load_definition(robot: str | os.PathLike) -> RobotDefinition:
    """Read and validate a robot definition, by name (from :func:`robots_dir`) or by path.

    Raises:
        UnknownRobotError: no definition of that name; lists the existing ones.
        RobotDefinitionError: the file is not valid YAML or a key is missing or mistyped.
    """
    candidate = Path(robot)
    if candidate.suffix in (".yaml", ".yml") and candidate.exists():
        path = candidate
    else:
        path = robots_dir() / f"{robot}.yaml"
        if not path.exists():
            raise UnknownRobotError(str(robot), available_robots())
    try:
        raw = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise RobotDefinitionError(path, "(file)", f"not valid YAML ({exc})") from None
    return parse_definition(raw, path)


class _Reader:
    """Typed access to the raw YAML with errors that name the file and the key."""

    def __init__(self, path: Path):
        self.path = path

    def fail(self, key: str, problem: str) -> RobotDefinitionError:
        return RobotDefinitionError(self.path, key, problem)

    def mapping(self, value: Any, key: str) -> Mapping[str, Any]:
        if not isinstance(value, Mapping):
            raise self.fail(key, f"expected a mapping, got {type(value).__name__}")
        return value

    def text(self, value: Any, key: str) -> str:
        if not isinstance(value, str) or not value:
            raise self.fail(key, f"expected a non-empty string, got {value!r}")
        return value

    def number(self, value: Any, key: str, minimum: float | None = None, strict: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
            raise self.fail(key, f"expected a finite number, got {value!r}")
        if minimum is not None and (value < minimum or (strict and value == minimum)):
            relation = ">" if strict else ">="
            raise self.fail(key, f"expected a number {relation} {minimum}, got {value!r}")
        return float(value)

    def vector(self, value: Any, key: str, size: int) -> np.ndarray:
        if not isinstance(value, (list, tuple)) or len(value) != size:
            raise self.fail(key, f"expected a list of {size} numbers, got {value!r}")
        return np.array([self.number(v, f"{key}[{i}]") for i, v in enumerate(value)])

    def only_keys(self, value: Mapping[str, Any], key: str, allowed: tuple[str, ...]) -> None:
        unknown = sorted(set(value) - set(allowed))
        if unknown:
            raise self.fail(
                f"{key}.{unknown[0]}" if key else unknown[0], f"unknown key; allowed keys are {', '.join(allowed)}"
            )

    def required(self, value: Mapping[str, Any], key: str, name: str) -> Any:
        if name not in value:
            raise self.fail(f"{key}.{name}" if key else name, "missing required key")
        return value[name]


def _gains(reader: _Reader, raw: Any, key: str, base: JointGains | None) -> JointGains:
    table = reader.mapping(raw, key)
    reader.only_keys(table, key, GAIN_KEYS)
    values = dict(base.__dict__) if base else {}
    for name in GAIN_KEYS:
        if name in table:
            values[name] = reader.number(table[name], f"{key}.{name}", 0.0, strict=(name == "frequency"))
            if name == "frequency" and values[name] > MAX_FREQUENCY:
                raise reader.fail(f"{key}.{name}", f"expected a frequency <= {MAX_FREQUENCY} Hz, got {values[name]!r}")
        elif base is None and name == "frequency":
            raise reader.fail(f"{key}.{name}", "missing required key")
    return JointGains(**values)


def parse_definition(raw: Any, path: Path) -> RobotDefinition:
    """Validate the raw YAML content of a definition file; see :func:`load_definition`."""
    reader = _Reader(path)
    top = reader.mapping(raw, "(file)")
    reader.only_keys(top, "", TOP_KEYS)

    name = reader.text(reader.required(top, "", "name"), "name")
    if name != path.stem:
        raise reader.fail("name", f"must equal the file name {path.stem!r}, got {name!r}")

    source = reader.mapping(reader.required(top, "", "source"), "source")
    reader.only_keys(source, "source", ("package", "path"))
    package = reader.text(reader.required(source, "source", "package"), "source.package")
    if package not in SOURCE_PACKAGES:
        raise reader.fail("source.package", f"expected one of {', '.join(SOURCE_PACKAGES)}, got {package!r}")
    source_path = reader.text(reader.required(source, "source", "path"), "source.path")

    base = reader.mapping(reader.required(top, "", "base"), "base")
    reader.only_keys(base, "base", ("link", "mode", "modes", "position", "fixed_clearance"))
    base_link = reader.text(reader.required(base, "base", "link"), "base.link")
    modes_raw = base.get("modes", list(BASE_MODES))
    if not isinstance(modes_raw, list) or not modes_raw or any(m not in BASE_MODES for m in modes_raw):
        raise reader.fail("base.modes", f"expected a non-empty list of {', '.join(BASE_MODES)}, got {modes_raw!r}")
    mode = reader.text(reader.required(base, "base", "mode"), "base.mode")
    if mode not in modes_raw:
        raise reader.fail("base.mode", f"expected one of {', '.join(modes_raw)}, got {mode!r}")
    position = reader.vector(base.get("position", [0.0, 0.0, 0.0]), "base.position", 3)
    clearance = reader.number(base.get("fixed_clearance", 0.0), "base.fixed_clearance", 0.0)

    groups_raw = reader.mapping(reader.required(top, "", "joint_groups"), "joint_groups")
    groups: dict[str, tuple[str, ...]] = {}
    for group, joints in groups_raw.items():
        key = f"joint_groups.{group}"
        if not isinstance(joints, list) or not joints:
            raise reader.fail(key, f"expected a non-empty list of joint names, got {joints!r}")
        groups[str(group)] = tuple(reader.text(j, f"{key}[{i}]") for i, j in enumerate(joints))

    frames_raw = reader.mapping(reader.required(top, "", "frames"), "frames")
    frames: dict[str, FrameDefinition] = {}
    for frame_name, spec in frames_raw.items():
        key = f"frames.{frame_name}"
        spec = reader.mapping(spec, key)
        reader.only_keys(spec, key, ("link", "role", "position", "rpy"))
        role = reader.text(spec.get("role", "other"), f"{key}.role")
        if role not in FRAME_ROLES:
            raise reader.fail(f"{key}.role", f"expected one of {', '.join(FRAME_ROLES)}, got {role!r}")
        frames[str(frame_name)] = FrameDefinition(
            name=str(frame_name),
            link=reader.text(reader.required(spec, key, "link"), f"{key}.link"),
            role=role,
            position=reader.vector(spec.get("position", [0.0, 0.0, 0.0]), f"{key}.position", 3),
            rotation=rpy_to_matrix(reader.vector(spec.get("rpy", [0.0, 0.0, 0.0]), f"{key}.rpy", 3)),
        )

    home_raw = reader.mapping(top.get("home", {}) or {}, "home")
    home = {str(j): reader.number(v, f"home.{j}") for j, v in home_raw.items()}

    actuators = reader.mapping(reader.required(top, "", "actuators"), "actuators")
    reader.only_keys(actuators, "actuators", ("default", "groups"))
    default = _gains(reader, reader.required(actuators, "actuators", "default"), "actuators.default", None)
    group_gains: dict[str, JointGains] = {}
    for group, table in reader.mapping(actuators.get("groups", {}) or {}, "actuators.groups").items():
        if group not in groups:
            raise reader.fail(
                f"actuators.groups.{group}", f"not a joint group; groups are {', '.join(groups) or '(none)'}"
            )
        group_gains[str(group)] = _gains(reader, table, f"actuators.groups.{group}", default)

    view_raw = reader.mapping(top.get("view", {}) or {}, "view")
    reader.only_keys(view_raw, "view", ("lookat", "distance", "azimuth", "elevation"))
    defaults = ViewDefinition()
    view = ViewDefinition(
        lookat=tuple(reader.vector(view_raw.get("lookat", list(defaults.lookat)), "view.lookat", 3)),
        distance=reader.number(view_raw.get("distance", defaults.distance), "view.distance", 0.0, strict=True),
        azimuth=reader.number(view_raw.get("azimuth", defaults.azimuth), "view.azimuth"),
        elevation=reader.number(view_raw.get("elevation", defaults.elevation), "view.elevation"),
    )

    return RobotDefinition(
        name=name,
        path=path,
        description=str(top.get("description", "")),
        source_package=package,
        source_path=source_path,
        base_link=base_link,
        base_mode=mode,
        base_modes=tuple(modes_raw),
        base_position=position,
        fixed_clearance=clearance,
        joint_groups=groups,
        frames=frames,
        home=home,
        default_gains=default,
        group_gains=group_gains,
        view=view,
    )
