"""Where a sweep's work runs: in this process, in local worker processes, or on Ray.

Every executor gets the same :class:`Job` list (one per learning key: the learning and the
cells that share it) and calls ``report(cell, outcome)`` in this process as each cell ends
(:mod:`.work`). A learning is done once, before the cells that need it, never per cell. The
work is one queue (:mod:`.scheduling`) that the driver (this process) and the workers take
from, one item at a time, so that every one of them computes until the last cell:

* :class:`SerialExecutor`: the driver alone.
* :class:`LocalExecutor` (the default): ``workers`` processes compute, the driver and a
  ``concurrent.futures.ProcessPoolExecutor`` of ``workers - 1`` spawned ones (one thread
  each, :data:`.work.THREAD_ENV`); the driver is a worker that needs no start (it imported
  the scenario anyway) and computes while the spawned ones start. A learned model is read
  from the sweep's folder.
* :class:`RayExecutor`: Ray tasks (``ray.init(address)``: ``"auto"`` or an address joins a
  running cluster, None starts a local Ray). A local Ray started here gets ``workers - 1``
  CPUs and the driver computes too; on a cluster joined (or a Ray the caller started) the
  driver only drives: its CPUs are the cluster's already. A learning is one task that
  returns the learned folder's bytes; its cells take that object as an argument (Ray's
  object store: no shared disk needed) and each node unpacks it once.

An executor is started (:meth:`start`: the local workers spawned, Ray joined, each worker
importing the scenario) before the driver reads the sweep file, run, and closed
(:meth:`close`; ``abort=True`` after an error or an interrupt stops the workers at once);
``run``'s ``idle()`` is called once when the driver first waits for the workers' last items.
A learning that fails fails its cells (their error says so). After an interrupt (Ctrl-C) the
cells reported so far are kept, the running ones are run again by a rerun.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Iterator
from concurrent import futures
from contextlib import contextmanager
from pathlib import Path
from typing import Protocol

from ..errors import TpgmmWbcError
from . import models, work
from .design import Cell
from .scheduling import Job, Learned, LearningFailed, Report, WorkQueue, drive


class Executor(Protocol):
    """What runs a sweep's jobs (see the module docstring)."""

    def start(self, scenario: str | None) -> None: ...

    def run(
        self, scenario: str, experiment: str, jobs: list[Job], cells_dir: Path, report: Report, idle=None
    ) -> None: ...

    def close(self, abort: bool = False) -> None: ...


EXECUTORS = ("serial", "local", "ray")
RAY_MISSING = 'the ray executor needs Ray: pip install "tpgmm-wbc[ray]"'
#: Ray's setting of its workers' niceness (its default: 15).
RAY_NICENESS = "RAY_worker_niceness"


class ExecutorError(TpgmmWbcError):
    """An executor cannot run (Ray missing or unreachable, a worker process that died)."""


def _learned_before(job: Job) -> Learned | None:
    """The model a job's folder holds already (a rerun's), or None."""
    model = models.model_file(job.folder)
    return None if model is None else Learned(model)


class _Here:
    """The driver as a taker: learning and cells in this process (the serial executor's way),
    ``share(folder)`` making a model it learned readable by the remote takers."""

    def __init__(self, scenario: str, experiment: str, cells_dir: Path, share=None):
        self.scenario, self.experiment, self.cells_dir, self.share = scenario, experiment, cells_dir, share

    def learn(self, job: Job) -> Learned:
        try:
            model = models.learn_into(job.folder, lambda staging: work.learn(self.scenario, job.params, staging))
        except Exception as error:  # noqa: BLE001 - the cells fail with it
            raise LearningFailed(work.one_line(error)) from error
        return Learned(model, None if self.share is None else self.share(job.folder))

    def cell(self, cell: Cell, learned: Learned) -> dict:
        return work.run_cell(self.scenario, self.experiment, cell.params, learned.path, str(self.cells_dir / cell.id))


class SerialExecutor:
    """Everything in this process, one after the other."""

    def start(self, scenario: str | None) -> None:
        """Nothing to start."""

    def close(self, abort: bool = False) -> None:
        """Nothing to stop."""

    def run(self, scenario: str, experiment: str, jobs: list[Job], cells_dir: Path, report: Report, idle=None) -> None:
        drive(WorkQueue(jobs, _learned_before), None, 0, _Here(scenario, experiment, cells_dir), report, idle)


