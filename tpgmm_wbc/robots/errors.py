"""Typed errors of robot definitions and loading.

Each error lists what does exist, so a typo in a robot, frame or joint name is fixed
from the message alone.
"""

from __future__ import annotations

from collections.abc import Iterable

from ..errors import FileFormatError, InputError


def _listing(available: Iterable[str]) -> str:
    names = sorted(set(available))
    return ", ".join(names) if names else "(none)"


class RobotDefinitionError(FileFormatError):
    """A robot definition file is malformed: a missing or mistyped key, an unknown joint.

    Args:
        path: the definition file.
        key: dotted path of the offending key inside the file (e.g. ``"frames.left_hand.link"``).
        problem: what is wrong, in words.
    """

    def __init__(self, path: object, key: str, problem: str):
        self.key = key
        super().__init__(path, f"{key}: {problem}")


class UnknownRobotError(InputError):
    """No robot definition of that name exists; the message lists the available ones."""

    def __init__(self, name: str, available: Iterable[str]):
        self.available = sorted(set(available))
        super().__init__("robot", f"one of {_listing(self.available)}", repr(name))


class UnknownFrameError(InputError):
    """A frame (or link) name is not part of the robot; the message lists the existing ones."""

    def __init__(self, name: str, available: Iterable[str], kind: str = "frame"):
        self.available = sorted(set(available))
        super().__init__(kind, f"one of {_listing(self.available)}", repr(name))


class RobotSourceError(FileFormatError):
    """A robot's source model (URDF) cannot be found or read."""


class ModelCacheError(FileFormatError):
    """A cached compiled model is truncated, foreign or does not match its checksum."""
