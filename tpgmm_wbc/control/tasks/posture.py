"""Posture task: a joint configuration, on any subset of the actuated joints."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ...checks import as_array
from ..errors import TaskDefinitionError
from ..objective_kernels import constant_rhs
from .task import Task, index_or_slice, require_target

if TYPE_CHECKING:
    from ..model import ControlModel

_EMPTY = np.zeros((0, 0))


class PostureTask(Task):
    """Drive the selected joints to target angles.

    Error ``e = q_S - q_t`` (k,) rad for the k selected joints, Jacobian the selection rows
    ``S`` (k, nv) of the identity (never the floating base); feed-forward: joint velocities
    (k,) rad/s. A configuration-space Gaussian (table 5.1) plugs in with
    :meth:`set_gaussian` (mean (k,) rad, covariance (k, k) rad^2).

    Args:
        joints: joint names (any subset of ``robot.joint_names``), or None for all joints.
            The task dimension is only known once the joints are; with ``joints=None`` it
            is resolved on :meth:`bind` (the weight is then a scalar or resolved then too).
    """

    jacobian_varies = False

    def __init__(
        self,
        joints: Sequence[str] | None = None,
        weight: object = 1.0,
        gain: float | None = None,
        lm_damping: float = 0.0,
        name: str | None = None,
    ):
        if joints is not None:
            joints = list(joints)
            if not joints or len(set(joints)) != len(joints):
                raise TaskDefinitionError("joints", "a non-empty list of distinct joint names", repr(joints))
        self.joints = joints
        self.target: np.ndarray | None = None
        self._pending_weight = weight
        self._q_index = np.zeros(0, dtype=int)
        self._q_array = np.zeros(0, dtype=np.int64)  # the same indices, for the kernel
        super().__init__(len(joints) if joints else 1, weight, gain, lm_damping, name or "posture")

    def bind(self, model: ControlModel) -> None:
        names = self.joints if self.joints is not None else list(model.joint_map.joint_names)
        indices = np.array([model.joint_index(n) for n in names], dtype=int)
        if self.joints is None:
            self.joints = names
            self.dim = len(names)
            self.error = np.zeros(self.dim)
            self.target_velocity = np.zeros(self.dim)
            self.set_weight(self._pending_weight)
        super().bind(model)
        self._q_index = index_or_slice(model.n_base_q + indices)
        self._q_array = np.ascontiguousarray(model.n_base_q + indices, dtype=np.int64)
        self.jacobian[:] = 0.0
        self.jacobian[np.arange(self.dim), model.n_base_v + indices] = 1.0

    def set_weight(self, weight: object) -> None:
        if getattr(self, "joints", None) is None:  # dimension resolved on bind
            self._pending_weight = weight
            if not hasattr(self, "_weight"):
                super().set_weight(1.0)
            return
        super().set_weight(weight)

    def set_target(self, angles: object) -> None:
        """Target angles (k,) rad, in the order of ``joints``."""
        self.target = as_array(angles, f"{self.name}.target", (self.dim,)).copy()

    def set_target_from_configuration(self, model: ControlModel) -> None:
        if self._model is not model:
            self.bind(model)
        self.target = model.q[self._q_index].copy()

    def set_gaussian(self, mean: object, covariance: object, scale: float = 1.0) -> None:
        """Configuration-space Gaussian: target = mean (k,) rad, W = scale * covariance^-1."""
        self.set_target(mean)
        self.set_weight_from_covariance(covariance, scale)

    def _evaluate(self, model: ControlModel) -> None:
        require_target(self, self.target)
        np.subtract(model.q[self._q_index], self.target, out=self.error)
        return None

    def add_constant_rhs(
        self,
        model: ControlModel,
        dt: float,
        c_map: np.ndarray,
        c: np.ndarray,
        start: tuple[np.ndarray, np.ndarray, float] | None = None,
    ) -> None:
        """Fused path: refresh ``error`` and ``target_velocity`` and subtract ``c_map b`` from
        ``c`` (nv,), ``c_map`` (nv, k) the cached ``J^T W`` (the reference: ``compute`` and a
        product). ``start = (H, H0, damping)``: first set ``H = H0 + damping I`` and ``c = 0``
        (the objective's first term)."""
        require_target(self, self.target)
        gain = self.rate_gain(dt)
        feedforward = self._feedforward
        H, H0, damping = (_EMPTY, _EMPTY, 0.0) if start is None else start
        constant_rhs(
            start is not None,
            H,
            H0,
            damping,
            model.q,
            self._q_array,
            self.target,
            gain,
            self.target if feedforward is None else feedforward,
            feedforward is not None,
            self.error,
            self.target_velocity,
            c_map,
            c,
        )
