"""The work queue that the driver and the workers take from (tpgmm_wbc.sweeps.scheduling), with
takers that record what they ran: every cell is run once and reported once in the calling
thread, a learning runs before its cells (whoever takes it), a learning that fails in a worker
fails its cells, and an executor's failure in a worker's thread is raised in the driver."""

import threading
import time
from pathlib import Path

import pytest

from tpgmm_wbc.sweeps.design import Cell
from tpgmm_wbc.sweeps.scheduling import Job, Learned, LearningFailed, WorkQueue, drive


class Taker:
    """Runs items by name: learning ``key`` gives the model ``/models/<key>``; a cell's outcome
    names the taker and the model it got; what each ran, in order, in ``ran`` and in the shared
    ``log``. ``fail``: the keys whose learning raises; ``broken``: every cell raises."""

    def __init__(self, name: str, log: list, fail=(), broken: bool = False):
        self.name, self.log, self.fail, self.broken = name, log, set(fail), broken
        self.ran: list[str] = []

    def _ran(self, item: str) -> None:
        self.ran.append(item)
        self.log.append(item)

    def learn(self, job: Job) -> Learned:
        key = job.params["key"]
        time.sleep(0.005)
        self._ran(f"learn {key}")
        if key in self.fail:
            raise LearningFailed(f"DegenerateDataError: {key}")
        return Learned(Path("/models") / key)

    def cell(self, cell: Cell, learned: Learned) -> dict:
        if self.broken:
            raise RuntimeError("a worker process died")
        time.sleep(0.005)
        self._ran(cell.id)
        return {"status": "ok", "metrics": {"taker": self.name, "model": str(learned.path)}, "error": None}


def _jobs(keys: dict[str, int]) -> list[Job]:
    return [
        Job({"key": key}, Path("/models") / key, [Cell(f"{key}{i}", {"key": key}, (key,)) for i in range(n)])
        for key, n in keys.items()
    ]


def _drive(jobs, remote, slots, here, learned=lambda job: None):
    reported = []

    def report(cell, outcome):
        assert threading.current_thread() is threading.main_thread()
        reported.append((cell.id, outcome))

    drive(WorkQueue(jobs, learned), remote, slots, here, report)
    return dict(reported), len(reported)


def test_every_cell_runs_once_after_its_learning_with_the_driver_and_two_slots():
    log = []
    here, remote = Taker("here", log), Taker("remote", log)
    jobs = _jobs({"a": 6, "b": 5, "c": 1})
    outcomes, count = _drive(jobs, remote, 2, here)
    cells = [cell.id for job in jobs for cell in job.cells]
    assert count == len(cells) and sorted(outcomes) == sorted(cells)  # reported once each
    assert sorted(log) == sorted(cells + ["learn a", "learn b", "learn c"])  # run once each
    for cell_id, outcome in outcomes.items():
        assert outcome["metrics"]["model"] == f"/models/{cell_id[0]}"
        assert log.index(f"learn {cell_id[0]}") < log.index(cell_id)  # after its learning
    assert {o["metrics"]["taker"] for o in outcomes.values()} == {"here", "remote"}  # both computed


def test_a_learned_model_is_not_learned_again_and_the_driver_alone_runs_everything():
    here = Taker("here", [])
    outcomes, count = _drive(_jobs({"a": 3}), None, 0, here, learned=lambda job: Learned(Path("/kept")))
    assert count == 3 and here.ran == ["a0", "a1", "a2"]
    assert {o["metrics"]["model"] for o in outcomes.values()} == {"/kept"}


def test_a_learning_that_fails_in_a_worker_fails_its_cells_and_the_others_run():
    # the driver does not compute: the worker's slots take both learnings
    remote = Taker("remote", [], fail={"a"})
    outcomes, count = _drive(_jobs({"a": 2, "b": 2}), remote, 2, None)
    assert count == 4
    for cell_id in ("a0", "a1"):
        assert outcomes[cell_id]["status"] == "failed" and outcomes[cell_id]["metrics"] == {}
        assert outcomes[cell_id]["error"] == "learning failed: DegenerateDataError: a"
    assert all(outcomes[c]["status"] == "ok" for c in ("b0", "b1"))
    assert "a0" not in remote.ran and "a1" not in remote.ran


def test_a_workers_failure_is_raised_in_the_driver_and_stops_the_queue():
    here, remote = Taker("here", []), Taker("remote", [], broken=True)
    with pytest.raises(RuntimeError, match="a worker process died"):
        _drive(_jobs({"a": 20}), remote, 1, here, learned=lambda job: Learned(Path("/kept")))
    assert len(here.ran) < 20  # the driver stopped taking cells
