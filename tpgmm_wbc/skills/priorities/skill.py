"""Learned priorities in the loop (thesis §6.2.2): every tick each candidate hierarchy of
the stack gets its learned Gaussian's covariance — constant for K = 1 (set on the first
tick), by GMR over the skill's time otherwise — and the QP blends the candidates (``form="product"``: the Gaussian
product of their strict solutions; ``form="thesis"``: (6.6) with the precision as
``Gamma_j``), :func:`tpgmm_wbc.skills.apply` routing the covariance."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

from ...errors import InputError
from ..skill import Skill, TaskCommand
from .learning import PriorityModel

if TYPE_CHECKING:
    from ...control.model import ControlModel


class PrioritySkill(Skill):
    """A :class:`PriorityModel` driving the candidate hierarchy tasks ``candidates`` (one per
    order of the model, in its order).

    Args:
        model: the learned priorities.
        candidates: names of the stack's hierarchy tasks, one per candidate of the model.
        delay: s before the skill's clock starts (models with time).
        covariance: ``"full"`` (the learned covariances, the thesis) or ``"per_task"`` (each
            task's own block, :func:`~tpgmm_wbc.skills.priorities.learning.per_task`).
    """

    name = "priorities"

    def __init__(self, model: PriorityModel, candidates: Sequence[str], delay: float = 0.0, covariance: str = "full"):
        if len(candidates) != len(model.orders):
            raise InputError("candidates", f"{len(model.orders)} task names (one per candidate)", repr(candidates))
        model.check_covariance(covariance)
        self.covariance = covariance
        self.model = model
        self.task_names = tuple(candidates)
        self.delay = float(delay)
        self.last: list[tuple[np.ndarray, np.ndarray]] = []

    def update(self, time: float, dt: float, model: ControlModel) -> Mapping[str, TaskCommand]:
        if self.last and not self.model.with_time:
            return {}  # constant covariances (K = 1): set on the first tick, kept by the tasks
        t = max(time - self.delay, 0.0) if self.model.with_time else None
        self.last = self.model.gaussians(t, self.covariance)
        return {name: TaskCommand(covariance=sigma) for name, (_, sigma) in zip(self.task_names, self.last)}
