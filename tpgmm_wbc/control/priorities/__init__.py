"""Priority schemes: soft (weighted sum), strict (lexicographic QPs or null-space
projection) and the soft weighting of strict hierarchies (6.6)."""

from .blend import HierarchyBlend
from .context import Objective, QPContext
from .priority import Outcome, Priority
from .soft import SoftPriority
from .strict import StrictPriority, nullspace_solution, orthonormal_rows

__all__ = [
    "HierarchyBlend",
    "Objective",
    "Outcome",
    "Priority",
    "QPContext",
    "SoftPriority",
    "StrictPriority",
    "nullspace_solution",
    "orthonormal_rows",
]
