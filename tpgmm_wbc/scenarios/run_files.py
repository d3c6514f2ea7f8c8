"""Recorded runs: the executed time series of one experiment, one file per run.

Every scenario writes what it executed to ``<out>/runs/<experiment>.npz`` (see
``docs/runs.md`` for each scenario's files and keys). A run file is an archive of kind
``"run"`` of :mod:`tpgmm_wbc.learning.storage` (``.npz`` without pickles, written
atomically, versioned, checked on load) holding:

* ``time`` (T,), s: the samples' times, strictly increasing;
* any other arrays, each with its samples along the first axis (T, ...);

and a JSON metadata mapping with at least

* ``scenario`` and ``experiment``: non-empty strings;
* ``keys``: one entry per array, no more and no fewer, ``{"shape": [...], "unit": str,
  "frame": str, "description": str}`` (:func:`key`). A shape entry is ``"T"`` (the number of
  samples), another name (a size every key naming it shares, e.g. ``"n"`` for the joints) or
  an integer. An array whose unit is :data:`QUATERNION` holds unit quaternions ``(w, x, y,
  z)`` (norm within :data:`QUATERNION_TOLERANCE` of 1).

The scenarios add their own entries (robot, base mode, tick ``dt`` in s, a push, ...).

:func:`save_run` checks all of this before anything is written and raises the typed input
errors of :mod:`tpgmm_wbc.errors` (:class:`~tpgmm_wbc.errors.ShapeError` naming the key and
its expected shape, :class:`~tpgmm_wbc.errors.QuaternionError`, ...); :func:`load_run` checks
the same on the file read and raises :class:`~tpgmm_wbc.errors.FileFormatError` (a missing,
truncated or foreign file included: see :func:`tpgmm_wbc.learning.storage.read_archive`).
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import FileFormatError, InputError, NonFiniteError, QuaternionError, ShapeError
from ..learning.storage import read_archive, write_archive
from .outputs import RunOutputs, json_value

#: The archive kind of a run file (:data:`tpgmm_wbc.learning.storage.VERSIONS`).
KIND = "run"
#: The folder of the run files inside a scenario's output folder.
FOLDER = "runs"
#: The unit of an array of unit quaternions ``(w, x, y, z)``.
QUATERNION = "unit quaternion (w, x, y, z)"
QUATERNION_TOLERANCE = 1e-6
#: The sample axis's name in a key's shape.
SAMPLES = "T"

PathLike = str | os.PathLike
Arrays = Mapping[str, Any]
Problem = tuple[type[InputError], str, str, str]  # error class, input name, expected, got


def key(shape: Sequence[int | str], unit: str, frame: str = "", description: str = "") -> dict:
    """The metadata entry of one array: its ``shape`` (e.g. ``("T", 3)``), ``unit`` (e.g.
    ``"m"``, :data:`QUATERNION`), ``frame`` (the frame its vectors are expressed in, ``""``
    for scalars) and a ``description``."""
    return {"shape": list(shape), "unit": unit, "frame": frame, "description": description}


#: The entry of ``time``, which every run file holds.
TIME = key((SAMPLES,), "s", "", "time of each sample")


def _describe_shape(spec: Sequence[int | str], sizes: Mapping[str, int]) -> str:
    named = "(" + ", ".join(str(s) for s in spec) + ("," if len(spec) == 1 else "") + ")"
    concrete = [str(sizes[s]) if isinstance(s, str) and s in sizes else str(s) for s in spec]
    known = "(" + ", ".join(concrete) + ("," if len(spec) == 1 else "") + ")"
    return f"shape {named}" + (f" = {known}" if known != named else "")


def _spec_problem(name: str, spec: object) -> Problem | None:
    where = f"metadata['keys'][{name!r}]"
    if not isinstance(spec, Mapping):
        return InputError, where, "a mapping with shape, unit, frame and description", type(spec).__name__
    shape = spec.get("shape")
    if not isinstance(shape, list) or not all(
        (isinstance(s, str) and s) or (isinstance(s, int) and not isinstance(s, bool) and s >= 0) for s in shape
    ):
        return InputError, f"{where}['shape']", "a list of sizes (names such as 'T', or integers >= 0)", repr(shape)
    if not shape or shape[0] != SAMPLES:
        return InputError, f"{where}['shape']", f"the samples {SAMPLES!r} first", repr(shape)
    for field in ("unit", "frame", "description"):
        if not isinstance(spec.get(field, ""), str) or (field == "unit" and field not in spec):
            return InputError, f"{where}[{field!r}]", "a string", repr(spec.get(field))
    return None


def _problems(arrays: Mapping[str, np.ndarray], metadata: object) -> Iterator[Problem]:
    """Every way ``arrays`` and ``metadata`` fail the layout of the module docstring (the
    first is reported)."""
    if not isinstance(metadata, Mapping):
        yield InputError, "metadata", "a mapping", type(metadata).__name__
        return
    for field in ("scenario", "experiment"):
        if not isinstance(metadata.get(field), str) or not metadata[field]:
            yield InputError, f"metadata[{field!r}]", "a non-empty string", repr(metadata.get(field))
    keys = metadata.get("keys")
    if not isinstance(keys, Mapping):
        yield InputError, "metadata['keys']", "a mapping from each array's name to its entry", repr(keys)
        return
    undocumented = sorted(set(arrays) - set(keys))
    if undocumented:
        yield InputError, "metadata['keys']", "an entry for every array", f"none for {undocumented}"
    missing = sorted(set(keys) - set(arrays))
    if missing:
        yield InputError, "arrays", f"every array metadata['keys'] names ({sorted(keys)})", f"no {missing}"
    if "time" not in arrays:
        yield InputError, "arrays", "a 'time' array (T,) s", "none"
        return
    for name, spec in keys.items():
        problem = _spec_problem(name, spec)
        if problem is not None:
            yield problem
            return
    time = arrays["time"]
    if time.ndim != 1:
        yield ShapeError, "time", "shape (T,)", str(time.shape)
        return
    sizes: dict[str, int] = {SAMPLES: len(time)}
    for name, array in arrays.items():
        if array.dtype.kind not in "fiu":
            yield InputError, name, "an array of real numbers", f"dtype {array.dtype}"
            continue
        shape = keys[name]["shape"]
        ok = array.ndim == len(shape)
        for size, spec in zip(array.shape, shape):
            if isinstance(spec, str):
                ok = ok and sizes.setdefault(spec, size) == size
            else:
                ok = ok and size == spec
        if not ok:
            yield ShapeError, name, _describe_shape(shape, sizes), str(array.shape)
        elif keys[name]["unit"] == QUATERNION and array.size:
            norms = np.linalg.norm(array.reshape(-1, array.shape[-1]), axis=1)
            worst = float(np.max(np.abs(norms - 1.0))) if np.isfinite(norms).all() else float("nan")
            if not worst <= QUATERNION_TOLERANCE:
                yield (
                    QuaternionError,
                    name,
                    f"unit quaternions (norm within {QUATERNION_TOLERANCE:g} of 1)",
                    (f"a norm off by {worst:.3g}"),
                )
    if time.dtype.kind in "fiu":
        if not np.isfinite(time).all():
            yield NonFiniteError, "time", "finite times", "NaN or infinity"
        elif (np.diff(time) <= 0).any():
            yield InputError, "time", "strictly increasing times", f"a step of {float(np.diff(time).min()):.3g} s"


def _first(arrays: Mapping[str, np.ndarray], metadata: object) -> Problem | None:
    return next(_problems(arrays, metadata), None)


def save_run(path: PathLike, arrays: Arrays, metadata: Mapping[str, Any]) -> Path:
    """Check a run (module docstring) and write it to ``path`` atomically.

    Args:
        arrays: ``time`` (T,) s and the other arrays (T, ...), array-likes of real numbers.
        metadata: ``scenario``, ``experiment``, ``keys`` (one :func:`key` per array) and
            whatever else describes the run; JSON values (NumPy scalars and arrays are
            converted; tuples come back as lists).

    Returns:
        ``path``.

    Raises:
        InputError: (or its :class:`~tpgmm_wbc.errors.ShapeError`,
            :class:`~tpgmm_wbc.errors.QuaternionError`, :class:`~tpgmm_wbc.errors.NonFiniteError`)
            naming the array or metadata entry and what was expected; nothing is written.
    """
    if not isinstance(arrays, Mapping) or not all(isinstance(name, str) for name in arrays):
        raise InputError("arrays", "a mapping from names to arrays", type(arrays).__name__)
    values = {name: np.asarray(value) for name, value in arrays.items()}
    try:
        plain = json.loads(json.dumps(metadata, default=json_value))
    except (TypeError, ValueError) as exc:
        raise InputError("metadata", "JSON values (strings, numbers, lists, mappings)", str(exc)) from None
    problem = _first(values, plain)
    if problem is not None:
        cls, name, expected, got = problem
        raise cls(name, expected, got)
    return write_archive(path, KIND, values, plain)


def load_run(path: PathLike) -> tuple[dict[str, np.ndarray], dict]:
    """The arrays and metadata of a run file written by :func:`save_run`; a round trip is exact.

    Raises:
        FileFormatError: the file is missing, truncated, not a run file, of a newer version,
            or its arrays disagree with its ``keys`` (the message names the key and the
            expected shape).
    """
    arrays, header = read_archive(path, KIND)
    metadata = header["metadata"]
    problem = _first(arrays, metadata)
    if problem is not None:
        _, name, expected, got = problem
        raise FileFormatError(path, f"{name}: expected {expected}, got {got}")
    return arrays, metadata


def write_runs(outputs: RunOutputs, runs: Mapping[str, tuple[Arrays, Mapping[str, Any]]]) -> dict[str, str]:
    """Save each run ``{experiment: (arrays, metadata)}`` to ``runs/<experiment>.npz`` of a
    scenario's staged outputs; returns ``{experiment: final path}`` for the metrics' ``runs``."""
    out = {}
    for name, (arrays, metadata) in runs.items():
        relative = f"{FOLDER}/{name}.npz"
        save_run(outputs.path(relative), arrays, metadata)
        out[name] = outputs.final(relative)
    return out


__all__ = [
    "FOLDER",
    "KIND",
    "QUATERNION",
    "QUATERNION_TOLERANCE",
    "SAMPLES",
    "TIME",
    "key",
    "load_run",
    "save_run",
    "write_runs",
]
