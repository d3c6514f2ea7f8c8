"""Limits and constraints of the IK QP on the joint velocity (see :mod:`.limit`)."""

from .collision import CollisionAvoidanceLimit
from .configuration import ConfigurationLimit
from .equality import EqualityConstraint
from .limit import BoxLimit, EqualityLimit, InequalityLimit, Limit
from .velocity import VelocityLimit

__all__ = [
    "BoxLimit",
    "CollisionAvoidanceLimit",
    "ConfigurationLimit",
    "EqualityConstraint",
    "EqualityLimit",
    "InequalityLimit",
    "Limit",
    "VelocityLimit",
]
