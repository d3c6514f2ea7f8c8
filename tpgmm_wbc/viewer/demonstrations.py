"""The demonstrations of a run's skill, mapped into the run's task frame.

A sweeping run's metadata names its skill model (``skill_model``, e.g. ``model_P2.npz``, in
the scenario's output folder); the model's metadata lists its frames (``"other hand, area"``)
and the folder holds the recorded demonstrations (``demonstrations/demonstration_<i>.npz``,
:class:`~tpgmm_wbc.skills.bimanual.recording.BimanualRecording`), each made for its own area
pose (its ``object_position``, ``object_orientation``). The skill is learned in the area
frame (``docs/method.md``, the task-parameterised model: each frame's local data
``A_j^-1 (x - b_j)``); drawn in the run's area frame ``(b, A)`` (the metadata's
``scene.area``, :func:`.scene.area_frame`), demonstration ``m``'s hand path ``x_m`` (T, 3)
becomes

    x' = A R_m^T (x_m - o_m) + b

(:func:`to_frame`): what the model saw, where this run asked for it. The moving frame (the
other hand) has no one pose per run, so it is not drawn.

A shaking run's skill (``model/<metadata model>.npz``) is learned in configuration space from
the palms' paths in the bottle frame (the bottle's *initial* pose, each demonstration's
``object_position``, ``object_orientation``; thesis (5.15)); the run's bottle frame is its
metadata's ``bottle`` (``position_m``, ``quaternion_wxyz``; older files: the bottle's first
measured pose), and the palms' paths are mapped with the same :func:`to_frame`.

The priorities scenario has no such layer: its demonstrations are strict hierarchies on a
kinematic G1 whose data are the hands' Jacobians and tracking errors (no task frame: the
model holds velocity covariances, not paths), and they are not written to its folder.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..geometry import quaternion as quat

# Through the scenarios (the viewer's layer may not import learning or skills): the archive
# reader of the run files, and the sweeping scenario's own recording class.
from ..scenarios.run_files import read_archive
from ..scenarios.sweeping.teacher import BimanualRecording
from .scene import area_frame
from .source import RunSource

FOLDER = "demonstrations"
FRAME = "area"  # the model frame with one pose per run (the other hand moves)
BOTTLE = "bottle"  # the shaking skill's task frame
SIDES = ("left", "right")


@dataclass(frozen=True)
class DemonstratedPaths:
    """The demonstrations of a run's skill in its task frame.

    Attributes:
        frame: the frame they are drawn in (``"area"``, ``"bottle"``).
        model: the skill model file.
        paths: ``{"demonstration_<i>/<side>": (T, 3) m, world}``, in the files' order.
    """

    frame: str
    model: Path
    paths: dict[str, np.ndarray]


def to_frame(points: np.ndarray, origin, wxyz, target_origin, target_wxyz) -> np.ndarray:
    """Points (T, 3) given in the world, relative to the frame ``(origin (3,), wxyz (4,))``,
    moved with that frame onto ``(target_origin, target_wxyz)``: ``A R^T (x - o) + b``."""
    local = (np.asarray(points, float) - np.asarray(origin, float)) @ quat.to_matrix(np.asarray(wxyz, float))
    return local @ quat.to_matrix(np.asarray(target_wxyz, float)).T + np.asarray(target_origin, float)


def demonstrated_paths(source: RunSource) -> DemonstratedPaths | None:
    """The demonstrations of ``source``'s skill in its task frame (sweeping: the area;
    shaking: the bottle), or None where the run names no skill model, its folder lacks the
    model or the demonstrations, the model has no such frame, or the run records no pose of it.

    Raises:
        FileFormatError: the model or a demonstration file is not of its kind.
    """
    if source.metadata.get("scenario") == "shaking":
        return _shaking(source)
    name = source.metadata.get("skill_model")
    if not isinstance(name, str) or source.folder is None:
        return None
    model = source.folder / name
    files = sorted((source.folder / FOLDER).glob("*.npz"))
    area = area_frame(source.metadata)
    if not model.is_file() or not files or area is None:
        return None
    metadata = read_archive(model, "tpgmm")[1]["metadata"]
    frames = [f.strip() for f in str(metadata.get("frames", "")).split(",")]
    if FRAME not in frames:
        return None
    return DemonstratedPaths(FRAME, model, _mapped(files, area[0], area[1]))


def _mapped(files: list[Path], origin: np.ndarray, wxyz: np.ndarray) -> dict[str, np.ndarray]:
    """Each recording's hand paths, from its object frame onto ``(origin, wxyz)``."""
    paths = {}
    for file in files:
        recording = BimanualRecording.load(file)
        for side in SIDES:
            points = getattr(recording, f"{side}_position")
            paths[f"{file.stem}/{side}"] = to_frame(
                points, recording.object_position, recording.object_orientation, origin, wxyz
            )
    return paths


def bottle_frame(source: RunSource) -> tuple[np.ndarray, np.ndarray] | None:
    """A shaking run's bottle frame ``(position (3,) m, wxyz (4,))``: its metadata's, else the
    bottle's first measured pose, else None."""
    bottle = source.metadata.get("bottle")
    if isinstance(bottle, dict) and "position_m" in bottle and "quaternion_wxyz" in bottle:
        return np.asarray(bottle["position_m"], float), np.asarray(bottle["quaternion_wxyz"], float)
    arrays = source.arrays
    if "bottle_position" in arrays and "bottle_orientation" in arrays and len(arrays["bottle_position"]):
        return np.asarray(arrays["bottle_position"][0], float), np.asarray(arrays["bottle_orientation"][0], float)
    return None


def _shaking(source: RunSource) -> DemonstratedPaths | None:
    name = source.metadata.get("model")
    if not isinstance(name, str) or source.folder is None:
        return None
    model = source.folder / "model" / f"{name}.npz"
    files = sorted((source.folder / FOLDER).glob("*.npz"))
    frame = bottle_frame(source)
    if not model.is_file() or not files or frame is None:
        return None
    return DemonstratedPaths(BOTTLE, model, _mapped(files, *frame))


__all__ = ["BOTTLE", "DemonstratedPaths", "FOLDER", "FRAME", "bottle_frame", "demonstrated_paths", "to_frame"]
