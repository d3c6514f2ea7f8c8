"""Skills: learned models the control loop evaluates each tick to feed the QP's tasks.

:mod:`.skill` is the bridge (a :class:`Skill` returns :class:`TaskCommand` s, :func:`apply`
pushes one into a task); :mod:`.learned_model` is a TP-GMM file bound to tasks by a stack
file; :mod:`.bimanual` is chapter 4's two-handed skill; :mod:`.stack_entries` reads skills
from stack files."""

from .bimanual.skill import BimanualSkill
from .learned_model import LearnedModel, LearnedOutput
from .skill import Skill, TaskCommand, apply, orientation_covariance

__all__ = ["BimanualSkill", "LearnedModel", "LearnedOutput", "Skill", "TaskCommand", "apply", "orientation_covariance"]
