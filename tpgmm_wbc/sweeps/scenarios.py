"""The scenarios that can be swept: name -> their sweep module, imported when first used."""

from __future__ import annotations

from importlib import import_module

from ..scenarios.sweepable import ScenarioSweep

#: Scenario name -> its sweep module (a :class:`~tpgmm_wbc.scenarios.sweepable.ScenarioSweep`).
SCENARIOS = {
    "sweeping": "tpgmm_wbc.scenarios.sweeping.sweep",
    "priorities": "tpgmm_wbc.scenarios.priorities_sweep",
    "shaking": "tpgmm_wbc.scenarios.shaking.sweep",
}


def scenario_sweep(name: str) -> ScenarioSweep:
    """The sweep module of scenario ``name`` (one of :data:`SCENARIOS`)."""
    return import_module(SCENARIOS[name])


__all__ = ["SCENARIOS", "scenario_sweep"]
