"""Running a sweep: the file validated, the unfinished cells run, the table and figures rebuilt.

:func:`run_sweep` is what ``tpgmm-wbc sweep`` calls. The output folder ``out`` (default
``out/sweeps/<file stem>``) holds ``sweep.json`` (the validated file and its cell ids),
``cells/<id>/metrics.json`` (:mod:`.results`), ``models/<learning id>/`` (:mod:`.models`),
``results.csv`` and ``figures/``. It is resumable: a cell whose ``metrics.json`` exists is
not run again (``retry_failed``: the failed ones are), a learned model is reused, and an
interrupt keeps every cell finished so far (the table is rebuilt, then the interrupt goes on).
"""

from __future__ import annotations

import os
import sys
import threading
import time
from collections import defaultdict
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..scenarios.outputs import write_json
from ..scenarios.progress import is_terminal
from . import design, executors, figures, results, work
from .sweep_file import SweepFile, load_sweep, peek_scenario

#: The file that marks a folder as a sweep's output folder.
SWEEP_RECORD = "sweep.json"
MODELS = "models"


class SweepFolderError(InputError):
    """The output folder holds files of something other than a sweep."""


@dataclass
class SweepResult:
    """What a sweep did: ``out``, the counts of its cells, the table and the figures."""

    out: Path
    cells: int
    ran: int
    ok: int
    failed: int
    wall_time_s: float
    table: Path
    figures: list[Path] = field(default_factory=list)
    failures: dict[str, str] = field(default_factory=dict)


def default_out(sweep: SweepFile) -> Path:
    return Path("out") / "sweeps" / sweep.name


def _prepare(out: Path) -> None:
    """Create ``out``, or check that an existing one is empty or a sweep's folder."""
    if out.exists() and not out.is_dir():
        raise NotADirectoryError(20, "Not a directory", str(out))
    if out.is_dir() and any(out.iterdir()) and not (out / SWEEP_RECORD).is_file():
        raise SweepFolderError(
            "out", f"a new folder, an empty one or the folder of an earlier sweep (with a {SWEEP_RECORD})", str(out)
        )
    out.mkdir(parents=True, exist_ok=True)


def _record_of_file(sweep: SweepFile, cells: list[design.Cell]) -> dict:
    return {
        "file": str(sweep.path),
        "scenario": sweep.scenario,
        "experiment": sweep.experiment,
        "design": sweep.design,
        "samples": sweep.samples,
        "seed": sweep.seed,
        "parameters": {
            name: {k: v for k, v in asdict(values).items() if v is not None}
            for name, values in sweep.parameters.items()
        },
        "fixed": sweep.fixed,
        "metrics": list(sweep.metrics),
        "figures": [asdict(f) for f in sweep.figures],
        "cells": [cell.id for cell in cells],
    }


def _progress(total: int, done: int, enabled: bool):
    """A tqdm bar over the cells on stderr when it is a terminal, else None."""
    if not (enabled and is_terminal(sys.stderr)):
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=done, unit="cell", file=sys.stderr, desc="sweep", mininterval=0.2)


def run_sweep(
    source: str | os.PathLike | Mapping[str, Any],
    out: str | os.PathLike | None = None,
    executor: str = "local",
    workers: int | None = None,
    ray_address: str | None = None,
    retry_failed: bool = False,
    progress: bool = True,
    on_cell: Callable[[dict], None] | None = None,
) -> SweepResult:
    """Run the cells of a sweep file that are not finished in ``out``.

    Args:
        source: a sweep file, the name of a shipped one, or its content as a mapping.
        out: the output folder (default ``out/sweeps/<file stem>``).
        executor: ``serial``, ``local`` (worker processes) or ``ray`` (:mod:`.executors`).
        workers: processes computing, this one included (default ``os.cpu_count()``): local,
            this one and ``workers - 1`` spawned; a local Ray, this one and ``workers - 1`` CPUs.
        ray_address: a Ray cluster's address (``auto``: the running one); implies ``ray``.
        retry_failed: also run the cells whose record says ``failed``.
        progress: a progress bar over the cells on stderr, if it is a terminal.
        on_cell: called with each new record once it is written (in this process).

    Raises:
        SweepFileError: the file is malformed (nothing runs).
        ExecutorError: Ray is missing or unreachable, or a worker process died.
        KeyboardInterrupt: after the table is rebuilt from the cells finished so far.
    """
    start = time.perf_counter()
    if ray_address is not None:
        executor = "ray"
    runner = executors.executor(executor, workers, ray_address)  # Ray missing: before any file is read
    # The workers start (and import the scenario) while this process imports it too, in a
    # thread (ray.init waits on Ray's processes meanwhile), then reads the file.
    scenario = peek_scenario(source)
    importing = threading.Thread(target=_import_quietly, args=(scenario,), daemon=True)
    importing.start()
    try:
        runner.start(scenario)
    finally:
        importing.join()
    try:
        result = _sweep(runner, source, out, retry_failed, progress, on_cell, start)
    except BaseException:
        runner.close(abort=True)
        raise
    runner.close()
    return result


