"""Where a robot's URDF lives, and the URDF text each backend reads.

Models of ``example-robot-data`` are installed by its wheel under
``<site-packages>/cmeel.prefix/share/example-robot-data``; their meshes are referenced as
``package://example-robot-data/...``, which we resolve to absolute paths in that folder.
"""

from __future__ import annotations

import functools
import importlib.metadata
import re
import sys
from dataclasses import dataclass
from pathlib import Path

from .definition import RobotDefinition, robots_dir
from .errors import RobotSourceError

# MuJoCo's URDF importer settings: keep fixed links as bodies (every URDF frame then exists
# on both sides), keep visual meshes for pictures, keep absolute mesh paths, and take
# inertias from the URDF only (a massless link must stay massless, as in Pinocchio).
MUJOCO_URDF_COMPILER = (
    '<mujoco><compiler fusestatic="false" discardvisual="false" strippath="false" '
    'inertiafromgeom="false" angle="radian"/></mujoco>'
)


@functools.cache
def share_dir() -> Path:
    """The ``cmeel.prefix/share`` folder of the installed ``example-robot-data`` wheel.

    Raises:
        RobotSourceError: if the wheel is not installed.
    """
    try:
        dist = importlib.metadata.distribution("example-robot-data")
        marker = next(f for f in dist.files or () if str(f).endswith("example-robot-data/package.xml"))
        folder = Path(dist.locate_file(marker)).resolve().parents[1]
        if folder.is_dir():
            return folder
    except (importlib.metadata.PackageNotFoundError, StopIteration):
        pass
    for entry in map(Path, sys.path):  # fallback: a prefix on sys.path (e.g. a conda-style install)
        candidate = entry / "cmeel.prefix" / "share"
        if (candidate / "example-robot-data").is_dir():
            return candidate
    raise RobotSourceError("example-robot-data", "the wheel is not installed (pip install example-robot-data)")


def example_robot_data_version() -> str:
    """Version of the installed example-robot-data wheel ("none" for robots of the project)."""
    try:
        return importlib.metadata.version("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        return "none"


@dataclass(frozen=True)
class RobotSource:
    """The URDF of one robot.

    Attributes:
        path: the URDF file.
        text: its content with every ``package://`` resolved to an absolute path.
        asset_files: absolute paths of the mesh files it references.
    """

    path: Path
    text: str
    asset_files: tuple[Path, ...]

    def mujoco_text(self) -> str:
        """The URDF with MuJoCo's importer settings inserted after ``<robot ...>``."""
        # A <mujoco> block already in the file would compete with ours: drop it first.
        text = re.sub(r"<mujoco>.*?</mujoco>", "", self.text, flags=re.S)
        text, count = re.subn(r"(<robot\b[^>]*>)", lambda m: m.group(1) + MUJOCO_URDF_COMPILER, text, count=1)
        if count != 1:
            raise RobotSourceError(self.path, "no <robot> element")
        return text


def read_source(definition: RobotDefinition) -> RobotSource:
    """Read the URDF named by a definition and resolve its ``package://`` references.

    Raises:
        RobotSourceError: the file or a mesh it references does not exist.
    """
    if definition.source_package == "project":
        path = (robots_dir() / definition.source_path).resolve()
        root = robots_dir()
    else:
        root = share_dir()
        path = root / "example-robot-data" / definition.source_path
    if not path.is_file():
        raise RobotSourceError(path, f"robot {definition.name!r}: source model not found")
    text = path.read_text()
    text = text.replace("package://", str(root) + "/")
    assets = []
    for match in re.finditer(r'filename="([^"]+)"', text):
        file = Path(match.group(1))
        if not file.is_absolute():
            file = (path.parent / file).resolve()
        if file.suffix.lower() in (".stl", ".obj", ".msh", ".dae"):
            if not file.is_file():
                raise RobotSourceError(path, f"mesh {file} does not exist")
            assets.append(file)
    return RobotSource(path=path, text=text, asset_files=tuple(dict.fromkeys(assets)))
