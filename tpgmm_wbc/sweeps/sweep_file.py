"""Sweep files: a design over a scenario's parameters, validated before anything runs.

A sweep file (YAML; the format key by key: ``docs/sweeps.md``)::

    scenario: sweeping             # whose sweep module (tpgmm_wbc.sweeps.scenarios)
    experiment: extrapolate        # what one cell runs
    design: grid                   # grid (cartesian product) or random (samples, seed)
    parameters:                    # swept: a list, {start, stop, num} (grid), {low, high} (random)
      turn_deg: {start: -90, stop: 45, num: 10}
      shift_y_m: [-0.1, 0.0, 0.1]
    fixed: {duration_s: 8.0}       # other values than the scenario's defaults, not swept
    metrics: [area_position_rmse_m, head_to_sweep_point_m]
    figures:
      - {kind: heatmap, x: turn_deg, y: shift_y_m, metric: area_position_rmse_m}

is checked against the scenario's declarations (:mod:`tpgmm_wbc.scenarios.sweepable`): every
problem raises :class:`SweepFileError` naming the file, the key path and what was expected,
e.g. ``sweeps/map.yaml: parameters.turn_deg.num: expected an integer >= 1, got 0``; unknown
keys are refused with the known ones listed. The reading is the task-stack files' own
(:mod:`tpgmm_wbc.control.stack.schema`): safe YAML, no key twice, a bounded size.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..control.stack.schema import MAX_FILE_BYTES, Node, StackFileError, check_size, load_yaml
from ..errors import InputError
from ..resources import sweeps_dir
from ..scenarios.sweepable import Parameter, ScenarioSweep
from .scenarios import SCENARIOS, scenario_sweep

TOP_KEYS = ("scenario", "experiment", "design", "samples", "seed", "parameters", "fixed", "metrics", "figures")
DESIGNS = ("grid", "random")
FIGURE_KINDS = ("heatmap", "curve")
FIGURE_KEYS = {"heatmap": ("kind", "x", "y", "metric"), "curve": ("kind", "x", "metric")}
#: Most cells a sweep file may describe (a typo such as ``num: 1000`` is caught here).
MAX_CELLS = 10_000


class SweepFileError(InputError):
    """A sweep file is malformed.

    Args:
        path: the file (``"<dict>"`` for a sweep given as a mapping).
        key: where in the file, e.g. ``"parameters.turn_deg.num"`` (``"(file)"``: the whole file).
        expected: the expected form, in words.
        got: what was found, in words.
    """

    def __init__(self, path: object, key: str, expected: str, got: str | None = None):
        self.path = path
        self.key = key
        super().__init__(f"{path}: {key}", expected, got)


class _Node(Node):
    """A value of a sweep file: :class:`~tpgmm_wbc.control.stack.schema.Node`'s readers,
    raising :class:`SweepFileError`."""

    def error(self, expected: str, got: str | None = None) -> SweepFileError:
        stack_error = super().error(expected, got)
        return SweepFileError(self.file, self.key, expected, stack_error.got)

    def child(self, name: str | int, value: Any) -> _Node:
        node = super().child(name, value)
        return _Node(node.file, node.key, node.value)


@dataclass(frozen=True)
class Values:
    """Swept values: ``choices`` (a list), ``start, stop, num`` (a grid's evenly spaced values,
    both ends included) or ``low, high`` (a random design's uniform range)."""

    choices: tuple[float, ...] | None = None
    start: float | None = None
    stop: float | None = None
    num: int | None = None
    low: float | None = None
    high: float | None = None


@dataclass(frozen=True)
class Figure:
    """A figure of the results: ``heatmap`` (``x``, ``y``, colour = ``metric``) or ``curve``."""

    kind: str
    x: str
    metric: str
    y: str | None = None


@dataclass(frozen=True)
class SweepFile:
    """A validated sweep file (see the module docstring); ``path`` is where it was read."""

    path: object
    scenario: str
    experiment: str
    design: str
    parameters: dict[str, Values]
    fixed: dict[str, int | float]
    metrics: tuple[str, ...]
    figures: tuple[Figure, ...]
    samples: int | None = None
    seed: int = 0

    @property
    def name(self) -> str:
        """The file's stem (``"<dict>"`` for a mapping): the default output folder's name."""
        return Path(str(self.path)).stem if self.path != "<dict>" else "sweep"

    def module(self) -> ScenarioSweep:
        return scenario_sweep(self.scenario)


def available_sweeps() -> list[str]:
    """Names of the example sweep files (:func:`tpgmm_wbc.resources.sweeps_dir`)."""
    return sorted(p.stem for p in sweeps_dir().glob("*.yaml"))


def _read(source: str | Path | Mapping[str, Any]) -> tuple[object, Any]:
    if isinstance(source, Mapping):
        try:
            check_size(source, "<dict>")
        except StackFileError as error:
            raise SweepFileError(error.path, error.key, error.expected, error.got) from None
        return "<dict>", dict(source)
    path = Path(source)
    if not path.is_file() and path.suffix == "" and (sweeps_dir() / f"{path}.yaml").is_file():
        path = sweeps_dir() / f"{path}.yaml"
    if not path.is_file():
        raise SweepFileError(
            path, "(file)", f"an existing sweep file or one of {', '.join(available_sweeps())}", "no such file"
        )
    size = path.stat().st_size
    if size > MAX_FILE_BYTES:
        raise SweepFileError(path, "(file)", f"a sweep file of at most {MAX_FILE_BYTES} bytes", f"{size} bytes")
    try:
        content = load_yaml(path.read_text(), path)
    except UnicodeDecodeError as exc:
        raise SweepFileError(path, "(file)", "a UTF-8 text file", str(exc)) from None
    except StackFileError as error:
        raise SweepFileError(error.path, error.key, error.expected, error.got) from None
    return path, content


def peek_scenario(source: str | Path | Mapping[str, Any]) -> str | None:
    """The scenario a sweep file names, read without checking anything else (None: no known
    one, or an unreadable file); lets the workers start importing it early."""
    try:
        path, content = _read(source)
    except SweepFileError:
        return None
    scenario = content.get("scenario") if isinstance(content, Mapping) else None
    return scenario if isinstance(scenario, str) and scenario in SCENARIOS else None


def load_sweep(source: str | Path | Mapping[str, Any]) -> SweepFile:
    """Read and validate a sweep file: a YAML file, the name of a shipped one
    (``"sweeping_extrapolation"``, :func:`available_sweeps`), or the content as a mapping.

    Raises:
        SweepFileError: anything malformed, naming the file, the key and the expected form.
    """
    path, content = _read(source)
    top = _Node(path, "", content).mapping(TOP_KEYS, required=("scenario", "experiment", "parameters"))
    scenario = top["scenario"].string(tuple(SCENARIOS))
    module = scenario_sweep(scenario)
    experiment = top["experiment"].string(tuple(module.EXPERIMENTS))
    design = top["design"].string(DESIGNS) if "design" in top else "grid"
    samples, seed = None, 0
    if design == "random":
        if "samples" not in top:
            raise top["design"].child("samples", None).error("a value (required by design: random)", "nothing")
        samples = top["samples"].integer(minimum=1)
        seed = top["seed"].integer() if "seed" in top else 0
        if samples > MAX_CELLS:
            raise top["samples"].error(f"at most {MAX_CELLS} cells (sweep_file.MAX_CELLS)")
    else:
        for key in ("samples", "seed"):
            if key in top:
                raise top[key].error("no value (only a random design has samples and a seed)")
    declared = {p.name: p for p in module.PARAMETERS}
    parameters = _parameters(top["parameters"], declared, experiment, design)
    fixed = _fixed(top.get("fixed"), declared, experiment, parameters)
    if design == "grid":
        cells = 1
        for values in parameters.values():
            cells *= len(values.choices) if values.choices is not None else values.num
        if cells > MAX_CELLS:
            raise top["parameters"].error(f"at most {MAX_CELLS} cells (sweep_file.MAX_CELLS)", f"{cells} cells")
    known_metrics = tuple(m.name for m in module.METRICS[experiment])
    if "metrics" in top:
        metrics = tuple(node.string(known_metrics) for node in top["metrics"].items(minimum=1))
    else:
        metrics = known_metrics
    figures = tuple(_figure(node, parameters, metrics) for node in top["figures"].items()) if "figures" in top else ()
    return SweepFile(path, scenario, experiment, design, parameters, fixed, metrics, figures, samples, seed)


def _parameters(node: _Node, declared: dict[str, Parameter], experiment: str, design: str) -> dict[str, Values]:
    usable = tuple(name for name, p in declared.items() if p.applies_to(experiment))
    entries = node.mapping(usable)
    if not entries:
        raise node.error("at least one swept parameter (one of " + ", ".join(usable) + ")")
    return {name: _values(child, declared[name], design) for name, child in entries.items()}


def _value(node: _Node, parameter: Parameter) -> int | float:
    if not parameter.accepts(node.value):
        raise node.error(parameter.expected())
    return parameter.value(node.value)


def _values(node: _Node, parameter: Parameter, design: str) -> Values:
    if isinstance(node.value, (list, tuple)):
        choices = tuple(_value(item, parameter) for item in node.items(minimum=1))
        if len(set(choices)) != len(choices):
            raise node.error("distinct values", f"{node.value!r}")
        return Values(choices=choices)
    if not isinstance(node.value, Mapping):
        raise node.error(
            "a list of values or " + ("{start, stop, num}" if design == "grid" else "{low, high}"),
        )
    if design == "grid":
        keys = node.mapping(("start", "stop", "num"), required=("start", "stop", "num"))
        start, stop = _value(keys["start"], parameter), _value(keys["stop"], parameter)
        num = keys["num"].integer(minimum=1)
        if num == 1 and start != stop:
            raise keys["num"].error("at least 2 for start != stop")
        if parameter.integer:
            step = (stop - start) / max(num - 1, 1)
            if not float(step).is_integer():
                raise keys["num"].error(f"evenly spaced whole numbers from {start} to {stop}", f"a step of {step}")
        return Values(start=start, stop=stop, num=num)
    keys = node.mapping(("low", "high"), required=("low", "high"))
    low, high = _value(keys["low"], parameter), _value(keys["high"], parameter)
    if high < low:
        raise keys["high"].error(f"at least low ({low})")
    return Values(low=low, high=high)


def _fixed(
    node: _Node | None, declared: dict[str, Parameter], experiment: str, swept: dict[str, Values]
) -> dict[str, int | float]:
    if node is None:
        return {}
    usable = tuple(name for name, p in declared.items() if p.applies_to(experiment))
    fixed = {}
    for name, child in node.mapping(usable).items():
        if name in swept:
            raise child.error("a parameter that is not also swept (parameters." + name + ")", "swept too")
        fixed[name] = _value(child, declared[name])
    return fixed


def _figure(node: _Node, parameters: dict[str, Values], metrics: tuple[str, ...]) -> Figure:
    if not isinstance(node.value, Mapping):
        raise node.error("a mapping with kind, x, metric (and y for a heatmap)")
    kind = node.child("kind", node.value.get("kind")).string(FIGURE_KINDS)
    keys = node.mapping(FIGURE_KEYS[kind], required=FIGURE_KEYS[kind])
    swept = tuple(parameters)
    x = keys["x"].string(swept)
    y = keys["y"].string(swept) if kind == "heatmap" else None
    if y is not None and y == x:
        raise keys["y"].error(f"a swept parameter other than x ({x})")
    metric = keys["metric"].string(metrics)
    return Figure(kind, x, metric, y)


__all__ = [
    "DESIGNS",
    "Figure",
    "SweepFile",
    "SweepFileError",
    "Values",
    "available_sweeps",
    "load_sweep",
    "peek_scenario",
]
