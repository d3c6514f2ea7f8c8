"""Tasks of the IK QP, one per module: each a term ``1/2 || J v - b ||^2_W`` (see :mod:`.task`)."""

from .com import ComTask
from .frame_pose import FramePoseTask
from .hierarchy import HierarchyTask, damped_pinv, hierarchy_matrix
from .linear import LinearTask
from .orientation import OrientationTask
from .position import PositionTask
from .posture import PostureTask
from .relative_pose import RelativePoseTask
from .selection import SelectionTask
from .task import Task

__all__ = [
    "ComTask",
    "FramePoseTask",
    "HierarchyTask",
    "LinearTask",
    "OrientationTask",
    "PositionTask",
    "PostureTask",
    "RelativePoseTask",
    "SelectionTask",
    "Task",
    "damped_pinv",
    "hierarchy_matrix",
]
