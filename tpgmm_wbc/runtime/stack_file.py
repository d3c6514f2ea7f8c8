"""Loading a task-stack file with everything it names: the QP, learned weights and skills.

:func:`load_stack` is the loader users call: the control room's builder
(:func:`tpgmm_wbc.control.stack.build_stack`) reads the QP part, and the skills room
(:class:`tpgmm_wbc.skills.stack_entries.SkillEntries`) the learned weights and the
``skills`` list; the result's ``skills`` are what :class:`~tpgmm_wbc.runtime.loop.ControlLoop`
evaluates every tick. The format, key by key: ``docs/task_stacks.md``.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..control.stack import TaskStack, build_stack
from ..robots import Robot
from ..skills.stack_entries import SkillEntries


def load_stack(
    source: str | Path | Mapping[str, Any], robot: Robot | None = None, build_controller: bool = True
) -> TaskStack:
    """Read, validate and build a task-stack file.

    Args:
        source: a YAML file, the name of a shipped one (e.g. ``"talos_standing"``,
            :func:`tpgmm_wbc.control.stack.available_stacks`), or the same content as a
            mapping (relative model paths are then relative to the current directory).
        robot: an already loaded robot to use (its name and base must match the file's).
        build_controller: also build the core's controller (False: tasks and limits only).

    Raises:
        StackFileError: anything malformed, naming the file, the key and the expected form.
    """
    return build_stack(source, robot, build_controller, extensions=SkillEntries())
