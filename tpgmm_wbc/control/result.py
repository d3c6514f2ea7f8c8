"""What a controller tick returns: the joint velocity and how it was obtained."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np


class SolveStatus(str, Enum):
    """Outcome of :meth:`tpgmm_wbc.control.Controller.solve`.

    * ``SOLVED``: every level solved;
    * ``PARTIAL``: a strict stack's level failed; the solution of the levels above it is
      returned (it satisfies the limits);
    * ``FAILED``: the first QP failed (e.g. infeasible hard constraints); zero velocity;
    * ``NONFINITE``: NaN/inf in the configuration, a task target or weight, or the
      solver's output; zero velocity;
    * ``ERROR``: an error while evaluating a task or limit (e.g. a target never set); zero
      velocity. ``message`` says which.
    """

    SOLVED = "solved"
    PARTIAL = "partial"
    FAILED = "failed"
    NONFINITE = "nonfinite"
    ERROR = "error"


@dataclass
class SolveResult:
    """Joint velocity of one tick and its provenance.

    Attributes:
        velocity: (nv,) canonical velocity (rad/s; floating base m/s world, rad/s base
            frame), always finite (zero on the fallbacks).
        status: see :class:`SolveStatus`.
        message: empty when solved, else why not.
        levels_solved: number of priority levels solved (1 for a soft stack).
        levels: number of levels of the stack.
        iterations: solver iterations summed over the levels (-1 if unknown).
        timings: with ``Controller(profile=True)``: seconds spent in ``"kinematics"``,
            ``"limits"``, ``"solve"`` (task assembly + QPs) and ``"total"``.
    """

    velocity: np.ndarray
    status: SolveStatus
    message: str = ""
    levels_solved: int = 0
    levels: int = 1
    iterations: int = -1
    timings: dict[str, float] | None = field(default=None)

    @property
    def ok(self) -> bool:
        """Whether every level was solved."""
        return self.status is SolveStatus.SOLVED
