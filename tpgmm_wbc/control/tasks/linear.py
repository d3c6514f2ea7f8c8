"""General linear task ``A v ~ b`` with a full weight (configuration-space Gaussians,
candidate hierarchies of eq. 6.6, any user-built term)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ...checks import as_array
from ..errors import TaskDefinitionError
from .task import Task, require_target

if TYPE_CHECKING:
    from ..model import ControlModel


class LinearTask(Task):
    """The term ``1/2 || A v - b ||^2_W`` for a user-given matrix ``A`` (m, nv).

    ``b = velocity - K error`` (m,): ``velocity`` is the target rate of ``A v`` (its units:
    those of A times rad/s), ``error`` an optional error in the same coordinates (zero if
    not given) driven back with the gain K. ``set(...)`` may be called every tick (e.g.
    from a learned model); A is kept between calls unless replaced.

    Args:
        dim: m.
        matrix: optional (m, nv) initial matrix (nv is checked on bind).
    """

    def __init__(
        self,
        dim: int,
        matrix: object | None = None,
        weight: object = 1.0,
        gain: float | None = None,
        lm_damping: float = 0.0,
        name: str | None = None,
    ):
        super().__init__(dim, weight, gain, lm_damping, name or "linear")
        self.matrix: np.ndarray | None = None
        self.velocity = np.zeros(self.dim)
        if matrix is not None:
            self.matrix = as_array(matrix, f"{self.name}.matrix", (self.dim, None)).copy()

    def bind(self, model: ControlModel) -> None:
        super().bind(model)
        if self.matrix is not None and self.matrix.shape[1] != model.nv:
            raise TaskDefinitionError(
                f"{self.name}.matrix", f"shape ({self.dim}, {model.nv})", f"shape {self.matrix.shape}"
            )

    def set(self, matrix: object | None = None, velocity: object | None = None, error: object | None = None) -> None:
        """Update any of A (m, nv), the target velocity (m,) and the error (m,)."""
        if matrix is not None:
            nv = self._model.nv if self._model is not None else None
            self.matrix = as_array(matrix, f"{self.name}.matrix", (self.dim, nv)).copy()
        if velocity is not None:
            self.velocity = as_array(velocity, f"{self.name}.velocity", (self.dim,)).copy()
        if error is not None:
            self.error = as_array(error, f"{self.name}.error", (self.dim,)).copy()

    def set_gaussian(self, mean: object, covariance: object, scale: float = 1.0) -> None:
        """A velocity Gaussian: target velocity = mean (m,), W = scale * covariance^-1."""
        self.set(velocity=mean)
        self.set_weight_from_covariance(covariance, scale)

    def _evaluate(self, model: ControlModel) -> None:
        require_target(self, self.matrix)
        self.jacobian = self.matrix
        return None

    def compute(self, model: ControlModel, dt: float) -> tuple[np.ndarray, np.ndarray]:
        jacobian, b = super().compute(model, dt)
        b += self.velocity
        return jacobian, b
