"""Typed errors of the controller (all derive from :class:`tpgmm_wbc.errors.TpgmmWbcError`).

Input errors name the input and what was expected, like the rest of the project; the
per-tick path never raises them once a controller is built (a failed or non-finite solve is
reported through :class:`tpgmm_wbc.control.SolveStatus` instead).
"""

from __future__ import annotations

from ..errors import InputError, TpgmmWbcError


class WeightError(InputError):
    """A task weight is not a symmetric positive semi-definite m x m matrix (or a
    non-negative scalar / m-vector), or a covariance is not positive definite."""


class TaskDefinitionError(InputError):
    """A task was built with an invalid frame, joint, gain or dimension."""


class TargetNotSetError(InputError):
    """A task was evaluated before its target was set."""


class LimitDefinitionError(InputError):
    """A limit was built with an invalid gain, joint or value."""


class SolverError(TpgmmWbcError, ValueError):
    """An unknown QP solver name, or a solver that is not installed.

    Args:
        name: the requested solver.
        available: the names that would have worked.
    """

    def __init__(self, name: str, available: list[str]):
        self.name = name
        self.available = available
        super().__init__(f"solver: expected one of {', '.join(available)}, got {name!r}")