def _import_quietly(scenario: str | None) -> None:
    """Import the scenario's sweep module, ignoring any error (:func:`load_sweep` reports it)."""
    try:
        work.warm_up(scenario)
    except Exception:  # noqa: BLE001 - only a head start
        pass


def _sweep(
    runner: executors.Executor,
    source: str | os.PathLike | Mapping[str, Any],
    out: str | os.PathLike | None,
    retry_failed: bool,
    progress: bool,
    on_cell: Callable[[dict], None] | None,
    start: float,
) -> SweepResult:
    """:func:`run_sweep` once the executor is started."""
    sweep = load_sweep(source)
    all_cells = design.cells(sweep)
    out = Path(out) if out is not None else default_out(sweep)
    _prepare(out)
    write_json(out / SWEEP_RECORD, _record_of_file(sweep, all_cells))
    todo = []
    for cell in all_cells:
        record = results.read_record(out, cell.id)
        if record is None or (retry_failed and record["status"] == "failed"):
            todo.append(cell)
    groups: dict[tuple, list[design.Cell]] = defaultdict(list)
    for cell in todo:
        groups[cell.learning].append(cell)
    jobs = [
        executors.Job(cells[0].params, out / MODELS / design.learning_id(sweep.scenario, key), cells)
        for key, cells in groups.items()
    ]
    bar = _progress(len(all_cells), len(all_cells) - len(todo), progress)
    ran = 0

    def report(cell: design.Cell, outcome: dict) -> None:
        nonlocal ran
        record = {"id": cell.id, "scenario": sweep.scenario, "experiment": sweep.experiment, "parameters": cell.params}
        record |= {key: outcome.get(key) for key in ("status", "metrics", "error", "wall_time_s", "details")}
        results.write_record(out, record)
        ran += 1
        if bar is not None:
            bar.update(1)
        if on_cell is not None:
            on_cell(record)

    parameters = [p.name for p in sweep.module().PARAMETERS]
    try:
        if jobs:
            # the figures' imports (matplotlib) while the driver waits for the workers' last cells
            idle = figures.prepare if sweep.figures else None
            runner.run(sweep.scenario, sweep.experiment, jobs, out / results.CELLS, report, idle)
    finally:
        if bar is not None:
            bar.close()
        table = results.write_table(out, all_cells, parameters, list(sweep.metrics))
    drawn = figures.save_all(out, sweep, all_cells)
    records = [results.read_record(out, cell.id) or {} for cell in all_cells]
    failures = {r["id"]: r.get("error") or "" for r in records if r.get("status") == "failed"}
    return SweepResult(
        out=out,
        cells=len(all_cells),
        ran=ran,
        ok=sum(r.get("status") == "ok" for r in records),
        failed=len(failures),
        wall_time_s=time.perf_counter() - start,
        table=table,
        figures=drawn,
        failures=failures,
    )


def summary(result: SweepResult) -> str:
    """A few lines for the terminal."""
    lines = [
        f"{result.cells} cells: {result.ok} ok, {result.failed} failed ({result.ran} run now, "
        f"{result.cells - result.ran} already finished); {result.wall_time_s:.1f} s"
    ]
    for cell_id, error in list(result.failures.items())[:5]:
        lines.append(f"  failed {cell_id}: {error[:150]}")
    if len(result.failures) > 5:
        lines.append(f"  ... and {len(result.failures) - 5} more failed (results.csv)")
    lines.append(f"table {result.table}")
    lines += [f"figure {path}" for path in result.figures]
    return "\n".join(lines)


__all__ = ["SWEEP_RECORD", "SweepFolderError", "SweepResult", "default_out", "run_sweep", "summary"]
