"""Learning task priorities (thesis §6.2, (6.5)–(6.9); ``docs/method.md`` §6).

N_T tasks with Jacobians ``J_1..J_NT`` (``m_k`` rows each). A candidate hierarchy orders
them; its matrix ``A_j`` (6.5, 6.8, :func:`candidate_matrix`) maps the ordered tasks' rates
to joint velocities, strictly prioritised. A demonstration is a sequence of stacked task
quantities ``xi_t`` (the tracking errors ``x^O - x`` of the tasks, in the tasks' own order,
or their velocities) with the task Jacobians at each step; seen from candidate j it is

    xi^(j) = J_bar_j A_j xi_j                                                     (6.9)

(``xi_j``, ``J_bar_j``: ``xi`` and the stacked Jacobians in the candidate's order), the task
space effect the candidate's strict hierarchy would give the demonstrated rates. Where the
demonstration followed that hierarchy, its primary block is the demonstrated one and its
secondary block what the null space left: the data vary least there. One EM over all
candidates (K = 1, the thesis's choice; more components with time as input for priorities
that change during a task) gives each candidate a Gaussian ``N(mu_j, Sigma_j)``; its
precision ``Gamma_j = Sigma_j^-1`` ranks it (``log det Sigma_j``: lower is more precise).

Projection uses the demonstration's rates; reproduction uses the new ``b_j = A_j [x^O - x]``
(6.7, 6.10): :class:`tpgmm_wbc.control.HierarchyTask` with ``form="product"`` and
``set_covariance(Sigma_j)`` (the Gaussian product of §6.2.2), or ``form="thesis"`` with
``Gamma_j`` as its precision ((6.6) as printed).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...checks import as_array
from ...control.tasks.hierarchy import hierarchy_matrix
from ...errors import InputError, ShapeError
from ...learning.gmr import FixedGMR
from ...learning.storage import PathLike, read_model, save_model
from ...learning.tpgmm import TPGMM

#: The covariances a model gives: as learned, or each task's own block only.
COVARIANCES = ("full", "per_task")

#: Default regulariser of the projected data (units of ``xi`` squared).
REG = 1e-8
SKILL = "priorities"


@dataclass
class PriorityData:
    """One demonstration of N_T tasks.

    Attributes:
        time: (T,) s.
        jacobians: (T, m, nv): the tasks' Jacobians stacked in their own order at each step.
        rates: (T, m): the stacked task quantities ``xi`` (e.g. tracking errors, m or rad).
        sizes: ``(m_1, ..., m_NT)``, summing to m.
    """

    time: np.ndarray
    jacobians: np.ndarray
    rates: np.ndarray
    sizes: tuple[int, ...]

    def __post_init__(self) -> None:
        self.time = as_array(self.time, "time", (None,))
        n = self.time.size
        self.sizes = tuple(int(s) for s in self.sizes)
        m = sum(self.sizes)
        if not self.sizes or min(self.sizes) < 1:
            raise InputError("sizes", "positive task dimensions", repr(self.sizes))
        self.jacobians = as_array(self.jacobians, "jacobians", (n, m, None))
        self.rates = as_array(self.rates, "rates", (n, m))

    def blocks(self, order: Sequence[int]) -> np.ndarray:
        """Row indices (m,) of the tasks in ``order``."""
        starts = np.concatenate([[0], np.cumsum(self.sizes)])
        return np.concatenate([np.arange(starts[k], starts[k + 1]) for k in order])


def _check_order(order: Sequence[int], n_tasks: int) -> list[int]:
    order = [int(k) for k in order]
    if sorted(order) != list(range(n_tasks)):
        raise InputError("order", f"a permutation of the {n_tasks} tasks' indices", repr(order))
    return order


def candidate_matrix(
    jacobians: np.ndarray, sizes: Sequence[int], order: Sequence[int], damping: float = 0.0
) -> np.ndarray:
    """``A_j`` (nv, m) of the candidate ``order`` (6.5, 6.8) from the stacked Jacobians
    (m, nv) in the tasks' own order; its columns are in the candidate's order."""
    starts = np.concatenate([[0], np.cumsum(sizes)])
    ordered = [jacobians[starts[k] : starts[k + 1]] for k in _check_order(order, len(sizes))]
    return hierarchy_matrix(ordered, damping=damping)


def project(data: PriorityData, orders: Sequence[Sequence[int]], damping: float = 0.0) -> list[np.ndarray]:
    """(6.9): per candidate, ``xi^(j)_t = J_bar_j A_j xi_j`` (T, m), in the candidate's order."""
    out = []
    for order in orders:
        rows = data.blocks(_check_order(order, len(data.sizes)))
        projected = np.empty_like(data.rates)
        for t in range(data.time.size):
            jac = data.jacobians[t]
            A = candidate_matrix(jac, data.sizes, order, damping)
            projected[t] = jac[rows] @ (A @ data.rates[t, rows])
        out.append(projected)
    return out


