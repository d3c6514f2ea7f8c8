"""Task priorities learned from demonstrations (thesis ch. 6): candidate strict hierarchies
as task parameters, the demonstrations projected into each, one Gaussian per candidate."""

from .learning import PriorityData, PriorityModel, candidate_matrix, learn, project
from .skill import PrioritySkill

__all__ = ["PriorityData", "PriorityModel", "PrioritySkill", "candidate_matrix", "learn", "project"]
