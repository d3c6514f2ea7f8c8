"""Whole-body differential IK as a QP: tasks, limits, priorities and solvers.

    >>> from tpgmm_wbc.robots import load_robot
    >>> from tpgmm_wbc.control import Controller, FramePoseTask, PostureTask, ConfigurationLimit
    >>> robot = load_robot("talos", base="fixed")
    >>> hand = FramePoseTask("left_tool", weight=1.0)
    >>> posture = PostureTask(weight=1e-6)
    >>> controller = Controller(robot, [hand, posture], [ConfigurationLimit()], dt=0.002)
    >>> hand.set_target_from_configuration(controller.model); posture.set_target_from_configuration(controller.model)
    >>> result = controller.solve(robot.home)          # result.velocity (nv,) rad/s
    >>> q_next = controller.integrate(robot.home, result.velocity)

See docs/controller.md.
"""

from .controller import Controller
from .errors import LimitDefinitionError, SolverError, TargetNotSetError, TaskDefinitionError, WeightError
from .limits import (
    BoxLimit,
    CollisionAvoidanceLimit,
    ConfigurationLimit,
    EqualityConstraint,
    EqualityLimit,
    InequalityLimit,
    Limit,
    VelocityLimit,
)
from .model import ControlModel
from .priorities import HierarchyBlend, Priority, SoftPriority, StrictPriority, nullspace_solution
from .result import SolveResult, SolveStatus
from .solvers import QPSolution, QPSolver, available_solvers, make_solver
from .tasks import (
    ComTask,
    FramePoseTask,
    HierarchyTask,
    LinearTask,
    OrientationTask,
    PositionTask,
    PostureTask,
    RelativePoseTask,
    SelectionTask,
    Task,
    damped_pinv,
    hierarchy_matrix,
)
from .weights import precision_factor, weight_factor, weight_matrix

__all__ = [
    "BoxLimit",
    "CollisionAvoidanceLimit",
    "ComTask",
    "ConfigurationLimit",
    "ControlModel",
    "Controller",
    "EqualityConstraint",
    "EqualityLimit",
    "FramePoseTask",
    "HierarchyBlend",
    "HierarchyTask",
    "InequalityLimit",
    "Limit",
    "LimitDefinitionError",
    "LinearTask",
    "OrientationTask",
    "PositionTask",
    "PostureTask",
    "Priority",
    "QPSolution",
    "QPSolver",
    "RelativePoseTask",
    "SelectionTask",
    "SoftPriority",
    "SolveResult",
    "SolveStatus",
    "SolverError",
    "StrictPriority",
    "TargetNotSetError",
    "Task",
    "TaskDefinitionError",
    "VelocityLimit",
    "WeightError",
    "available_solvers",
    "damped_pinv",
    "hierarchy_matrix",
    "make_solver",
    "nullspace_solution",
    "precision_factor",
    "weight_factor",
    "weight_matrix",
]