def per_task(covariance: np.ndarray, sizes: Sequence[int]) -> np.ndarray:
    """The block-diagonal part (m, m) of ``covariance`` (m, m) over tasks of ``sizes`` (in
    the covariance's order): each task's own covariance, the cross-task blocks zero.

    A candidate's learned covariance correlates its tasks' projected rates; with few
    demonstrations much of that correlation comes from how the references were moved (two
    hands moved apart symmetrically), not from the priority, and in the Gaussian product it
    binds one hand's motion to the other's (docs/priorities.md). The per-task blocks keep how
    precisely each task was executed under each candidate, which is the priority. For K = 1
    they are also the maximum-likelihood covariance with that structure.
    """
    out = np.zeros_like(covariance)
    start = 0
    for m in sizes:
        block = slice(start, start + m)
        out[block, block] = covariance[block, block]
        start += m
    return out


class PriorityModel:
    """Each candidate's Gaussian over its projected data (and time, for K > 1).

    Attributes:
        tpgmm: the fitted model (frame j = candidate j; local ``[t, xi^(j)]`` with time).
        orders: the candidates, as task-index orders.
        with_time: whether time is the first local dimension (GMR over time).
        sizes: the tasks' dimensions ``(m_1, ..., m_NT)`` in their own order, or None (then
            only ``covariance="full"`` is available).
    """

    def __init__(
        self,
        tpgmm: TPGMM,
        orders: Sequence[Sequence[int]],
        with_time: bool,
        sizes: Sequence[int] | None = None,
    ):
        self.tpgmm = tpgmm
        self.orders = [list(o) for o in orders]
        self.with_time = bool(with_time)
        self.sizes = None if sizes is None else tuple(int(m) for m in sizes)
        if self.sizes is not None:
            m = tpgmm.local_dims[0] - (1 if self.with_time else 0)
            if sum(self.sizes) != m or min(self.sizes) < 1:
                raise InputError("sizes", f"positive task dimensions summing to the model's {m}", repr(sizes))
        self._regressors = (
            [FixedGMR(tpgmm.priors, m, c, [0]) for m, c in zip(tpgmm.means, tpgmm.covariances)] if with_time else None
        )

    def gaussians(self, time: float | None = None, covariance: str = "full") -> list[tuple[np.ndarray, np.ndarray]]:
        """Per candidate ``(mu_j (m,), Sigma_j (m, m))``: the single component's (K = 1
        without time), or GMR at ``time`` s.

        Args:
            time: s, for a model learned with time.
            covariance: ``"full"`` (the learned covariance) or ``"per_task"``: only each
                task's own block of it, the cross-task blocks zero (:func:`per_task`).
        """
        self.check_covariance(covariance)
        if self._regressors is not None:
            if time is None:
                raise InputError("time", "the time (s) of a model learned with time", "None")
            out = [(g.mean[0], g.covariance[0]) for g in (r([time]) for r in self._regressors)]
        elif self.tpgmm.n_components != 1:
            raise InputError("model", "one component without time (or a time input)", f"K = {self.tpgmm.n_components}")
        else:
            out = [(m[0], c[0]) for m, c in zip(self.tpgmm.means, self.tpgmm.covariances)]
        if covariance == "per_task":
            out = [
                (mu, per_task(sigma, [self.sizes[k] for k in order])) for (mu, sigma), order in zip(out, self.orders)
            ]
        return out

    def check_covariance(self, covariance: str) -> None:
        """Raise :class:`InputError` unless ``covariance`` is one of :data:`COVARIANCES` this
        model can give (``"per_task"`` needs its task sizes)."""
        if covariance not in COVARIANCES:
            raise InputError("covariance", f"one of {', '.join(COVARIANCES)}", repr(covariance))
        if covariance == "per_task" and self.sizes is None:
            raise InputError("covariance", "'full' for a model without task sizes", repr(covariance))

    def log_determinants(self, time: float | None = None) -> np.ndarray:
        """(P,) ``log det Sigma_j``: lower is a more precise, hence a more likely demonstrated,
        hierarchy."""
        return np.array([np.linalg.slogdet(c)[1] for _, c in self.gaussians(time)])

    def ranking(self, time: float | None = None) -> list[int]:
        """Candidate indices, most precise first."""
        return [int(j) for j in np.argsort(self.log_determinants(time))]

    # -- files ------------------------------------------------------------------------------
    def save(self, path: PathLike, sizes: Sequence[int], extra: dict | None = None) -> Path:
        """A versioned TP-GMM file whose metadata names the skill, the candidates' orders,
        the tasks' sizes and whether time is an input."""
        metadata = {
            **(extra or {}),
            "skill": SKILL,
            "orders": self.orders,
            "sizes": [int(m) for m in sizes],
            "with_time": self.with_time,
        }
        return save_model(path, self.tpgmm, metadata)

    @classmethod
    def from_file_contents(cls, tpgmm: TPGMM, metadata: dict, where: str = "model") -> PriorityModel:
        """The model of a file's contents (:func:`tpgmm_wbc.learning.storage.read_model`).

        Raises:
            InputError: the file is not a priority model's.
        """
        if metadata.get("skill") != SKILL:
            raise InputError(
                f"{where} metadata 'skill'",
                f"{SKILL!r} (a model saved by PriorityModel.save)",
                repr(metadata.get("skill")),
            )
        return cls(tpgmm, metadata["orders"], bool(metadata.get("with_time", False)), metadata.get("sizes"))

    @classmethod
    def load(cls, path: PathLike) -> PriorityModel:
        tpgmm, metadata = read_model(path, "tpgmm")
        return cls.from_file_contents(tpgmm, metadata, str(path))


