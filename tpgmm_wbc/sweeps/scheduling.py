"""A sweep's work as one queue that the driver and the remote workers take from, one item at a time.

The :class:`Job` list (a learning and the cells that share it) becomes items: each job's
learning, or its cells at once when its model is learned already; a learning done puts its
cells. *Takers* take items in turn (:func:`drive`):

* one thread per remote slot (a local worker process, a Ray CPU), which hands its item to
  its remote and waits for it;
* and, when it computes too, the driver itself, in the calling thread: it runs an item here,
  then reports what the others finished meanwhile, then takes the next one.

Taking one item at a time keeps every taker busy to the end (an item queued behind a busy
taker would leave an idle one waiting). Every outcome is reported in the calling thread
(``report`` writes the record, moves the progress bar, calls ``on_cell``); the driver's own
cell delays the others' reports by at most that cell. An interrupt (Ctrl-C, or ``report``
raising it) stops the queue; the outcomes that came in until then are reported first, so a
rerun only runs the cells that were running.
"""

from __future__ import annotations

import queue
import threading
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from . import work
from .design import Cell

Report = Callable[[Cell, dict], None]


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


@dataclass(frozen=True)
class Learned:
    """A job's learned model, where every taker reads it.

    Attributes:
        path: the model file in the sweep's folder (the driver and local workers read it).
        shared: the same model for remote takers without that folder (Ray: the object holding
            its bundle), or None.
    """

    path: Path
    shared: object = None


class LearningFailed(Exception):
    """A learning raised (``text``: its error's one line): its cells fail with it."""

    def __init__(self, text: str):
        super().__init__(text)
        self.text = text


class Taker(Protocol):
    """What runs an item: here, or by handing it to a remote worker and waiting.

    ``learn`` raises :class:`LearningFailed` for a learning that raises, anything else (a
    worker that died) for a failure of the executor, which stops the sweep; ``cell`` returns
    :func:`.work.run_cell`'s outcome (a failing cell is an outcome, not an exception).
    """

    def learn(self, job: Job) -> Learned: ...

    def cell(self, cell: Cell, learned: Learned) -> dict: ...


def learning_failed(error: str) -> dict:
    """The outcome of a cell whose learning failed with ``error``."""
    return work.failed(f"learning failed: {error}")


_WAKE, _DONE = "wake", "done"  # messages to the driver besides (cell, outcome) and errors


class WorkQueue:
    """The items of a list of jobs (see the module docstring); ``learned(job)`` is the learned
    model of a job learned before the sweep, or None. Thread-safe."""

    def __init__(self, jobs: list[Job], learned: Callable[[Job], Learned | None]):
        self._ready = threading.Condition()
        self._items: deque[tuple] = deque()
        self._learning = 0  # learnings taken and not done
        self.stop = threading.Event()
        #: To the driver: ``(cell, outcome)``, an executor's exception, _WAKE or _DONE.
        self.messages: queue.SimpleQueue = queue.SimpleQueue()
        for job in jobs:
            model = learned(job)
            if model is None:
                self._items.append(("learn", job))
            else:
                self._items.extend(("cell", cell, model) for cell in job.cells)

    def take(self, wait: bool) -> tuple | None:
        """The next item, or None once the sweep is stopped or (``wait``: once every learning
        is done and) nothing is left."""
        with self._ready:
            while wait and not self._items and self._learning and not self.stop.is_set():
                self._ready.wait()
            if self.stop.is_set() or not self._items:
                return None
            item = self._items.popleft()
            self._learning += item[0] == "learn"
            return item

    def pending(self) -> bool:
        """Whether an item is left or a learning (which puts cells) is running."""
        with self._ready:
            return bool(self._items or self._learning)

    def halt(self) -> None:
        """Stop: :meth:`take` returns None from now on."""
        with self._ready:
            self.stop.set()
            self._ready.notify_all()

    def run(self, item: tuple, taker: Taker) -> None:
        """Run ``item`` with ``taker``; its outcomes (or its cells) go where they belong."""
        if item[0] == "cell":
            _, cell, model = item
            self.messages.put((cell, taker.cell(cell, model)))
            return
        job = item[1]
        cells = []
        try:
            learned = taker.learn(job)
            cells = [("cell", cell, learned) for cell in job.cells]
        except LearningFailed as failure:
            for cell in job.cells:
                self.messages.put((cell, learning_failed(failure.text)))
        finally:
            with self._ready:
                self._items.extend(cells)
                self._learning -= 1
                self._ready.notify_all()
            self.messages.put(_WAKE)  # the driver may wait for these cells

    def serve(self, taker: Taker) -> None:
        """A remote slot's thread: items until none is left; an executor's failure stops the
        sweep (the driver raises it)."""
        try:
            while (item := self.take(wait=True)) is not None:
                self.run(item, taker)
        except BaseException as error:  # noqa: BLE001 - raised again in the driver
            if not self.stop.is_set():
                self.messages.put(error)
            self.halt()
        finally:
            self.messages.put(_DONE)


def drive(
    queue_: WorkQueue,
    remote: Taker | None,
    slots: int,
    here: Taker | None,
    report: Report,
    idle: Callable[[], None] | None = None,
) -> None:
    """Run every item of ``queue_`` with ``slots`` threads handing items to ``remote`` and, if
    ``here`` is given, with this thread too; ``report(cell, outcome)`` here as each cell ends.
    ``idle()`` is called once, the first time this thread has nothing to take while a slot
    still runs an item (time to prepare what comes after the cells: the figures' imports).

    Raises:
        whatever a remote slot's thread failed with, or an interrupt (after the queue is
        stopped and the outcomes that came in are reported).
    """
    threads = [threading.Thread(target=queue_.serve, args=(remote,), daemon=True) for _ in range(slots)]
    for thread in threads:
        thread.start()
    serving = slots

    def handle(message) -> None:
        nonlocal serving
        if message is _DONE:
            serving -= 1
        elif isinstance(message, BaseException):
            raise message
        elif message is not _WAKE:
            report(*message)

    try:
        while True:
            while not queue_.messages.empty():
                handle(queue_.messages.get())
            item = queue_.take(wait=False) if here is not None else None
            if item is not None:
                queue_.run(item, here)
            elif serving == 0:  # nothing left to take, and no slot still running an item
                break
            else:
                if idle is not None and (here is None or not queue_.pending()):
                    idle()
                    idle = None
                handle(queue_.messages.get())
    except BaseException:
        queue_.halt()
        _report_arrived(queue_, report)
        raise


def _report_arrived(queue_: WorkQueue, report: Report) -> None:
    """Report the outcomes that came in before an interrupt (a second one stops this)."""
    try:
        while not queue_.messages.empty():
            message = queue_.messages.get()
            if isinstance(message, tuple):
                report(*message)
    except BaseException:  # noqa: BLE001 - the first error is the one raised
        pass


__all__ = ["Job", "Learned", "LearningFailed", "Report", "Taker", "WorkQueue", "drive", "learning_failed"]
