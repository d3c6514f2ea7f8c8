"""Configuration-space skills (thesis ch. 5): frames of Table 5.1, the TP-GMM over them and
the per-tick product of their candidate configurations as one joint-space task."""

from .frames import ConfigurationFrame, JointFrame, NullSpaceFrame, PointsFrame, frame_from_description
from .model import Candidates, ConfigurationModel, Demonstration, frame_data, learn
from .skill import ConfigurationSkill

__all__ = [
    "Candidates",
    "ConfigurationFrame",
    "ConfigurationModel",
    "ConfigurationSkill",
    "Demonstration",
    "JointFrame",
    "NullSpaceFrame",
    "PointsFrame",
    "frame_data",
    "frame_from_description",
    "learn",
]