# ------------------------------------------------------------------------ local workers
def _learn_task(scenario: str, params: dict, folder: str) -> str | dict:
    """A worker's learning into ``folder`` (complete or absent): the model file, or
    ``{"error": text}``."""
    try:
        return str(models.learn_into(Path(folder), lambda staging: work.learn(scenario, params, staging)))
    except Exception as error:  # noqa: BLE001 - the cells fail with it
        return {"error": work.one_line(error)}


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


def _result(future: futures.Future):
    """A pool task's result; a worker that died is an :class:`ExecutorError`."""
    try:
        return future.result()
    except futures.process.BrokenProcessPool as error:
        raise ExecutorError(f"a worker process died ({error}); rerun to resume the sweep") from error


class _Pool:
    """A local worker process as a taker (a pool task at a time)."""

    def __init__(self, pool: futures.ProcessPoolExecutor, scenario: str, experiment: str, cells_dir: Path):
        self.pool, self.scenario, self.experiment, self.cells_dir = pool, scenario, experiment, cells_dir

    def learn(self, job: Job) -> Learned:
        model = _result(self.pool.submit(_learn_task, self.scenario, job.params, str(job.folder)))
        if isinstance(model, dict):
            raise LearningFailed(model["error"])
        return Learned(Path(model))

    def cell(self, cell: Cell, learned: Learned) -> dict:
        task = (self.scenario, self.experiment, cell.params, str(learned.path), str(self.cells_dir / cell.id))
        return _result(self.pool.submit(work.run_cell, *task))


class LocalExecutor:
    """``workers`` processes computing on this machine (default: ``os.cpu_count()``): the
    driver and a pool of ``workers - 1`` spawned ones.

    :meth:`start` spawns them at once (each imports the scenario while the driver imports it
    too and reads and checks the sweep file); :meth:`close` shuts them down, or, after an
    error or an interrupt, stops them at once.
    """

    def __init__(self, workers: int | None = None):
        self.workers = workers or os.cpu_count() or 1
        self.pool: futures.ProcessPoolExecutor | None = None
        self._pids = None
        self._env = None

    def start(self, scenario: str | None) -> None:
        import multiprocessing

        if self.pool is not None or self.workers == 1:  # one worker: the driver alone
            return
        context = multiprocessing.get_context("spawn")
        self._pids = context.SimpleQueue()
        # The pool spawns its processes as work is submitted: the one-thread environment
        # stays set until it is shut down.
        self._env = _environment(work.driver_thread_env())
        self._env.__enter__()
        spawned = self.workers - 1
        self.pool = futures.ProcessPoolExecutor(
            max_workers=spawned, mp_context=context, initializer=_worker_start, initargs=(self._pids, scenario)
        )
        for _ in range(spawned):  # one process spawned per task submitted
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

    def run(self, scenario: str, experiment: str, jobs: list[Job], cells_dir: Path, report: Report, idle=None) -> None:
        self.start(scenario)
        slots = self.workers - 1
        remote = _Pool(self.pool, scenario, experiment, cells_dir) if slots else None
        drive(WorkQueue(jobs, _learned_before), remote, slots, _Here(scenario, experiment, cells_dir), report, idle)
        if self.pool is not None:  # the workers exit while the driver writes the table and figures
            self.pool.shutdown(wait=False)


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


def _keep(folder: Path, bundle: models.Bundle) -> Path:
    """A learned bundle written into the sweep's ``folder`` (a rerun does not learn again, the
    driver reads it); the model file."""

    def write(staging: Path) -> Path:
        for name, data in bundle.items():
            if name != models.MARKER:
                (staging / name).write_bytes(data)
        return staging / models.model_name(bundle)

    return models.model_file(folder) or models.learn_into(folder, write)


class _Stopped(Exception):
    """The sweep stopped while a taker waited for its task."""


