"""Base classes of limits: bounds, inequalities and equalities on the joint velocity ``v``.

Three kinds, all linear in ``v`` (rad/s, canonical coordinates) over one tick ``dt``:

* :class:`BoxLimit`: per-coordinate bounds ``lower <= v <= upper`` (nv,) (joint position
  limits as velocity bounds, velocity limits). The controller intersects all of them;
* :class:`InequalityLimit`: rows ``G v <= h`` (collision avoidance);
* :class:`EqualityLimit`: rows ``A v = b`` (hard tasks, e.g. feet fixed on the floor).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ..model import ControlModel


class Limit(ABC):  # noqa: B024 - a common base for isinstance checks; the kinds below are abstract
    """Anything that restricts the QP's feasible set."""

    name: str = "limit"

    def bind(self, model: ControlModel) -> None:
        """Resolve joints, frames and constant data on a model (called once by the controller)."""
        self._model = model


class BoxLimit(Limit):
    """Bounds ``lower <= v <= upper`` on the canonical velocity (inf where unbounded)."""

    @abstractmethod
    def bounds(self, model: ControlModel, dt: float, lower: np.ndarray, upper: np.ndarray) -> None:
        """Intersect this limit's bounds into ``lower`` and ``upper`` (nv,) in place (rad/s)."""

    def assign_bounds(self, model: ControlModel, dt: float, lower: np.ndarray, upper: np.ndarray) -> None:
        """Write this limit's bounds into ``lower``/``upper`` (``-inf``/``inf`` elsewhere): the
        first box limit of a tick (subclasses may skip the intersection)."""
        lower.fill(-np.inf)
        upper.fill(np.inf)
        self.bounds(model, dt, lower, upper)


class InequalityLimit(Limit):
    """Rows ``G v <= h``."""

    @abstractmethod
    def inequalities(self, model: ControlModel, dt: float) -> tuple[np.ndarray, np.ndarray] | None:
        """``(G (k, nv), h (k,))`` at the model's configuration, or None when inactive."""


class EqualityLimit(Limit):
    """Rows ``A v = b`` that every solution satisfies exactly (hard constraints)."""

    @abstractmethod
    def equalities(self, model: ControlModel, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """``(A (k, nv), b (k,))`` at the model's configuration."""
