"""The robot a run was made with, rebuilt from its metadata, and what the run says of its hands.

A run file's metadata states the ``robot`` and the ``base`` mode (``docs/runs.md``); the
robot is loaded with :func:`tpgmm_wbc.robots.load_robot` (no scene elements: the broom,
the area and the targets are drawn by :mod:`.layers` from the run's own data). The hands a
run recorded are named by its metadata's ``hands`` (``{side: {"frame", "position",
"orientation", "attractor", "covariance"}}``, the sweeping runs write it), else by
:data:`KNOWN_HANDS` for the files written before that entry existed.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..robots import Robot, load_robot
from .source import RunSource


@dataclass(frozen=True)
class Hand:
    """One hand's recorded rows.

    Attributes:
        side: e.g. ``"left"``.
        frame: the robot frame (a definition frame, a MuJoCo site) of its recorded pose.
        position: the key of its measured position (T, 3), m, world.
        attractor: the key of its commanded position (attractor or target) (T, 3), or None.
        covariance: the key of its attractor's position covariance (T, 3, 3), m², or None.
    """

    side: str
    frame: str
    position: str
    attractor: str | None = None
    covariance: str | None = None


def _sides(position: str, attractor: str | None, frames: tuple[str, str] = ("left_tool", "right_tool")) -> dict:
    return {
        side: {"frame": frame, "position": position.format(side), "attractor": attractor and attractor.format(side)}
        for side, frame in zip(("left", "right"), frames)
    }


#: scenario -> its hands, for run files without a ``hands`` entry (``docs/runs.md``).
KNOWN_HANDS: dict[str, dict[str, dict]] = {
    "sweeping": _sides("{}_position", "{}_attractor"),
    "shaking": _sides("{}_position", None),
    "talos_standing": _sides("{}_hand_position", "{}_hand_target"),
    "robustness": _sides("{}_hand_position", "{}_hand_target_position"),
}


def hands_of(source: RunSource) -> tuple[Hand, ...]:
    """The hands of a run whose rows it holds (rows it lacks are dropped: e.g. no covariance)."""
    spec = source.metadata.get("hands") or KNOWN_HANDS.get(str(source.metadata.get("scenario")), {})
    if not isinstance(spec, Mapping):
        raise InputError("metadata['hands']", "a mapping {side: {frame, position, ...}}", type(spec).__name__)
    arrays = source.arrays
    out = []
    for side, entry in spec.items():
        if not isinstance(entry, Mapping) or entry.get("position") not in arrays or not entry.get("frame"):
            continue
        keys = {k: entry.get(k) if entry.get(k) in arrays else None for k in ("attractor", "covariance")}
        out.append(Hand(str(side), str(entry["frame"]), str(entry["position"]), **keys))
    return tuple(out)


#: scenario -> the objects whose pose it records: (name, position key (T, 3) m, orientation key (T, 4) wxyz).
KNOWN_OBJECTS: dict[str, tuple[tuple[str, str, str], ...]] = {
    "shaking": (("bottle", "bottle_position", "bottle_orientation"),),
}


def objects_of(source: RunSource) -> tuple[tuple[str, str, str], ...]:
    """The recorded objects of a run whose rows it holds (:data:`KNOWN_OBJECTS`)."""
    known = KNOWN_OBJECTS.get(str(source.metadata.get("scenario")), ())
    return tuple(o for o in known if o[1] in source.arrays and o[2] in source.arrays)


def robot_of(source: RunSource) -> Robot:
    """Load the run's robot in its base mode (metadata ``robot``, ``base``).

    Raises:
        InputError: the run names no robot (e.g. ``two_frames``: no robot was simulated).
        UnknownRobotError: no such robot (it lists the available ones).
    """
    robot = source.metadata.get("robot")
    if not isinstance(robot, str) or not robot:
        raise InputError(
            f"{source.path}: metadata['robot']",
            "the robot the run was made with",
            f"{robot!r} (scenario {source.metadata.get('scenario')!r} records no robot to replay)",
        )
    base = source.metadata.get("base")
    return load_robot(robot, base=base if isinstance(base, str) else None)


def fixed_targets(metadata: Mapping) -> dict[str, np.ndarray]:
    """The metadata's fixed ``targets`` ``{name: (3,) m, world}`` (the priorities runs'), or ``{}``."""
    targets = metadata.get("targets")
    if not isinstance(targets, Mapping):
        return {}
    out = {}
    for name, value in targets.items():
        point = np.asarray(value, dtype=float) if isinstance(value, list) else None
        if point is not None and point.shape == (3,) and np.isfinite(point).all():
            out[str(name)] = point
    return out


def area_frame(metadata: Mapping) -> tuple[np.ndarray, np.ndarray, tuple[float, float]] | None:
    """The sweep area's frame, ``(position (3,) m, quaternion (4,) wxyz, size (2,) m)`` on the
    floor, from ``metadata['scene']['area']`` or ``metadata['area']`` (center (x, y), yaw rad)."""
    scene = metadata.get("scene") if isinstance(metadata.get("scene"), Mapping) else {}
    area = scene.get("area") or metadata.get("area")
    if not isinstance(area, Mapping) or "center" not in area or "yaw" not in area:
        return None
    x, y = (float(v) for v in area["center"])
    yaw = float(area["yaw"])
    size = tuple(float(v) for v in area.get("size", (0.45, 0.9)))
    return np.array([x, y, 0.0]), np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]), size


__all__ = ["KNOWN_HANDS", "KNOWN_OBJECTS", "Hand", "area_frame", "fixed_targets", "hands_of", "objects_of", "robot_of"]