class _RayTasks:
    """A Ray CPU as a taker (a task at a time); the tasks in flight are listed in ``refs`` (to
    be cancelled at an abort), the wait ends when ``stop`` is set."""

    def __init__(self, ray, scenario: str, experiment: str, refs: list, stop):
        self.ray, self.scenario, self.experiment, self.refs, self.stop = ray, scenario, experiment, refs, stop
        self._learn = ray.remote(num_cpus=1, max_retries=0)(_ray_learn)
        self._cell = ray.remote(num_cpus=1, max_retries=0)(_ray_cell)

    def _get(self, ref):
        ray = self.ray
        self.refs.append(ref)
        while not ray.wait([ref], timeout=0.5)[0]:
            if self.stop.is_set():
                raise _Stopped  # this taker's thread ends
        try:
            return ray.get(ref)
        except ray.exceptions.RayError as error:  # a task's process died, or Ray lost it
            raise ExecutorError(f"a Ray task failed ({work.one_line(error)}); rerun to resume") from error

    def learn(self, job: Job) -> Learned:
        ref = self._learn.remote(self.scenario, job.params)
        result = self._get(ref)
        if "error" in result:
            raise LearningFailed(result["error"])
        return Learned(_keep(job.folder, result["bundle"]), ref)

    def cell(self, cell: Cell, learned: Learned) -> dict:
        return self._get(self._cell.remote(self.scenario, self.experiment, cell.params, learned.shared))


class RayExecutor:
    """Ray tasks: on the cluster at ``address`` (``"auto"``: the running one), or, with None, on
    a local Ray started here. ``workers`` (default ``os.cpu_count()``) processes then compute:
    the driver and a Ray of ``workers - 1`` CPUs (one worker: a Ray of 1 CPU, the driver only
    drives). A Ray already initialised in this process (e.g. by a caller's ``ray.init``) is
    used as it is, as a cluster joined: the driver only drives. One started here is shut down
    by :meth:`close`."""

    def __init__(self, address: str | None = None, workers: int | None = None):
        self.address = address
        self.workers = workers or os.cpu_count() or 1
        self.ray = import_ray()
        self.started = False
        self._refs: list = []

    @property
    def driver_computes(self) -> bool:
        """Whether the driver runs cells too: on a local Ray it started, with two workers or more."""
        return self.started and self.address is None and self.workers > 1

    def start(self, scenario: str | None) -> None:
        """Join or start Ray; each CPU's worker starts importing the scenario (while the driver
        imports it too and reads and checks the sweep file)."""
        ray = self.ray
        if ray.is_initialized():
            return
        options = {"logging_level": "warning"}
        env = work.driver_thread_env()
        if self.address is None:
            options |= {"num_cpus": max(self.workers - 1, 1), "include_dashboard": False}
            # Ray's workers run at niceness 15 by default; the sweep's compute as local workers
            # do, beside the driver (on a busy machine they would otherwise get little CPU).
            env[RAY_NICENESS] = "0"
        with _environment(env):
            # A local Ray's processes inherit this environment: complete, its prestarted
            # workers are one-thread already. A runtime environment would make Ray start
            # other workers for it (about 2 s more before the first task here).
            if self.address is not None or any(os.environ.get(k) != v for k, v in work.THREAD_ENV.items()):
                options["runtime_env"] = {"env_vars": dict(work.THREAD_ENV)}
            try:
                ray.init(address=self.address, **options)
            except ConnectionError as error:
                raise ExecutorError(f"cannot reach the Ray cluster at {self.address!r}: {error}") from None
        self.started = True
        warm_up = ray.remote(num_cpus=1, max_retries=0)(work.warm_up)
        self._refs = [warm_up.remote(scenario) for _ in range(self._cpus())]

    def _cpus(self) -> int:
        return int(self.ray.cluster_resources().get("CPU", 1))

    def close(self, abort: bool = False) -> None:
        ray = self.ray
        if abort and ray.is_initialized():
            for ref in self._refs:
                ray.cancel(ref, force=True)
        self._refs = []
        if self.started:
            ray.shutdown()
            self.started = False

    def run(self, scenario: str, experiment: str, jobs: list[Job], cells_dir: Path, report: Report, idle=None) -> None:
        ray = self.ray
        self.start(scenario)

        def learned_before(job: Job) -> Learned | None:
            model = models.model_file(job.folder)
            return None if model is None else Learned(model, ray.put({"bundle": models.pack(job.folder)}))

        queue_ = WorkQueue(jobs, learned_before)
        remote = _RayTasks(ray, scenario, experiment, self._refs, queue_.stop)
        here = None
        if self.driver_computes:
            here = _Here(scenario, experiment, cells_dir, lambda folder: ray.put({"bundle": models.pack(folder)}))
        drive(queue_, remote, self._cpus(), here, report, idle)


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
