"""Task-stack files (``tasks/*.yaml``): the format (:mod:`.schema`) and the builder of the
QP's objects (:mod:`.builder`). Learned weights and skills in a file are read by
:func:`tpgmm_wbc.runtime.load_stack`, which extends this builder; see ``docs/task_stacks.md``."""

from .builder import (
    StackBuilder,
    StackExtensions,
    TaskStack,
    available_stacks,
    build_controller,
    build_stack,
    read_stack,
)
from .schema import Node, StackFileError

__all__ = [
    "Node",
    "StackBuilder",
    "StackExtensions",
    "StackFileError",
    "TaskStack",
    "available_stacks",
    "build_controller",
    "build_stack",
    "read_stack",
]
