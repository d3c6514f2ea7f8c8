"""QP backends: DAQP, ProxQP and OSQP called directly, or any qpsolvers backend."""

from __future__ import annotations

import qpsolvers

from ..errors import SolverError
from .daqp_solver import DaqpSolver
from .osqp_solver import OsqpSolver
from .proxqp_solver import ProxqpSolver
from .qpsolvers_solver import QpsolversSolver
from .solver import QPSolution, QPSolver

SOLVERS = {"daqp": DaqpSolver, "proxqp": ProxqpSolver, "osqp": OsqpSolver}


def available_solvers() -> list[str]:
    """Names accepted by :func:`make_solver`."""
    return list(SOLVERS) + [f"qpsolvers:{name}" for name in qpsolvers.available_solvers]


def make_solver(name: str | QPSolver, **options: object) -> QPSolver:
    """A solver from its name: ``"daqp"``, ``"proxqp"``, ``"osqp"`` (direct) or
    ``"qpsolvers:<backend>"``; a :class:`QPSolver` instance is returned as is.

    Raises:
        SolverError: unknown or uninstalled solver.
    """
    if isinstance(name, QPSolver):
        return name
    if name in SOLVERS:
        return SOLVERS[name](**options)
    if isinstance(name, str) and name.startswith("qpsolvers:"):
        backend = name.split(":", 1)[1]
        if backend in qpsolvers.available_solvers:
            return QpsolversSolver(backend, **options)
    raise SolverError(str(name), available_solvers())


__all__ = [
    "DaqpSolver",
    "OsqpSolver",
    "ProxqpSolver",
    "QPSolution",
    "QPSolver",
    "QpsolversSolver",
    "available_solvers",
    "make_solver",
]
