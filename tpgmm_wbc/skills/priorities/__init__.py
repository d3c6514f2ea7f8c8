"""Task priorities learned from demonstrations (thesis ch. 6): candidate strict hierarchies
as task parameters, the demonstrations projected into each, one Gaussian per candidate."""

from .learning import COVARIANCES, PriorityData, PriorityModel, candidate_matrix, learn, per_task, project
from .skill import PrioritySkill

__all__ = [
    "COVARIANCES",
    "PriorityData",
    "PriorityModel",
    "PrioritySkill",
    "candidate_matrix",
    "learn",
    "per_task",
    "project",
]