def learn(
    demos: Sequence[PriorityData],
    orders: Sequence[Sequence[int]],
    n_components: int = 1,
    with_time: bool = False,
    reg: float = REG,
    damping: float = 0.0,
) -> PriorityModel:
    """Project every demonstration into every candidate (6.9) and fit one mixture over all
    candidates (3.51–3.54, local data given directly): K = 1 by default; with ``with_time``
    the local data are ``[t, xi^(j)]`` for GMR over time (K > 1: priorities changing in time)."""
    if not demos:
        raise InputError("demos", "at least one demonstration", "none")
    if len(orders) < 2:
        raise InputError("orders", "at least two candidate hierarchies", repr(orders))
    sizes = demos[0].sizes
    for i, d in enumerate(demos):
        if d.sizes != sizes:
            raise ShapeError(f"demos[{i}].sizes", f"{sizes} like demos[0]", f"{d.sizes}")
    local = [[] for _ in orders]
    for d in demos:
        for j, x in enumerate(project(d, orders, damping)):
            local[j].append(np.column_stack([d.time, x]) if with_time else x)
    data = [np.concatenate(x) for x in local]
    init = "time" if with_time else "kmeans"
    tpgmm = TPGMM.fit(data, n_components, reg=reg, init=init, reg_mode="constant")
    return PriorityModel(tpgmm, orders, with_time, sizes)
