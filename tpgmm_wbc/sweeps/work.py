"""The two units of work of a sweep, as every executor runs them: a learning and a cell.

Both are plain functions of picklable arguments (a worker process or a Ray task imports this
module and calls them). :func:`run_cell` never raises for a failing cell: an exception of the
scenario (an unreachable area, a QP that fails, anything) becomes a ``failed`` record with
its error, so the sweep goes on; an interrupt (``KeyboardInterrupt``) does stop it.

A worker's numerical libraries run on one thread (:data:`THREAD_ENV`, set before they load):
the workers are the parallelism, and one thread per process keeps a cell's arithmetic the
same in any executor.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Mapping
from pathlib import Path

#: Environment of the worker processes: one thread for BLAS, OpenMP and numba.
THREAD_ENV = {
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "NUMBA_NUM_THREADS": "1",
    "VECLIB_MAXIMUM_THREADS": "1",
}
#: Characters of an error message kept in a record.
MAX_ERROR = 2000

OK, FAILED = "ok", "failed"


def one_line(error: BaseException) -> str:
    """``Type: message`` of an exception on one line (at most :data:`MAX_ERROR` characters)."""
    text = " ".join(line.strip() for line in str(error).splitlines() if line.strip())
    text = f"{type(error).__name__}: {text}" if text else type(error).__name__
    return text[:MAX_ERROR]


def set_thread_env() -> None:
    """Set :data:`THREAD_ENV` in this process (a worker's initializer)."""
    os.environ.update(THREAD_ENV)


def driver_thread_env() -> dict[str, str]:
    """:data:`THREAD_ENV` for the process that runs a sweep (the command, or a program or
    test calling it): without ``NUMBA_NUM_THREADS`` once numba is imported here. numba reads
    that variable again at every compilation and raises once its threads run with another
    count; the workers, fresh processes, get it in their initializer."""
    if "numba" in sys.modules:
        return {key: value for key, value in THREAD_ENV.items() if key != "NUMBA_NUM_THREADS"}
    return dict(THREAD_ENV)


def warm_up(scenario: str | None) -> None:
    """Import the sweep module of ``scenario`` (None: nothing), so that a worker's first cell
    does not wait for it."""
    if scenario is not None:
        from .scenarios import scenario_sweep

        scenario_sweep(scenario)


def learn(scenario: str, params: Mapping[str, float], folder: str | os.PathLike) -> Path:
    """The scenario's learning for ``params`` into ``folder`` (created); returns the model file.

    Raises:
        whatever the scenario's learning raises (the sweep then fails the cells that need it).
    """
    from .scenarios import scenario_sweep

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    return Path(scenario_sweep(scenario).learn(dict(params), folder))


def run_cell(
    scenario: str, experiment: str, params: Mapping[str, float], model_path: str | os.PathLike, folder: str
) -> dict:
    """One cell with the learned model ``model_path``, ``folder`` its scratch folder; returns
    its outcome: ``status`` (``ok``/``failed``), ``metrics``, ``details``, ``error`` (None or the
    exception's one line) and ``wall_time_s``."""
    from .scenarios import scenario_sweep

    start = time.perf_counter()
    try:
        Path(folder).mkdir(parents=True, exist_ok=True)
        result = scenario_sweep(scenario).run_cell(dict(params), Path(model_path), Path(folder), experiment=experiment)
        outcome = {"status": OK, "metrics": result["metrics"], "details": result.get("details", {}), "error": None}
    except Exception as error:  # noqa: BLE001 - any failure of the cell is its result
        outcome = failed(one_line(error))
    outcome["wall_time_s"] = time.perf_counter() - start
    return outcome


def failed(error: str) -> dict:
    """The outcome of a cell that failed with ``error`` (without a wall time)."""
    return {"status": FAILED, "metrics": {}, "details": {}, "error": error}


__all__ = [
    "FAILED",
    "OK",
    "THREAD_ENV",
    "driver_thread_env",
    "failed",
    "learn",
    "one_line",
    "run_cell",
    "set_thread_env",
    "warm_up",
]
