"""Base class of all tasks: a weighted term ``1/2 || J v - b ||^2_W`` of the IK QP.

Decision variable (every task, limit and priority of :mod:`tpgmm_wbc.control`): the
canonical joint velocity ``v`` (nv,), in rad/s for joints (base: m/s in world, rad/s in the
base frame), held during one tick ``dt``; the robot moves by ``v dt``
(:meth:`tpgmm_wbc.control.ControlModel.integrate`). mink solves for the displacement
``Delta q = v dt``; both give the same minimiser (its objective is ``dt^2`` times ours).

Each task has an error ``e(q)`` (m,) in its own coordinates (zero at the target), the task
Jacobian ``J = de/dq`` (m, nv), and a desired rate of the task coordinates

    b = M xi_ff - K e                                             (closed-loop IK, ch. 3.3)

with ``xi_ff`` an optional feed-forward velocity (e.g. the desired hand velocity from the
DS-GMR spring-damper, eqs. 4.6-4.9), ``M`` the map from that velocity to error rates
(identity unless stated by the task), and the feedback gain ``K`` in 1/s (``gain``;
``None`` means dead-beat ``K = 1/dt``, i.e. mink's ``gain=1``; mink's ``alpha`` is ``K dt``).
The QP term is ``1/2 (J v - b)^T W (J v - b)`` with the full symmetric PSD weight ``W``
(m, m) (eq. 3.61, docs/method.md §7).

A learned Gaussian plugs in with :meth:`Task.set_weight_from_covariance` (``W = scale *
Sigma^-1``, Cholesky) and the task's own ``set_gaussian`` (mean -> target).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING

import numpy as np

from ...checks import as_array
from ..errors import TargetNotSetError, TaskDefinitionError
from ..objective_kernels import add_rows
from ..weights import precision_factor_and_weight, weight_and_factor

if TYPE_CHECKING:
    from ..model import ControlModel


class Task(ABC):
    """A QP objective term ``1/2 || J v - b ||^2_W`` (see the module docstring).

    Args:
        dim: task dimension m.
        weight: non-negative scalar, (m,) diagonal or (m, m) symmetric PSD matrix.
        gain: feedback gain K (1/s), >= 0; ``None`` for dead-beat ``1/dt``.
        lm_damping: Levenberg-Marquardt factor (mink's): adds ``lm_damping *
            || F b dt ||^2`` to the Hessian diagonal (F the weight factor), which damps
            the step when the error is large (unreachable targets). Unitless, >= 0.
        name: label for reports.

    Attributes:
        error: (m,) error at the last evaluation.
        jacobian: (m, nv) task Jacobian at the last :meth:`compute` (the fused per-tick paths,
            :meth:`weighted_rows` and :meth:`add_term` of some tasks, do not refresh it).
        target_velocity: (m,) ``b`` at the last evaluation.
    """

    #: Whether J depends on q (False: posture, linear tasks with a fixed matrix).
    jacobian_varies = True

    def __init__(
        self,
        dim: int,
        weight: object = 1.0,
        gain: float | None = None,
        lm_damping: float = 0.0,
        name: str | None = None,
    ):
        if int(dim) != dim or dim < 1:
            raise TaskDefinitionError("dim", "a positive integer", repr(dim))
        self.dim = int(dim)
        self.name = name or type(self).__name__
        self._model: ControlModel | None = None
        self._weight = np.eye(self.dim)
        self._factor = np.eye(self.dim)
        self.set_weight(weight)
        self.gain = gain
        self.lm_damping = lm_damping
        self._feedforward: np.ndarray | None = None
        self.error = np.zeros(self.dim)
        self.jacobian = np.zeros((self.dim, 0))
        self.target_velocity = np.zeros(self.dim)

    # -- parameters -----------------------------------------------------------------------

    @property
    def gain(self) -> float | None:
        """Feedback gain K (1/s), or None for dead-beat 1/dt."""
        return self._gain

    @gain.setter
    def gain(self, value: float | None) -> None:
        if value is not None:
            value = float(value)
            if not (np.isfinite(value) and value >= 0):
                raise TaskDefinitionError(f"{self.name}.gain", "a finite gain >= 0 (1/s) or None", repr(value))
        self._gain = value

    @property
    def lm_damping(self) -> float:
        return self._lm_damping

    @lm_damping.setter
    def lm_damping(self, value: float) -> None:
        value = float(value)
        if not (np.isfinite(value) and value >= 0):
            raise TaskDefinitionError(f"{self.name}.lm_damping", "a finite value >= 0", repr(value))
        self._lm_damping = value

    @property
    def weight(self) -> np.ndarray:
        """The weight W (m, m) (a copy)."""
        return self._weight.copy()

    @property
    def factor(self) -> np.ndarray:
        """Square factor F (m, m) with ``F^T F = W`` (do not modify)."""
        return self._factor

    def set_weight(self, weight: object) -> None:
        """Set W: a non-negative scalar, an (m,) diagonal or an (m, m) symmetric PSD matrix.

        Raises:
            WeightError: wrong shape, negative, asymmetric, indefinite or non-finite.
        """
        self._weight, self._factor = weight_and_factor(weight, self.dim, f"{self.name}.weight")
        self._weight_changed()

    def set_weight_from_covariance(self, covariance: object, scale: float = 1.0) -> None:
        """Set ``W = scale * covariance^-1`` (Cholesky; no explicit inverse).

        Args:
            covariance: (m, m) symmetric positive definite, in the task coordinates' units
                squared (see each task for its coordinates).
            scale: positive importance factor (units of the task objective).

        Raises:
            WeightError: not (m, m), not symmetric positive definite, or scale <= 0.
        """
        self._factor, self._weight = precision_factor_and_weight(covariance, self.dim, scale, f"{self.name}.covariance")
        self._weight_changed()

    def _weight_changed(self) -> None:
        """The factor or the target changed: the rows' factor is made again when next used
        (a skill sets a task's target and its weight every tick; one rotation, not two)."""
        self._effective = None

    def _rows_factor(self) -> np.ndarray:
        """The factor applied to the rows (hook: tasks whose weight acts in other axes rotate it)."""
        return self._factor

    @property
    def feedforward(self) -> np.ndarray | None:
        return None if self._feedforward is None else self._feedforward.copy()

    def set_feedforward(self, velocity: object | None) -> None:
        """Feed-forward task velocity ``xi_ff`` (m,) (see the task for its frame); None clears."""
        if velocity is None:
            self._feedforward = None
            return
        self._feedforward = as_array(velocity, f"{self.name}.feedforward", (self.dim,)).copy()

    # -- binding and evaluation -----------------------------------------------------------

    def bind(self, model: ControlModel) -> None:
        """Resolve frames and joints on a model (the controller calls this once)."""
        self._model = model
        self.jacobian = np.zeros((self.dim, model.nv))

    def _require_model(self) -> ControlModel:
        if self._model is None:
            raise TargetNotSetError(
                self.name, "a task bound to a model (Controller(...) or task.bind(model))", "an unbound task"
            )
        return self._model

    @abstractmethod
    def _evaluate(self, model: ControlModel) -> np.ndarray | None:
        """Fill ``self.error`` and ``self.jacobian`` at the model's configuration; return the
        (m, m) map M from the feed-forward velocity to error rates, or None for identity."""

    def compute(self, model: ControlModel, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Task Jacobian J (m, nv) and desired task rate ``b = M xi_ff - K e`` (m,) at the
        model's current configuration (unweighted; arrays owned by the task)."""
        ff_map = self._evaluate(model)
        b = self.target_velocity
        np.multiply(self.error, self.rate_gain(dt), out=b)
        if self._feedforward is not None:
            b += self._feedforward if ff_map is None else ff_map @ self._feedforward
        return self.jacobian, b

    def weighted_rows(self, model: ControlModel, dt: float, rows: np.ndarray, rhs: np.ndarray) -> float:
        """Write ``F J`` into ``rows`` (m, nv) and ``F b`` into ``rhs`` (m,); return the LM
        damping term for the Hessian diagonal (0 unless ``lm_damping`` > 0)."""
        jacobian, b = self.compute(model, dt)
        factor = self.effective_factor()
        np.matmul(factor, jacobian, out=rows)
        np.matmul(factor, b, out=rhs)
        return self.lm_term(dt, rhs)

    def rate_gain(self, dt: float) -> float:
        """``-K`` (1/s), the factor of the error in ``b = M xi_ff - K e``: the task's gain, or
        the dead-beat ``1/dt`` without one."""
        return -(1.0 / dt if self._gain is None else self._gain)

    def lm_term(self, dt: float, rhs: np.ndarray) -> float:
        """The LM damping term for the Hessian diagonal of this tick's weighted ``rhs`` (0
        unless ``lm_damping`` > 0)."""
        if self._lm_damping > 0.0:
            return self._lm_damping * dt * dt * float(rhs @ rhs)
        return 0.0

    def add_term(
        self,
        model: ControlModel,
        dt: float,
        rows: np.ndarray,
        rhs: np.ndarray,
        H: np.ndarray,
        c: np.ndarray,
        columns: np.ndarray,
    ) -> float:
        """Add this task's ``J^T W J`` to ``H`` (nv, nv) and ``-J^T W b`` to ``c`` (nv,) in place
        (the fused objective); return the LM damping term, as :meth:`weighted_rows`.

        ``rows`` (m, nv) and ``rhs`` (m,) receive ``F J`` and ``F b``; ``columns`` (nv,) int64
        is scratch. This generic path (any task) is :meth:`weighted_rows` followed by one
        compiled accumulation; built-in tasks override it with one kernel call.
        """
        mu = self.weighted_rows(model, dt, rows, rhs)
        add_rows(rows, rhs, H, c, columns)
        return mu

    def effective_factor(self) -> np.ndarray:
        """Factor applied to this tick's rows (the weight's, or rotated into the error's axes)."""
        if self._effective is None:
            self._effective = self._rows_factor()
        return self._effective

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r}, dim={self.dim})"


def index_or_slice(indices: np.ndarray) -> np.ndarray | slice:
    """A slice when ``indices`` are contiguous and increasing (a view, no copy per tick)."""
    indices = np.asarray(indices, dtype=int)
    if indices.size and np.array_equal(indices, np.arange(indices[0], indices[0] + indices.size)):
        return slice(int(indices[0]), int(indices[0]) + indices.size)
    return indices


def require_target(task: Task, target: object) -> None:
    """Raise :class:`TargetNotSetError` if ``target`` is None."""
    if target is None:
        raise TargetNotSetError(f"{task.name}.target", "a target set before the first solve", "none")
