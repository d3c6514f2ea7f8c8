"""Parameter sweeps of the scenarios: where a learned skill works (``tpgmm-wbc sweep``).

A sweep file (:mod:`.sweep_file`) designs cells over a scenario's declared parameters
(:mod:`tpgmm_wbc.scenarios.sweepable`; the scenarios: :mod:`.scenarios`); :mod:`.design`
turns it into cells, :mod:`.executors` runs them (serially, in local worker processes, or on
Ray), learning once per learning key (:mod:`.models`), and :mod:`.results` and
:mod:`.figures` keep one record per cell, the table and the figures. :func:`run_sweep`
(:mod:`.runner`) does it all, resumably. The guide: ``docs/sweeps.md``.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .runner import SweepResult, run_sweep, summary
    from .sweep_file import SweepFile, SweepFileError, available_sweeps, load_sweep

# Resolved when first used: importing tpgmm_wbc.sweeps.work (the command line's thread
# settings) must not load numpy.
_EXPORTS = {
    "SweepFile": "sweep_file",
    "SweepFileError": "sweep_file",
    "available_sweeps": "sweep_file",
    "load_sweep": "sweep_file",
    "SweepResult": "runner",
    "run_sweep": "runner",
    "summary": "runner",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> object:
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(import_module(f".{_EXPORTS[name]}", __name__), name)
