"""Which run a path names: a run file, or a scenario's output folder and one of its runs.

A scenario's output folder holds ``metrics.json`` (``"runs": {experiment: path}``, see
``docs/runs.md``) and ``runs/<experiment>.npz``. The folder may have moved since it was
written, so a run is looked up as ``<folder>/runs/<name>.npz``; the order of the metrics'
``runs`` (else the file names' order) decides the default, the first.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import FileFormatError, InputError
from ..scenarios.run_files import FOLDER, load_run

METRICS = "metrics.json"


@dataclass(frozen=True)
class RunSource:
    """One loaded run file.

    Attributes:
        path: the run file.
        name: the run's name (the file's stem).
        arrays: ``time`` (T,) s and the other arrays (T, ...) (:mod:`tpgmm_wbc.scenarios.run_files`).
        metadata: the run's metadata (``scenario``, ``experiment``, ``keys``, ``robot``...).
        metrics: the scenario folder's ``metrics.json`` when there is one, else ``{}``.
        folder: the scenario's output folder (the run file's grandparent when it is in
            ``runs/``), or None.
        others: the names of the folder's other runs.
    """

    path: Path
    name: str
    arrays: dict[str, np.ndarray]
    metadata: dict
    metrics: dict = field(default_factory=dict)
    folder: Path | None = None
    others: tuple[str, ...] = ()


def _metrics(folder: Path) -> dict:
    path = folder / METRICS
    if not path.is_file():
        return {}
    try:
        metrics = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise FileFormatError(path, f"not JSON ({exc})") from None
    if not isinstance(metrics, dict):
        raise FileFormatError(path, "not a JSON object")
    return metrics


def run_names(folder: Path, metrics: dict) -> list[str]:
    """The runs of a scenario folder: the metrics' ``runs`` in order, then any other file."""
    listed = [str(n) for n in metrics.get("runs", {})] if isinstance(metrics.get("runs"), dict) else []
    on_disk = sorted(p.stem for p in (folder / FOLDER).glob("*.npz"))
    return [n for n in listed if n in on_disk] + [n for n in on_disk if n not in listed]


def open_run(path: str | Path, run: str | None = None, option: str = "--run") -> RunSource:
    """Load the run ``path`` names.

    Args:
        path: a run file (``.../runs/<experiment>.npz``) or a scenario's output folder.
        run: with a folder, the run's name (default: the first, see the module docstring);
            with a file, None or the file's own name.
        option: the command line's name of ``run`` in the errors (``--ghost-run``).

    Raises:
        InputError: ``path`` does not exist, holds no run, or ``run`` is not one of its runs
            (the message lists them).
        FileFormatError: the file is not a run file, is of another format version, or is
            malformed (:func:`~tpgmm_wbc.scenarios.run_files.load_run`).
    """
    path = Path(path)
    if path.is_dir():
        folder = path
        metrics = _metrics(folder)
        names = run_names(folder, metrics)
        if not names:
            raise InputError("PATH", f"a run file or a scenario folder with {FOLDER}/*.npz", f"{path} holds no run")
        name = run if run is not None else names[0]
        if name not in names:
            raise InputError(option, f"one of {', '.join(names)}", repr(name))
        file = folder / FOLDER / f"{name}.npz"
    elif path.is_file():
        file, name = path, path.stem
        if run is not None and run != name:
            raise InputError(option, f"none with a run file, or its own name {name!r}", repr(run))
        folder = path.parent.parent if path.parent.name == FOLDER else None
        metrics = _metrics(folder) if folder is not None else {}
        names = run_names(folder, metrics) if folder is not None else [name]
    else:
        raise InputError("PATH", "a run file or a scenario's output folder", f"{path}, which does not exist")
    arrays, metadata = load_run(file)
    return RunSource(file, name, arrays, metadata, metrics, folder, tuple(n for n in names if n != name))


__all__ = ["METRICS", "RunSource", "open_run", "run_names"]
