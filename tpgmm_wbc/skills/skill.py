"""The bridge from a learned skill to the QP: one tick's targets, feed-forwards and weights.

A *skill* is a model the control loop evaluates once per tick, at stage 4
(:mod:`tpgmm_wbc.runtime.loop`): it reads the measured state (the controller's kinematics
at the measured joints) and returns, for each task it drives by name, a
:class:`TaskCommand` — a target, a feed-forward velocity, and a covariance whose inverse is
the task's weight (``W = scale * Sigma^-1``, docs/method.md §7, the thesis's use of a
learned precision as a tracking weight). :func:`apply` is the one place where such a
command enters a task.

Conventions of a command (SI units, quaternions ``[w, x, y, z]``):

* ``target``: what the task's ``set_target`` takes — a point (3,) m for position and CoM
  tasks, a unit quaternion (4,) for orientation tasks, joint angles for postures, a tuple of
  arguments for pose tasks; for a :class:`~tpgmm_wbc.control.HierarchyTask` its offset, and
  for a :class:`~tpgmm_wbc.control.LinearTask` its velocity;
* ``feedforward``: the desired task velocity (world axes for frames: m/s, rad/s);
* ``covariance``: in the task's error coordinates and units squared (for a candidate
  hierarchy of ``form="product"``: its Gaussian's covariance in the projected task
  coordinates (6.9), which the task maps itself). **Orientations: the
  covariance of the rotation vector, world axes, rad^2** — a quaternion covariance (4, 4)
  maps there with :func:`orientation_covariance`. :func:`apply` turns it into the axes the
  task's weight acts in (its ``weight_axes``), so skills never need to know them.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..checks import entry_sum
from ..control.tasks import HierarchyTask, LinearTask, OrientationTask, Task
from ..errors import InputError
from ..geometry import quaternion as quat
from ..geometry import quaternion_kernels as qk

if TYPE_CHECKING:
    from ..control.model import ControlModel


@dataclass
class TaskCommand:
    """What a skill asks of one task this tick (see the module docstring for units and axes).

    Attributes:
        target: the task's target (None: keep the current one).
        feedforward: desired task velocity (None: keep the current feed-forward).
        covariance: learned covariance; the weight becomes ``scale * covariance^-1``
            (None: keep the current weight).
        scale: positive importance factor of the learned precision.
    """

    target: object = None
    feedforward: np.ndarray | None = None
    covariance: np.ndarray | None = None
    scale: float = 1.0

    def finite(self) -> bool:
        """Whether every number of the command is finite (the loop holds the robot otherwise)."""
        for value in (self.target, self.feedforward, self.covariance):
            if value is None:
                continue
            for part in value if isinstance(value, tuple) else (value,):
                # A sum is finite iff every entry is (or the sum overflowed: then too large).
                total = entry_sum(part) if isinstance(part, np.ndarray) else np.sum(part)
                if not math.isfinite(total):
                    return False
        return math.isfinite(self.scale)


class Skill(ABC):
    """A model evaluated by the control loop once per tick (stage 4).

    Subclasses set ``name`` and the names of the tasks they drive (``task_names``) and
    implement :meth:`update`. A skill holds its own state (integrators, clocks) explicitly.
    """

    name: str = "skill"
    task_names: tuple[str, ...] = ()

    def start(self, model: ControlModel) -> None:  # noqa: B027 - optional hook
        """Called once when the loop starts, with the kinematics at the measured state."""

    @abstractmethod
    def update(self, time: float, dt: float, model: ControlModel) -> Mapping[str, TaskCommand]:
        """One tick: ``time`` s since the loop started, tick ``dt`` s, ``model`` the
        kinematics at the measured configuration; returns task name -> command."""

    def describe(self, task_name: str | None = None) -> str:
        """Words for a hold reason about one of this skill's tasks (None: the whole skill)."""
        if task_name is None:
            return f"skill {self.name} ({', '.join(self.task_names)})"
        return f"skill {self.name}, task {task_name}"


def orientation_covariance(quaternion: object, covariance: object) -> np.ndarray:
    """The covariance (3, 3) rad^2 of the rotation vector, world axes, of a quaternion
    Gaussian: mean (4,) (any norm) and covariance (4, 4) of its components (a GMR output).
    First order: ``delta = 2 vec(de * conj(e))`` (docs/method.md §1 and §4)."""
    return quat.tangent_covariance(quaternion, covariance, axes="world")


def apply(command: TaskCommand, task: Task) -> None:
    """Push one command into its task: the target, then the weight, then the feed-forward.

    Orientation covariances arrive in world axes (the convention of
    :class:`TaskCommand`); a task whose weight acts in its target's axes
    (``weight_axes="target"``) gets ``R^T Sigma R`` with ``R`` the target's rotation.

    Raises:
        WeightError: a covariance that is not symmetric positive definite (the loop holds).
        InputError: a target or feed-forward of the wrong shape.
    """
    if command.target is not None:
        if isinstance(task, HierarchyTask):
            task.set_offset(command.target)
        elif isinstance(task, LinearTask):
            task.set(velocity=command.target)
        elif isinstance(command.target, tuple):
            task.set_target(*command.target)
        else:
            task.set_target(command.target)
    if command.covariance is not None:
        covariance = command.covariance
        if isinstance(task, OrientationTask) and task.weight_axes != "world":
            if task.target is None:
                raise InputError(f"{task.name}.covariance", "a target first (its axes carry the weight)", "none")
            rotation = qk.to_matrix(task.target[:4])
            covariance = rotation.T @ covariance @ rotation
        task.set_weight_from_covariance(covariance, command.scale)
    if command.feedforward is not None:
        task.set_feedforward(command.feedforward)
