"""Joint velocity limits."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

from ..errors import LimitDefinitionError
from .limit import BoxLimit

if TYPE_CHECKING:
    from ..model import ControlModel


class VelocityLimit(BoxLimit):
    """``-v_max <= v <= v_max`` on joints (rad/s).

    Args:
        velocities: None (the robot's URDF limits), a scalar for every joint, or a mapping
            joint name -> limit (other joints unlimited). All > 0.
        scale: factor in (0, 1] applied to the limits (e.g. 0.5 to use half the URDF speed).
    """

    name = "velocity"

    def __init__(self, velocities: float | Mapping[str, float] | None = None, scale: float = 1.0):
        if not 0.0 < scale <= 1.0:
            raise LimitDefinitionError("scale", "a value in (0, 1]", repr(scale))
        self.velocities = velocities
        self.scale = float(scale)

    def bind(self, model: ControlModel) -> None:
        super().bind(model)
        n = len(model.joint_map.joint_names)
        limit = np.full(n, np.inf)
        if self.velocities is None:
            limit[:] = model.limits.velocity
        elif isinstance(self.velocities, Mapping):
            for name, value in self.velocities.items():
                limit[model.joint_index(name)] = value
        else:
            limit[:] = float(self.velocities)
        if not (limit > 0).all() or np.isnan(limit).any():
            raise LimitDefinitionError("velocities", "limits > 0 rad/s", repr(self.velocities))
        limit *= self.scale
        index = np.nonzero(np.isfinite(limit))[0]
        self._v_index = model.n_base_v + index
        self._limit = limit[index]

    def bounds(self, model: ControlModel, dt: float, lower: np.ndarray, upper: np.ndarray) -> None:
        v = self._v_index
        upper[v] = np.minimum(upper[v], self._limit)
        lower[v] = np.maximum(lower[v], -self._limit)
