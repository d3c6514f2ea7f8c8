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
SIDES = ("left", "right")


@dataclass(frozen=True)
class DemonstratedPaths:
    """The demonstrations of a run's skill in its task frame.

    Attributes:
        frame: the frame they are drawn in (``"area"``).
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
    """The demonstrations of ``source``'s skill in its area frame, or None where the run names
    no skill model, its folder lacks the model or the demonstrations, the model has no
    ``area`` frame, or the run records no area.

    Raises:
        FileFormatError: the model or a demonstration file is not of its kind.
    """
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
    paths = {}
    for file in files:
        recording = BimanualRecording.load(file)
        for side in SIDES:
            points = getattr(recording, f"{side}_position")
            paths[f"{file.stem}/{side}"] = to_frame(
                points, recording.object_position, recording.object_orientation, area[0], area[1]
            )
    return DemonstratedPaths(FRAME, model, paths)


__all__ = ["DemonstratedPaths", "FOLDER", "FRAME", "demonstrated_paths", "to_frame"]
