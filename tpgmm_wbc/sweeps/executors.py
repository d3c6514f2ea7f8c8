"""Where a sweep's work runs: in this process, in local worker processes, or on Ray.

Every executor gets the same :class:`Job` list (one per learning key: the learning and the
cells that share it) and calls ``report(cell, outcome)`` in this process as each cell ends
(:mod:`.work`). A learning is done once, before the cells that need it, never per cell:

* :class:`SerialExecutor`: one after the other, here.
* :class:`LocalExecutor` (the default): a ``concurrent.futures.ProcessPoolExecutor`` of
  ``workers`` spawned processes (one thread each, :data:`.work.THREAD_ENV`); a learning is a
  task of the pool, its cells are submitted when it is done and read its model file from the
  sweep's folder.
* :class:`RayExecutor`: Ray tasks (``ray.init(address)``: ``"auto"`` or an address joins a
  running cluster, None starts a local Ray of ``workers`` CPUs). A learning is one task that
  returns the learned folder's bytes; its cells take that object as an argument (Ray's
  object store: no shared disk needed) and each node unpacks it once.

An executor is started (:meth:`start`: the local workers spawned, Ray joined, each worker
importing the scenario) before the driver reads the sweep file, run, and closed
(:meth:`close`; ``abort=True`` after an error or an interrupt stops the workers at once).
A learning that fails fails its cells (their error says so). After an interrupt (Ctrl-C) the
cells reported so far are kept, the running ones are run again by a rerun.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Callable, Iterator
from concurrent import futures
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from ..errors import TpgmmWbcError
from . import models, work
from .design import Cell

Report = Callable[[Cell, dict], None]


class Executor(Protocol):
    """What runs a sweep's jobs (see the module docstring)."""

    def start(self, scenario: str | None) -> None: ...

    def run(self, scenario: str, experiment: str, jobs: list[Job], cells_dir: Path, report: Report) -> None: ...

    def close(self, abort: bool = False) -> None: ...


EXECUTORS = ("serial", "local", "ray")
RAY_MISSING = 'the ray executor needs Ray: pip install "tpgmm-wbc[ray]"'


class ExecutorError(TpgmmWbcError):
    """An executor cannot run (Ray missing or unreachable, a worker process that died)."""


@dataclass
class Job:
    """A learning and the cells that share it.

    Attributes:
        params: the parameters of the learning (any of its cells' full set).
        folder: the learned model's folder (``<out>/models/<learning id>``).
        cells: the cells to run with it.
    """

    params: dict
    folder: Path
    cells: list[Cell]


def _learning_failed(error: str) -> dict:
    return work.failed(f"learning failed: {error}")


class SerialExecutor:
    """Everything in this process, one after the other."""

    def start(self, scenario: str | None) -> None:
        """Nothing to start."""

    def close(self, abort: bool = False) -> None:
        """Nothing to stop."""

    def run(self, scenario: str, experiment: str, jobs: list[Job], cells_dir: Path, report: Report) -> None:
        for job in jobs:
            try:
                model = models.model_file(job.folder) or models.learn_into(
                    job.folder, lambda staging, job=job: work.learn(scenario, job.params, staging)
                )
            except Exception as error:  # noqa: BLE001 - the cells fail with it
                for cell in job.cells:
                    report(cell, _learning_failed(work.one_line(error)))
                continue
            for cell in job.cells:
                report(cell, work.run_cell(scenario, experiment, cell.params, model, str(cells_dir / cell.id)))


# ------------------------------------------------------------------------ local workers
def _learn_task(scenario: str, params: dict, folder: str) -> str:
    """A worker's learning into ``folder`` (complete or absent); the model file."""
    return str(models.learn_into(Path(folder), lambda staging: work.learn(scenario, params, staging)))


def _worker_start(pids, scenario: str | None) -> None:
    """A worker's initializer: one thread per library, Ctrl-C left to the driver (which stops
    the workers), its pid handed to the driver, the scenario imported."""
    work.set_thread_env()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    pids.put(os.getpid())
    work.warm_up(scenario)


