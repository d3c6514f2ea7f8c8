"""Soft weighting of strict hierarchies (6.5-6.8): candidate hierarchies as weighted terms
of one QP (see :mod:`tpgmm_wbc.control.tasks.hierarchy`)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import TaskDefinitionError
from ..tasks import HierarchyTask, Task
from .soft import SoftPriority


class HierarchyBlend(SoftPriority):
    """``min_v sum_j || A_j^T v - mu_j ||^2_Gamma_j (+ other tasks) + lambda ||v||^2`` s.t.
    the limits: without active limits exactly (6.6) with damping lambda.

    Args:
        candidates: the candidate hierarchies (:class:`HierarchyTask`), each with its precision.
        tasks: further soft tasks (e.g. a posture regulariser).
    """

    def __init__(self, candidates: Sequence[HierarchyTask], tasks: Sequence[Task] = ()):
        candidates = list(candidates)
        if not candidates or not all(isinstance(c, HierarchyTask) for c in candidates):
            raise TaskDefinitionError("candidates", "a non-empty sequence of HierarchyTask", repr(candidates))
        self.candidates = candidates
        super().__init__(candidates + list(tasks))

    @classmethod
    def from_orders(
        cls, tasks: Sequence[Task], orders: Sequence[Sequence[int]], weights: Sequence[float]
    ) -> HierarchyBlend:
        """Candidates ordering ``tasks`` as given by ``orders`` (index lists), with precisions
        ``Gamma_j = w_j I`` (thesis §6.3.4)."""
        if len(orders) != len(weights):
            raise TaskDefinitionError("weights", f"{len(orders)} weights (one per order)", f"{len(weights)}")
        candidates = [
            HierarchyTask(
                [tasks[i] for i in order], precision=w, name="hierarchy:" + ">".join(tasks[i].name for i in order)
            )
            for order, w in zip(orders, weights)
        ]
        return cls(candidates)

    def set_weights(self, weights: Sequence[float]) -> None:
        """Set every candidate's precision to ``w_j I``."""
        if len(weights) != len(self.candidates):
            raise TaskDefinitionError("weights", f"{len(self.candidates)} weights", f"{len(weights)}")
        for candidate, w in zip(self.candidates, weights):
            candidate.set_precision(float(w) * np.ones(candidate.dim))
