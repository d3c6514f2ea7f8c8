"""The cells of a sweep: its design turned into one full parameter set per cell.

* ``grid``: the cartesian product of the swept values, the first parameter of the file
  varying slowest; ``{start, stop, num}`` is ``num`` evenly spaced values, both ends included.
* ``random``: ``samples`` cells, each parameter drawn independently (in the file's order,
  from ``numpy.random.default_rng(seed)``): uniformly in ``[low, high]`` (whole numbers for an
  integer parameter, both ends possible) or uniformly among a list's values.

Every cell holds *all* the scenario's parameters: the defaults, overridden by ``fixed``, then
by the swept values. Its id (:func:`cell_id`) is a short hash of the scenario, the experiment
and that full set, so the same cell has the same id in any sweep file.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..scenarios.sweepable import Parameter
from .sweep_file import SweepFile, Values

#: Hex digits of a cell id (48 bits: no collision among millions of cells).
ID_LENGTH = 12


@dataclass(frozen=True)
class Cell:
    """One cell: ``id``, the full ``params`` and the ``learning`` key (cells with the same key
    share one learned model)."""

    id: str
    params: dict[str, int | float]
    learning: tuple


def _hash(value: object) -> str:
    text = json.dumps(value, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:ID_LENGTH]


def cell_id(scenario: str, experiment: str, params: Mapping[str, float]) -> str:
    """A short stable hash of the scenario, the experiment and the full parameter set."""
    return _hash({"scenario": scenario, "experiment": experiment, "parameters": dict(params)})


def learning_id(scenario: str, key: tuple) -> str:
    """A short stable hash of a scenario's learning key (the shared model's folder name)."""
    return _hash({"scenario": scenario, "learning": list(key)})


def _grid_values(values: Values, parameter: Parameter) -> list[int | float]:
    if values.choices is not None:
        return list(values.choices)
    points = np.linspace(values.start, values.stop, values.num)
    return [parameter.value(round(v) if parameter.integer else v) for v in points]


def _draw(values: Values, parameter: Parameter, rng: np.random.Generator) -> int | float:
    if values.choices is not None:
        return values.choices[int(rng.integers(len(values.choices)))]
    if parameter.integer:
        return int(rng.integers(int(values.low), int(values.high) + 1))
    return float(rng.uniform(values.low, values.high))


def swept_values(sweep: SweepFile) -> list[dict[str, int | float]]:
    """The swept parameters' values of each cell, in the design's order."""
    declared = {p.name: p for p in sweep.module().PARAMETERS}
    names = list(sweep.parameters)
    if sweep.design == "grid":
        axes = [_grid_values(sweep.parameters[n], declared[n]) for n in names]
        return [dict(zip(names, combination)) for combination in itertools.product(*axes)]
    rng = np.random.default_rng(sweep.seed)
    return [{n: _draw(sweep.parameters[n], declared[n], rng) for n in names} for _ in range(sweep.samples)]


def cells(sweep: SweepFile) -> list[Cell]:
    """The sweep's cells (duplicates of a random design's lists kept once, first one first)."""
    module = sweep.module()
    base = {p.name: p.value(p.default) for p in module.PARAMETERS} | dict(sweep.fixed)
    out, seen = [], set()
    for values in swept_values(sweep):
        params = base | values
        identifier = cell_id(sweep.scenario, sweep.experiment, params)
        if identifier in seen:
            continue
        seen.add(identifier)
        out.append(Cell(identifier, params, tuple(module.learning_key(params))))
    return out


__all__ = ["ID_LENGTH", "Cell", "cell_id", "cells", "learning_id", "swept_values"]
