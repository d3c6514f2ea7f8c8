"""Robots: definitions, loading into Pinocchio and MuJoCo, and kinematics in agreement.

>>> from tpgmm_wbc.robots import load_robot
>>> robot = load_robot("talos", base="floating")
>>> kin = robot.kinematics("pinocchio")      # or "mujoco": same interface, same numbers
>>> kin.update(robot.home)
>>> kin.frame_pose("left_hand").position      # (3,), world frame, m
"""

from .definition import RobotDefinition, available_robots, load_definition, robots_dir
from .errors import ModelCacheError, RobotDefinitionError, RobotSourceError, UnknownFrameError, UnknownRobotError
from .joint_map import JointMap
from .kinematics import FramePose, JointLimits, Kinematics, MujocoKinematics, PinocchioKinematics
from .loading import SceneContext, SceneElement, load_robot
from .model_cache import ModelCache, cache_dir
from .robot import Robot

__all__ = [
    "FramePose",
    "JointLimits",
    "JointMap",
    "Kinematics",
    "ModelCache",
    "ModelCacheError",
    "MujocoKinematics",
    "PinocchioKinematics",
    "Robot",
    "RobotDefinition",
    "RobotDefinitionError",
    "RobotSourceError",
    "SceneContext",
    "SceneElement",
    "UnknownFrameError",
    "UnknownRobotError",
    "available_robots",
    "cache_dir",
    "load_definition",
    "load_robot",
    "robots_dir",
]
