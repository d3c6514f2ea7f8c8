"""Candidate strict hierarchies as tasks: the soft weighting of strict hierarchies (6.5-6.8).

A candidate hierarchy j orders N_T tasks with Jacobians ``J_1..J_NT`` (each m_k x nv) and
maps the stacked task velocities ``xdot = [xdot_1; ...; xdot_NT]`` (m = sum m_k) to joint
velocities, ``v = A_j xdot`` (6.1, 6.3), with

    A_j = [J_1^+, N_1 J_2^+, N_12 J_3^+, ...]                        (6.5, 6.8)

(``N_1..k`` the null-space projector of the stacked ``[J_1; ...; J_k]``), or, with
``compensated=True``, the exact recursive strict solution
``v = J_1^+ xdot_1 + (J_2 N_1)^+ (xdot_2 - J_2 J_1^+ xdot_1) + ...``.
Given a precision ``Gamma_j`` (m, m) (learned from the projected data (6.9)), each candidate
is one term of the QP, whose Hessian is the QP weight ``A_j Gamma_j A_j^T`` (rank <= m, hence
the damping ``lambda``, the controller's ``damping``). Two forms:

* ``form="joint"`` (default): the candidate proposes its strict solution ``A_j mu_j`` with the
  joint-space weight ``A_j Gamma_j A_j^T``; the blend minimises
  ``sum_j || v - A_j mu_j ||^2_{A_j Gamma_j A_j^T} + lambda ||v||^2`` (docs/method.md §6), the
  product of the candidates' joint-space Gaussians:
  ``v = (sum_j A_j Gamma_j A_j^T + lambda I)^-1 sum_j A_j Gamma_j A_j^T A_j mu_j``.
  One dominant candidate gives exactly its strict solution.
* ``form="thesis"``: (6.6) as printed,
  ``v = (sum_j A_j Gamma_j A_j^T + lambda I)^-1 sum_j A_j Gamma_j mu^(j)``, the minimiser of
  ``sum_j || A_j^T v - mu^(j) ||^2_Gamma_j + lambda ||v||^2`` (a linear task with matrix
  ``A_j^T``), where ``mu^(j)`` is the candidate's own statistic: the desired task rates
  projected into it, ``mu^(j) = J_bar A_j mu`` (6.9), ``J_bar = [J_1; ...; J_NT]`` — the
  task-space effect the strict hierarchy j would have (thesis §6.2, around (6.6) and (6.9)).
  (An earlier reading put the raw rates ``mu`` there; with it the planar arm of §6.3.4 never
  left the orientation-first solution under continuation.)

* ``form="product"``: the Gaussian product of §6.2.2 ("movement synthesis is performed
  through Gaussian product"): the candidate proposes ``N(A_j mu, A_j Sigma_j A_j^T)`` — its
  strict solution with the covariance of the candidate's learned Gaussian ``Sigma_j``
  (:meth:`HierarchyTask.set_covariance`) mapped through ``A_j`` — and enters the QP with the
  pseudo-inverse precision ``(A_j Sigma_j A_j^T)^+`` (rank <= m). One candidate of much
  smaller covariance gives its strict solution.

**Hard constraints** (a floating base standing on its feet): with ``constraints``, the stack's
hard tasks ``C v = b_C`` (stacked), each candidate is built in their null space,
``J_k -> J_k N_C`` and ``b_k -> b_k - J_k v_C`` with ``v_C = C^+ b_C``, ``N_C = I - C^+ C``,
so its strict solution ``v_C + A_j mu`` satisfies them (otherwise, on a floating base, each
candidate's minimum-norm solution moves the base and violates the feet, and the QP, which
enforces them, is left with a compromise that tracks neither hand).

**Joints** (``joints``): the candidate may use only the named joints' columns of the tasks'
Jacobians (the others, the base's included, are zero): thesis §6.3.1 takes "the Jacobians of
each arm (from the base link)", the waist and the arms, and leaves the legs and the base of a
standing robot to its feet and balance.

**Saturation in the null space** (``saturation``, beyond the thesis; docs/priorities.md): the
strict solutions of (6.5) know nothing of joint limits, so at an active bound every candidate
keeps asking for the blocked joint and the QP's bound fights the learned weights (a joint
chattering at 39 Hz on G1's waist pitch; the primary's rate, partly assigned to the blocked
joint, is lost). With the joints' position limits given (a stack file's ``saturation: true``
passes its configuration limit; velocity limits are left to the QP, which slows the tasks
rather than blocking a joint), each candidate computes its strict solution
on every coordinate; a coordinate it drives past its velocity bound stands still and the
hierarchy is rebuilt on the others, repeated until none is (Flacco, De Luca and Khatib's
saturation in the null space, with the saturated velocity zero: the QP gives the candidate no
weight there, so the joint could not follow any other). The primary then takes the remaining
joints; with no bound reached nothing changes.

``mu`` is the stacked desired task rates ``b_k`` of the ordered tasks (their
``M xi_ff - K e``); an optional learned offset (the local mean of frame j, in its projected
coordinates) is added to ``mu^(j)``. The thesis's ``b_j = A_j [x^O - x]`` of (6.7), (6.10) is
the joint form's ``A_j mu`` with ``mu = K (x^O - x)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ...checks import as_array
from ..errors import TaskDefinitionError
from ..weights import precision_factor
from .task import Task

if TYPE_CHECKING:
    from ..limits.limit import BoxLimit
    from ..model import ControlModel

FORMS = ("thesis", "joint", "product")

#: rad/s a saturation limit's bound may be exceeded before its coordinate saturates.
SATURATION_TOLERANCE = 1e-9

#: Singular values below this fraction of the largest are dropped in the pseudo-inverses.
PINV_RCOND = 1e-10


def damped_pinv(matrix: np.ndarray, damping: float = 0.0, rcond: float = PINV_RCOND) -> np.ndarray:
    """Pseudo-inverse (n, m) of ``matrix`` (m, n): SVD with cut-off ``rcond``, or the damped
    least-squares inverse ``M^T (M M^T + damping^2 I)^-1`` when ``damping > 0``."""
    return _pinv_and_row_space(matrix, damping, rcond)[0]


def _pinv_and_row_space(matrix: np.ndarray, damping: float, rcond: float) -> tuple[np.ndarray, np.ndarray]:
    """From one SVD of ``matrix`` (m, n): its (damped) pseudo-inverse (n, m) as in
    :func:`damped_pinv`, and an orthonormal basis ``V_r`` (r, n) of its row space (singular
    values above ``rcond`` times the largest), so that ``M^+ M = V_r^T V_r`` exactly (the
    null-space projector ``I - M^+ M`` without a second decomposition)."""
    if matrix.shape[0] == 1:  # one row r: its SVD is |r| and r / |r| (no LAPACK call)
        norm = float(np.sqrt(matrix[0] @ matrix[0]))
        if norm == 0.0:
            return np.zeros(matrix.shape[::-1]), matrix[:0]
        rows = matrix / norm
        return rows.T * (norm / (norm * norm + damping * damping)), rows
    u, s, vt = np.linalg.svd(matrix, full_matrices=False)
    keep = s > rcond * (s[0] if s.size else 0.0)  # as numpy's pinv: kept above the cut-off
    if damping > 0.0:
        pinv = (vt.T * (s / (s * s + damping * damping))) @ u.T
    else:
        pinv = (vt[keep].T / s[keep]) @ u[:, keep].T
    return pinv, vt[keep]


def hierarchy_matrix(
    jacobians: Sequence[np.ndarray], compensated: bool = False, damping: float = 0.0, rcond: float = PINV_RCOND
) -> np.ndarray:
    """The candidate hierarchy ``A`` (nv, sum m_k) of tasks in priority order (6.5, 6.8).

    Args:
        jacobians: ``J_1..J_NT``, each (m_k, nv), highest priority first.
        compensated: False for the thesis's ``[J_1^+, N_1 J_2^+, ...]``; True for the
            exact strict solution (the secondary compensates the primary's effect).
        damping: damping of the pseudo-inverses that map task velocities (0: truncated SVD),
            for robustness near singularities. The null-space projectors stay exact
            orthogonal projectors (truncated SVD with ``rcond``), so that a lower task never
            leaks into a higher one: ``J_1 N_1 = 0`` whatever the damping.
        rcond: relative singular-value cut-off of the truncated SVDs.
    """
    nv = jacobians[0].shape[1]
    sizes = [j.shape[0] for j in jacobians]
    out = np.zeros((nv, sum(sizes)))
    projector = np.eye(nv)
    offset = 0
    for k, jac in enumerate(jacobians):
        block = slice(offset, offset + sizes[k])
        last = k + 1 == len(jacobians)  # the last task needs no projector
        # One SVD gives both the pseudo-inverse and the projector's row space (the first task's
        # stacked Jacobian is its own).
        if compensated:
            projected = jac @ projector
            pinv, rows = _pinv_and_row_space(projected, damping, rcond)
            # v_k = v_{k-1} + (J_k N)^+ (xdot_k - J_k v_{k-1}); v_{k-1} = out[:, :offset] xdot.
            out[:, :offset] -= pinv @ (jac @ out[:, :offset])
            out[:, block] = pinv
            if not last:
                projector = projector - rows.T @ rows
        else:
            pinv, rows = _pinv_and_row_space(jac, damping, rcond)
            out[:, block] = projector @ pinv
            if not last:
                if k > 0:
                    rows = _pinv_and_row_space(np.vstack(jacobians[: k + 1]), 0.0, rcond)[1]
                projector = np.eye(nv) - rows.T @ rows
        offset += sizes[k]
    return out


class HierarchyTask(Task):
    """One candidate strict hierarchy of ``tasks`` (priority order) with precision Gamma.

    Args:
        tasks: the ordered tasks (frames bound by the controller; their own weights are not
            used, only their Jacobians and desired rates).
        precision: Gamma (m, m), m = sum of the tasks' dimensions: scalar, vector or full PSD
            (e.g. ``w I`` of thesis §6.3.4, or a learned precision). It is this task's weight.
        form: ``"joint"`` (default), ``"thesis"`` (6.6 as printed) or ``"product"`` (the
            Gaussian product of §6.2.2, with :meth:`set_covariance`); see the module docstring.
        compensated, damping, rcond: passed to :func:`hierarchy_matrix`.
        constraints: hard tasks (equality constraints of the QP) whose null space the
            candidate is built in (see the module docstring); default none.
        joints: names of the joints the candidate uses (None: every velocity coordinate).
        saturation: box limits (the stack's joint position limits) the strict solution respects
            by saturating coordinates (see the module docstring); default none.
        name: label.

    Attributes:
        hierarchy: (nv, m) the matrix A_j of the last evaluation.
        offset: (m,) learned offset added to the stacked task rates (default zero).
    """

    def __init__(
        self,
        tasks: Sequence[Task],
        precision: object = 1.0,
        form: str = "joint",
        compensated: bool = False,
        damping: float = 0.0,
        rcond: float = PINV_RCOND,
        constraints: Sequence[Task] = (),
        joints: Sequence[str] | None = None,
        saturation: Sequence[BoxLimit] = (),
        name: str | None = None,
    ):
        tasks = list(tasks)
        constraints = list(constraints)
        if not all(isinstance(t, Task) for t in constraints) or {id(t) for t in constraints} & {id(t) for t in tasks}:
            raise TaskDefinitionError(
                "constraints", "Task objects that are not among the ordered tasks", repr(constraints)
            )
        if len(tasks) < 1 or not all(isinstance(t, Task) for t in tasks):
            raise TaskDefinitionError("tasks", "a non-empty sequence of Task objects", repr(tasks))
        if form not in FORMS:
            raise TaskDefinitionError("form", f"one of {', '.join(FORMS)}", repr(form))
        if not (np.isfinite(damping) and damping >= 0):
            raise TaskDefinitionError("damping", "a finite value >= 0", repr(damping))
        self.tasks = tasks
        self.constraints = constraints
        if joints is not None and (not list(joints) or len(set(joints)) != len(list(joints))):
            raise TaskDefinitionError("joints", "a non-empty list of distinct joint names", repr(joints))
        self.joints = None if joints is None else list(joints)
        self.set_saturation(saturation)
        self._columns: np.ndarray | None = None  # (nv,) bool: the velocity coordinates used
        self.form = form
        self.compensated = compensated
        self.pinv_damping = float(damping)
        if not 0.0 < rcond < 1.0:
            raise TaskDefinitionError("rcond", "a value in (0, 1)", repr(rcond))
        self.rcond = float(rcond)
        dim = sum(t.dim for t in tasks)
        super().__init__(dim, precision, 0.0, 0.0, name or "hierarchy:" + ">".join(t.name for t in tasks))
        self.offset = np.zeros(self.dim)
        self.hierarchy = np.zeros((0, self.dim))
        self.covariance = np.eye(self.dim)
        #: (nv,) the candidate's strict solution ``A_j mu`` of the last evaluation (every form;
        #: the thesis form's offset enters after it)
        self.strict_velocity = np.zeros(0)
        #: (nv,) bool: the coordinates saturated in the last evaluation
        self.saturated = np.zeros(0, dtype=bool)

    def set_saturation(self, limits: Sequence[BoxLimit]) -> None:
        """Box limits (bound on the same model) whose velocity bounds the strict solution
        respects by saturation in the null space (see the module docstring); () for none."""
        limits = list(limits)
        if not all(callable(getattr(lim, "bounds", None)) for lim in limits):
            raise TaskDefinitionError("saturation", "box limits (with bounds(model, dt, lower, upper))", repr(limits))
        self.saturation = limits

    @property
    def precision(self) -> np.ndarray:
        return self.weight

    def set_precision(self, precision: object) -> None:
        """Gamma: scalar, (m,) or (m, m) symmetric PSD."""
        self.set_weight(precision)

    def set_covariance(self, covariance: object) -> None:
        """``Sigma_j`` (m, m), symmetric positive definite, in the candidate's projected task
        coordinates (6.9): the covariance of ``form="product"`` (the QP weight is then
        ``(A_j Sigma_j A_j^T)^+``, rebuilt every tick)."""
        precision_factor(covariance, self.dim, 1.0, f"{self.name}.covariance")
        self.covariance = np.array(covariance, dtype=float)

    def set_weight_from_covariance(self, covariance: object, scale: float = 1.0) -> None:
        """The product form keeps the covariance itself (``covariance / scale``, see
        :meth:`set_covariance`); the other forms take ``W = scale * covariance^-1`` as Gamma."""
        if self.form != "product":
            super().set_weight_from_covariance(covariance, scale)
            return
        precision_factor(covariance, self.dim, scale, f"{self.name}.covariance")  # shape, SPD, scale
        self.covariance = np.array(covariance, dtype=float) / scale

    def set_offset(self, offset: object) -> None:
        """Learned offset (m,) added to the stacked task rates (the frame's local mean)."""
        self.offset = as_array(offset, f"{self.name}.offset", (self.dim,)).copy()

    def bind(self, model: ControlModel) -> None:
        for task in self.tasks + self.constraints:
            task.bind(model)
        super().bind(model)
        self.hierarchy = np.zeros((model.nv, self.dim))
        if self.joints is not None:
            self._columns = np.zeros(model.nv, dtype=bool)
            self._columns[[model.n_base_v + model.joint_index(n) for n in self.joints]] = True

    def _evaluate(self, model: ControlModel) -> None:
        return None

    def compute(self, model: ControlModel, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Matrix ``A_j^T`` (m, nv) and target ``mu_j`` (m,) (form "thesis"), or
        ``A_j^T`` and ``A_j^T A_j mu_j`` (forms "joint" and "product": the joint form's
        weighted rows then give the joint-space weight ``A_j Gamma A_j^T`` and target
        ``A_j mu_j``, :attr:`strict_velocity`)."""
        jacobians, mu = [], self.target_velocity
        offset = 0
        for task in self.tasks:
            jac, b = task.compute(model, dt)
            jacobians.append(jac)
            mu[offset : offset + task.dim] = b
            offset += task.dim
        thesis = self.form == "thesis"
        if not thesis:  # the offset is in the rates; in (6.6) it is in the projected mean
            mu += self.offset
        hard = [task.compute(model, dt) for task in self.constraints]
        hard = (np.vstack([jac for jac, _ in hard]), np.concatenate([b for _, b in hard])) if hard else None
        columns = np.ones(model.nv, dtype=bool) if self._columns is None else self._columns
        free = columns.copy()
        bounds = self._velocity_bounds(model, dt)
        for _ in range(model.nv + 1):
            used, velocity = self._strict_solution(model, jacobians, mu, hard, free)
            if bounds is None:
                break
            lower, upper = bounds
            over = free & ((velocity > upper + SATURATION_TOLERANCE) | (velocity < lower - SATURATION_TOLERANCE))
            if not over.any():
                break
            # saturation in the null space: the coordinates the strict solution drives past their
            # bounds stand still (the QP gives them no weight, so they could not follow another
            # velocity) and the hierarchy is rebuilt on the others
            free &= ~over
        self.saturated = columns & ~free
        self.strict_velocity = velocity
        self.jacobian = self.hierarchy.T
        if thesis:  # (6.6) with the candidate's projected mean mu^(j) = J_bar A_j mu (6.9)
            mu[:] = np.vstack(used) @ velocity + self.offset
        else:
            mu[:] = self.jacobian @ velocity
        return self.jacobian, mu

    def _velocity_bounds(self, model: ControlModel, dt: float) -> tuple[np.ndarray, np.ndarray] | None:
        """The saturation limits' bounds ``(lower, upper)`` (nv,) this tick, or None."""
        if not self.saturation:
            return None
        lower, upper = np.full(model.nv, -np.inf), np.full(model.nv, np.inf)
        for limit in self.saturation:
            limit.bounds(model, dt, lower, upper)
        return lower, upper

    def _strict_solution(
        self,
        model: ControlModel,
        jacobians: list[np.ndarray],
        mu: np.ndarray,
        hard: tuple[np.ndarray, np.ndarray] | None,
        free: np.ndarray,
    ) -> tuple[list[np.ndarray], np.ndarray]:
        """The strict solution on the ``free`` coordinates, the others standing still: sets
        :attr:`hierarchy` (zero rows off ``free``) and returns the Jacobians used (columns off
        ``free`` zero, in the null space of the hard tasks ``hard = (C, b_C)``) and the
        velocity (nv,)."""
        everything = bool(free.all())
        used = list(jacobians) if everything else [np.where(free, jac, 0.0) for jac in jacobians]
        rates, base = mu, np.zeros(model.nv)
        if hard is not None:
            C, b = hard
            base, used, rates = self._constrain(C if everything else np.where(free, C, 0.0), b, used, rates)
        self.hierarchy = hierarchy_matrix(used, self.compensated, self.pinv_damping, self.rcond)
        return used, base + self.hierarchy @ rates

    def _constrain(
        self, C: np.ndarray, b: np.ndarray, jacobians: list[np.ndarray], rates: np.ndarray
    ) -> tuple[np.ndarray, list[np.ndarray], np.ndarray]:
        """With hard constraints ``C v = b_C``: the ordered tasks' Jacobians and rates moved
        into their null space (``J_k N_C``, ``b_k - J_k v_C``); returns ``v_C`` (nv,), the
        Jacobians and the rates."""
        pinv = np.linalg.pinv(C, rcond=self.rcond)
        particular = pinv @ b
        projector = np.eye(C.shape[1]) - pinv @ C
        rates = rates - np.vstack(jacobians) @ particular
        return particular, [jac @ projector for jac in jacobians], rates

    def weighted_rows(self, model: ControlModel, dt: float, rows: np.ndarray, rhs: np.ndarray) -> float:
        """The joint and thesis forms: the task's rows under its weight. The product form:
        rows ``R`` (r, nv) with ``R^T R = (A Sigma A^T)^+`` and ``R A mu``, from ``A = U S V^T``
        (rank r): ``R = L^-1 S_r^-1 U_r^T`` with ``L L^T = V_r^T Sigma V_r``; the rows past r are
        zero."""
        if self.form != "product":
            return super().weighted_rows(model, dt, rows, rhs)
        self.compute(model, dt)
        u, s, vt = np.linalg.svd(self.hierarchy, full_matrices=False)
        r = int(np.count_nonzero(s > self.rcond * s[:1].max(initial=0.0)))
        lower = np.linalg.cholesky(vt[:r] @ self.covariance @ vt[:r].T)
        factor = np.linalg.solve(lower, (u[:, :r] / s[:r]).T)  # L^-1 S_r^-1 U_r^T
        rows[:] = 0.0
        rhs[:] = 0.0
        rows[:r] = factor
        rhs[:r] = factor @ self.strict_velocity  # the target A mu
        return 0.0
