"""A TP-GMM file as a skill: each tick, the GMR of some output dimensions feeds a task.

A stack file gives a task a *learned* weight ``{model: file.npz, output: name, scale: s}``
(:mod:`tpgmm_wbc.skills.stack_entries`); every task that names the same file shares one
:class:`LearnedModel`, reproduced once per tick (product of the frames and GMR at the
current input, (3.56) and (3.41–3.46), :class:`tpgmm_wbc.learning.online.OnlineTPGMR`).
Each :class:`LearnedOutput` turns the output's Gaussian into a
:class:`~tpgmm_wbc.skills.skill.TaskCommand`: the mean is the target, ``scale * Sigma^-1``
the weight; a quaternion output's covariance is mapped to the rotation vector in world
axes (:func:`tpgmm_wbc.skills.skill.orientation_covariance`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..control.tasks import OrientationTask, Task
from ..learning.online import OnlineTPGMR
from ..learning.task_parameters import TaskParameters
from ..learning.tpgmm import TPGMM
from .skill import Skill, TaskCommand, orientation_covariance

if TYPE_CHECKING:
    from ..control.model import ControlModel


@dataclass
class LearnedOutput:
    """One task fed by a model output each tick: target <- mean, weight <- scale Sigma^-1.

    Attributes:
        task: the task (a hierarchy task takes the mean as its offset and the inverse
            covariance as its precision Gamma).
        output: the output's name (or its dimensions, written out).
        dims: (k,) global dimensions of the output.
        scale: importance factor (> 0) multiplying the learned precision.
        key: where the weight was given in the file.
    """

    task: Task
    output: str
    dims: np.ndarray
    scale: float
    key: str = ""


class LearnedModel(Skill):
    """A TP-GMM of a stack file, reproduced once per tick for every task that uses it.

    The file's metadata may name output blocks, ``{"outputs": {"left_hand": [1, 2, 3]},
    "inputs": [0]}`` (global dimensions of the model's data); without ``inputs`` the input
    is dimension 0 (time, s, since the loop started). Task parameters default to identity
    frames (``A = I, b = 0``: the model's local coordinates are the world's); a loop's update
    callback sets the current ones with :meth:`set_frames` (an object's pose, ...).

    Args:
        path: the model file (``.npz`` of kind ``tpgmm``).
        model: the loaded model.
        inputs: input dimensions.
        outputs: named output blocks (global dimensions).

    Attributes:
        bindings: the :class:`LearnedOutput` s this model feeds.
        time_input: whether the input is the loop's time each tick (default: a single input
            dimension); :meth:`set_input` overrides it for the next evaluation.
        mean: (D,) mean of the last evaluation over all global dimensions (inputs NaN).
        covariance: (D, D) likewise.
    """

    def __init__(self, path: Path, model: TPGMM, inputs: Sequence[int], outputs: Mapping[str, Sequence[int]]):
        self.path = path
        self.name = path.name
        self.model = model
        self.inputs = np.asarray(inputs, dtype=int)
        self.outputs = {name: np.asarray(dims, dtype=int) for name, dims in outputs.items()}
        self.regressor = OnlineTPGMR(model, in_dims=self.inputs)
        self.dim = self.regressor.dim
        p = model.n_frames
        self.A_pinv = np.repeat(np.eye(self.dim)[None], p, axis=0)
        self.b = np.zeros((p, self.dim))
        self.input = np.zeros(self.inputs.size)
        self.time_input = self.inputs.size == 1
        self.bindings: list[LearnedOutput] = []
        self.mean = np.full(self.dim, np.nan)
        self.covariance = np.full((self.dim, self.dim), np.nan)
        self._out = self.regressor.out_idx
        self._input_given = False

    @property
    def n_frames(self) -> int:
        return self.model.n_frames

    @property
    def task_names(self) -> tuple[str, ...]:
        return tuple(binding.task.name for binding in self.bindings)

    def bind(self, task: Task, output: str, dims: np.ndarray, scale: float = 1.0, key: str = "") -> LearnedOutput:
        """Feed ``task`` from the output dimensions ``dims`` (checked by the stack reader)."""
        binding = LearnedOutput(task, output, np.asarray(dims, dtype=int), float(scale), key)
        self.bindings.append(binding)
        return binding

    def set_frames(
        self, frames: Sequence[TaskParameters] | None = None, A_pinv: object | None = None, b: object | None = None
    ) -> None:
        """Current task parameters: a list of :class:`TaskParameters` (one per frame), or
        their arrays ``A_pinv (P, d, D)`` and ``b (P, D)`` (cheaper in a tick)."""
        if frames is not None:
            A_pinv = np.stack([f.A_pinv for f in frames])
            b = np.stack([f.b for f in frames])
        if A_pinv is not None:
            self.A_pinv = np.asarray(A_pinv, dtype=float)
        if b is not None:
            self.b = np.asarray(b, dtype=float)

    def set_input(self, value: object) -> None:
        """The regression input ``(|I|,)`` for the next evaluation (instead of the loop's time)."""
        self.input = np.asarray(value, dtype=float).reshape(-1)
        self._input_given = True

    def evaluate(self) -> None:
        """Product of the frames and GMR at the current input; fills ``mean``/``covariance``.

        Raises what :meth:`OnlineTPGMR.step` raises (non-finite or mis-shaped frames); the
        loop turns that, and a non-finite output, into a hold with a reason.
        """
        mean, covariance = self.regressor.step(self.A_pinv, self.b, self.input)
        out = self._out
        self.mean[out] = mean
        self.covariance[np.ix_(out, out)] = covariance

    def output(self, dims: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Mean (k,) and covariance (k, k) of some output dimensions at the last evaluation."""
        return self.mean[dims], self.covariance[np.ix_(dims, dims)]

    def command(self, binding: LearnedOutput) -> TaskCommand:
        """One binding's command from the last evaluation."""
        mean, covariance = self.output(binding.dims)
        if isinstance(binding.task, OrientationTask):
            # a quaternion output (4,): the normalised mean, the rotation vector's covariance
            return TaskCommand(
                mean / np.linalg.norm(mean), None, orientation_covariance(mean, covariance), binding.scale
            )
        return TaskCommand(mean, None, covariance, binding.scale)

    def update(self, time: float, dt: float, model: ControlModel) -> dict[str, TaskCommand]:
        """Evaluate at the loop's time (or the input given by :meth:`set_input`)."""
        if self.time_input and not self._input_given:
            self.input = np.array([time])
        self._input_given = False
        self.evaluate()
        return {binding.task.name: self.command(binding) for binding in self.bindings}

    def describe(self, task_name: str | None = None) -> str:
        if task_name is None:
            served = ", ".join(f"output {b.output} of task {b.task.name}" for b in self.bindings)
            return f"model {self.name} ({served})"
        labels = [b.output for b in self.bindings if b.task.name == task_name]
        return f"model {self.name}, output {', '.join(labels)} of task {task_name}"
