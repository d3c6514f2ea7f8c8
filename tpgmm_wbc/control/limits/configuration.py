"""Joint position limits as velocity bounds over one tick."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ..bounds_kernels import assign_position_bounds
from ..errors import LimitDefinitionError
from ..tasks.task import index_or_slice
from .limit import BoxLimit

if TYPE_CHECKING:
    from ..model import ControlModel


class ConfigurationLimit(BoxLimit):
    """``gain (q_min + margin - q) / dt <= v <= gain (q_max - margin - q) / dt`` per joint.

    After one tick ``q + v dt`` stays within ``[q_min + margin, q_max - margin]`` (a fraction
    ``gain`` of the remaining range is allowed per tick): mink's ``ConfigurationLimit``, in
    velocity. The floating base is not limited.

    Args:
        gain: in (0, 1] (mink's default 0.95).
        margin: rad, >= 0, kept from each limit.
        joints: joint names to limit (default: every joint with finite limits).
    """

    name = "configuration"
    #: assign_bounds by one compiled call (False: the numpy reference, the same operations).
    compiled = True

    def __init__(self, gain: float = 0.95, margin: float = 0.0, joints: Sequence[str] | None = None):
        if not 0.0 < gain <= 1.0:
            raise LimitDefinitionError("gain", "a value in (0, 1]", repr(gain))
        if not (np.isfinite(margin) and margin >= 0):
            raise LimitDefinitionError("margin", "a finite value >= 0 (rad)", repr(margin))
        self.gain = float(gain)
        self.margin = float(margin)
        self.joints = None if joints is None else list(joints)

    def bind(self, model: ControlModel) -> None:
        super().bind(model)
        names = model.joint_map.joint_names if self.joints is None else self.joints
        index = np.array([model.joint_index(n) for n in names], dtype=int)
        lower = model.limits.lower[index] + self.margin
        upper = model.limits.upper[index] - self.margin
        finite = np.isfinite(lower) & np.isfinite(upper)
        if (lower[finite] > upper[finite]).any():
            raise LimitDefinitionError("margin", "smaller than half of every joint range", repr(self.margin))
        index, lower, upper = index[finite], lower[finite], upper[finite]
        self._q_index = index_or_slice(model.n_base_q + index)
        self._v_index = index_or_slice(model.n_base_v + index)
        self._lower, self._upper = lower, upper
        self._scratch = np.empty(len(index))
        # every joint limited and contiguous: assign_bounds writes without intersecting
        self._covers_joints = isinstance(self._v_index, slice) and len(index) == len(model.joint_map.joint_names)
        self._base = slice(0, model.n_base_v) if model.n_base_v else None  # the unlimited base
        if self._covers_joints:  # the compiled assign_bounds: contiguous starts in q and v
            self._q_start, self._v_start = model.n_base_q + int(index[0]), model.n_base_v + int(index[0])
            self._lower = np.ascontiguousarray(lower, dtype=float)
            self._upper = np.ascontiguousarray(upper, dtype=float)

    def assign_bounds(self, model: ControlModel, dt: float, lower: np.ndarray, upper: np.ndarray) -> None:
        if not self._covers_joints:
            return super().assign_bounds(model, dt, lower, upper)
        if self.compiled:
            assign_position_bounds(
                model.q,
                self._q_start,
                self._lower,
                self._upper,
                self.gain / dt,
                self._v_start,
                model.n_base_v,
                lower,
                upper,
            )
            return None
        q = model.q[self._q_index]
        scale = self.gain / dt
        v = self._v_index
        if self._base is not None:
            lower[self._base] = -np.inf
            upper[self._base] = np.inf
        view = upper[v]
        np.subtract(self._upper, q, out=view)
        view *= scale
        view = lower[v]
        np.subtract(self._lower, q, out=view)
        view *= scale

    def bounds(self, model: ControlModel, dt: float, lower: np.ndarray, upper: np.ndarray) -> None:
        q = model.q[self._q_index]
        scale = self.gain / dt
        s = self._scratch
        v = self._v_index
        np.subtract(self._upper, q, out=s)
        s *= scale
        if isinstance(v, slice):  # views: intersect in place
            view = upper[v]
            np.minimum(view, s, out=view)
            np.subtract(self._lower, q, out=s)
            s *= scale
            view = lower[v]
            np.maximum(view, s, out=view)
            return
        upper[v] = np.minimum(upper[v], s)
        np.subtract(self._lower, q, out=s)
        s *= scale
        lower[v] = np.maximum(lower[v], s)
