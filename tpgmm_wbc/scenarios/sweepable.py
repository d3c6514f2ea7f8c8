"""What a scenario declares so that it can be swept: its parameters, its metrics, its calls.

A scenario's sweep module (e.g. :mod:`tpgmm_wbc.scenarios.sweeping.sweep`) is a
:class:`ScenarioSweep`: it lists the :class:`Parameter` it takes (name, unit, default, valid
range, whether it changes what is learned) and, per experiment, the :class:`Metric` one cell
reports, and it provides the three calls a sweep makes:

* ``learning_key(params) -> tuple``: the values of the parameters that change the learning
  (cells with the same key share one learned model);
* ``learn(params, folder) -> Path``: demonstrations and learning once, the model saved into
  ``folder`` (any other file the cells need, e.g. the demonstrations, beside it);
* ``run_cell(experiment, params, model_path, folder) -> dict``: one reproduction, the
  metrics ``{metric name: value}``.

The sweep machinery (:mod:`tpgmm_wbc.sweeps`) checks a sweep file against the declarations
before anything runs; the declarations import nothing heavy.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol


@dataclass(frozen=True)
class Parameter:
    """A parameter of a scenario's sweep.

    Attributes:
        name: its key in a sweep file, with the unit as suffix (``turn_deg``).
        unit: in words (``deg``, ``m``, ``N``, ``""`` for a count).
        default: the value a cell takes when the sweep file neither sweeps nor fixes it (the
            scenario's own default).
        low, high: the valid range (inclusive).
        learning: whether it changes what is learned (part of the learning key).
        description: one line for the docs and ``--help``.
        integer: whole numbers only (K, counts, seeds).
        experiments: the experiments it acts on (empty: all).
    """

    name: str
    unit: str
    default: float
    low: float
    high: float
    learning: bool
    description: str
    integer: bool = False
    experiments: tuple[str, ...] = ()

    def applies_to(self, experiment: str) -> bool:
        return not self.experiments or experiment in self.experiments

    def accepts(self, value: object) -> bool:
        """Whether ``value`` is a valid value (a finite number in range; whole if integer)."""
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            return False
        if self.integer and float(value) != int(value):
            return False
        return self.low <= value <= self.high

    def expected(self) -> str:
        """The valid values, in words."""
        kind = "a whole number" if self.integer else "a number"
        unit = f" {self.unit}" if self.unit else ""
        return f"{kind} in [{_number(self.low)}, {_number(self.high)}]{unit}"

    def value(self, value: float) -> int | float:
        """``value`` as the parameter's type (int or float)."""
        return int(value) if self.integer else float(value)


def defaults_of(parameters: Sequence[Parameter]) -> dict[str, int | float]:
    """Every parameter at its default, as its type (a scenario's ``defaults()``)."""
    return {p.name: p.value(p.default) for p in parameters}


def learning_values(parameters: Sequence[Parameter], params: Mapping[str, float]) -> dict[str, int | float]:
    """The values of the learning parameters in ``params``, in ``parameters``' order (a
    scenario's learning key, and what its model files record of their learning)."""
    return {p.name: p.value(params[p.name]) for p in parameters if p.learning}


def _number(value: float) -> str:
    return str(int(value)) if float(value).is_integer() else repr(float(value))


@dataclass(frozen=True)
class Metric:
    """A metric of one cell.

    Attributes:
        name: its column in the results table.
        unit: in words.
        description: what it is and how it is read from the experiment's metrics.
        read: ``read(experiment_metrics) -> float`` (the scenario's own metrics of the run).
    """

    name: str
    unit: str
    description: str
    read: Callable[[Mapping], float]


def at(*path: str) -> Callable[[Mapping], float]:
    """A reader of the number at ``path`` in nested metrics (``at("a", "b")``: ``m["a"]["b"]``)."""

    def read(metrics: Mapping) -> float:
        value = metrics
        for key in path:
            value = value[key]
        return float(value)

    return read


class ScenarioSweep(Protocol):
    """The sweep module of a scenario (see the module docstring)."""

    SCENARIO: str
    EXPERIMENTS: Sequence[str]
    PARAMETERS: Sequence[Parameter]
    METRICS: Mapping[str, Sequence[Metric]]

    def learning_key(self, params: Mapping[str, float]) -> tuple: ...

    def learn(self, params: Mapping[str, float], folder: Path) -> Path: ...

    def run_cell(self, experiment: str, params: Mapping[str, float], model_path: Path, folder: Path) -> dict: ...


__all__ = ["Metric", "Parameter", "ScenarioSweep", "at", "defaults_of", "learning_values"]