@contextmanager
def _environment(values: dict[str, str]) -> Iterator[None]:
    """``os.environ`` updated with ``values`` inside the block (spawned children inherit it
    before they load any library), restored after."""
    saved = {key: os.environ.get(key) for key in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value


class LocalExecutor:
    """A pool of ``workers`` spawned processes on this machine (default: ``os.cpu_count()``).

    :meth:`start` spawns them at once (each imports the scenario while the driver reads and
    checks the sweep file); :meth:`close` shuts them down, or, after an error or an interrupt,
    stops them at once.
    """

    def __init__(self, workers: int | None = None):
        self.workers = workers or os.cpu_count() or 1
        self.pool: futures.ProcessPoolExecutor | None = None
        self._pids = None
        self._env = None

    def start(self, scenario: str | None) -> None:
        import multiprocessing

        context = multiprocessing.get_context("spawn")
        self._pids = context.SimpleQueue()
        # The pool spawns its processes as work is submitted: the one-thread environment
        # stays set until it is shut down.
        self._env = _environment(work.driver_thread_env())
        self._env.__enter__()
        self.pool = futures.ProcessPoolExecutor(
            max_workers=self.workers, mp_context=context, initializer=_worker_start, initargs=(self._pids, scenario)
        )
        for _ in range(self.workers):  # one process spawned per task submitted
            self.pool.submit(os.getpid)

    def close(self, abort: bool = False) -> None:
        if self.pool is None:
            return
        try:
            if abort:
                self.pool.shutdown(wait=False, cancel_futures=True)
                while not self._pids.empty():  # the pool's own processes, which start() spawned
                    try:
                        os.kill(self._pids.get(), signal.SIGTERM)
                    except ProcessLookupError:
                        pass
            else:
                self.pool.shutdown(wait=True)
        finally:
            self.pool = None
            self._env.__exit__(None, None, None)

    def run(self, scenario: str, experiment: str, jobs: list[Job], cells_dir: Path, report: Report) -> None:
        if self.pool is None:
            self.start(scenario)
        self._run(self.pool, scenario, experiment, jobs, cells_dir, report)

    def _run(self, pool, scenario: str, experiment: str, jobs: list[Job], cells_dir: Path, report: Report) -> None:
        pending: dict[futures.Future, tuple[str, object]] = {}

        def submit_cells(job: Job, model: str) -> None:
            for cell in job.cells:
                future = pool.submit(work.run_cell, scenario, experiment, cell.params, model, str(cells_dir / cell.id))
                pending[future] = ("cell", cell)

        for job in jobs:
            model = models.model_file(job.folder)
            if model is not None:
                submit_cells(job, str(model))
            else:
                pending[pool.submit(_learn_task, scenario, job.params, str(job.folder))] = ("learn", job)
        while pending:
            done, _ = futures.wait(pending, return_when=futures.FIRST_COMPLETED)
            for future in done:
                kind, item = pending.pop(future)
                error = future.exception()
                if isinstance(error, futures.process.BrokenProcessPool):
                    raise ExecutorError(f"a worker process died ({error}); rerun to resume the sweep") from error
                if kind == "learn":
                    if error is not None:
                        for cell in item.cells:
                            report(cell, _learning_failed(work.one_line(error)))
                    else:
                        submit_cells(item, future.result())
                elif error is not None:  # run_cell returns failures; this is an interrupt in the worker
                    raise error
                else:
                    report(item, future.result())


# -------------------------------------------------------------------------------- Ray
def _ray_learn(scenario: str, params: dict) -> dict:
    """A Ray task: the learning in a temporary folder, returned as ``{"bundle": {name: bytes}}``
    or ``{"error": text}``."""
    import tempfile

    with tempfile.TemporaryDirectory(prefix="tpgmm-wbc-learn-") as root:
        folder = Path(root) / "model"
        try:
            models.learn_into(folder, lambda staging: work.learn(scenario, params, staging))
        except Exception as error:  # noqa: BLE001 - the cells fail with it
            return {"error": work.one_line(error)}
        return {"bundle": models.pack(folder)}


def _ray_cell(scenario: str, experiment: str, params: dict, learned: dict) -> dict:
    """A Ray task: one cell with the learned bundle (unpacked once per node)."""
    import tempfile

    if "error" in learned:
        return _learning_failed(learned["error"])
    work.set_thread_env()
    model = models.unpack(learned["bundle"])
    with tempfile.TemporaryDirectory(prefix="tpgmm-wbc-cell-") as folder:
        return work.run_cell(scenario, experiment, params, model, folder)


def import_ray():
    """``ray``, or :class:`ExecutorError` naming the extra to install."""
    try:
        import ray
    except ImportError:
        raise ExecutorError(RAY_MISSING) from None
    return ray


class RayExecutor:
    """Ray tasks: on the cluster at ``address`` (``"auto"``: the running one), or, with None, on
    a local Ray of ``workers`` CPUs (default ``os.cpu_count()``). A Ray already initialised in
    this process (e.g. by a caller's ``ray.init``) is used as it is; one started here is shut
    down by :meth:`close`."""

    def __init__(self, address: str | None = None, workers: int | None = None):
        self.address = address
        self.workers = workers
        self.ray = import_ray()
        self.started = False
        self._refs: list = []

    def start(self, scenario: str | None) -> None:
        """Join or start Ray; each CPU's worker starts importing the scenario (while the driver
        reads and checks the sweep file)."""
        ray = self.ray
        if not ray.is_initialized():
            options = {"runtime_env": {"env_vars": dict(work.THREAD_ENV)}, "logging_level": "warning"}
            if self.address is None:
                options |= {"num_cpus": self.workers or os.cpu_count() or 1, "include_dashboard": False}
            try:
                ray.init(address=self.address, **options)
            except ConnectionError as error:
                raise ExecutorError(f"cannot reach the Ray cluster at {self.address!r}: {error}") from None
            self.started = True
        warm_up = ray.remote(num_cpus=1, max_retries=0)(work.warm_up)
        cpus = int(ray.cluster_resources().get("CPU", 1))
        self._refs = [warm_up.remote(scenario) for _ in range(cpus)]

    def close(self, abort: bool = False) -> None:
        ray = self.ray
        if abort and ray.is_initialized():
            for ref in self._refs:
                ray.cancel(ref, force=True)
        self._refs = []
        if self.started:
            ray.shutdown()
            self.started = False

    def run(self, scenario: str, experiment: str, jobs: list[Job], cells_dir: Path, report: Report) -> None:
        if not self.ray.is_initialized():
            self.start(scenario)
        self._run(self.ray, scenario, experiment, jobs, report, self._refs)

    def _run(self, ray, scenario: str, experiment: str, jobs: list[Job], report: Report, refs: list) -> None:
        learn = ray.remote(num_cpus=1, max_retries=0)(_ray_learn)
        cell_task = ray.remote(num_cpus=1, max_retries=0)(_ray_cell)
        pending = {}
        for job in jobs:
            model = models.model_file(job.folder)
            if model is not None:
                learned = ray.put({"bundle": models.pack(job.folder)})
            else:
                learned = learn.remote(scenario, job.params)
                pending[learned] = ("learn", job)
            for cell in job.cells:
                pending[cell_task.remote(scenario, experiment, cell.params, learned)] = ("cell", cell)
        refs.extend(pending)  # cancelled by close(abort=True)
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                kind, item = pending.pop(ref)
                try:
                    result = ray.get(ref)
                except ray.exceptions.RayError as error:  # a task's process died, or Ray lost it
                    raise ExecutorError(f"a Ray task failed ({work.one_line(error)}); rerun to resume") from error
                if kind == "learn":
                    if "bundle" in result:  # kept in the sweep's folder: a rerun does not learn again
                        self._keep(item.folder, result["bundle"])
                else:
                    report(item, result)

    @staticmethod
    def _keep(folder: Path, bundle: models.Bundle) -> None:
        def write(staging: Path) -> Path:
            for name, data in bundle.items():
                if name != models.MARKER:
                    (staging / name).write_bytes(data)
            return staging / models.model_name(bundle)

        if models.model_file(folder) is None:
            models.learn_into(folder, write)


def executor(name: str, workers: int | None = None, ray_address: str | None = None) -> Executor:
    """The executor ``name`` (one of :data:`EXECUTORS`)."""
    if name == "serial":
        return SerialExecutor()
    if name == "local":
        return LocalExecutor(workers)
    if name == "ray":
        return RayExecutor(ray_address, workers)
    from ..errors import InputError

    raise InputError("executor", f"one of {', '.join(EXECUTORS)}", repr(name))


__all__ = [
    "EXECUTORS",
    "Executor",
    "ExecutorError",
    "Job",
    "LocalExecutor",
    "RayExecutor",
    "SerialExecutor",
    "executor",
]
