"""A scenario's output folder is replaced as a whole: a failed or interrupted rerun leaves the
previous run's folder as it was, and a completed rerun leaves only the files its metrics list."""

import errno
import json
import os
import pathlib
from pathlib import Path

import matplotlib.figure
import pytest

from tpgmm_wbc.scenarios import planar_priorities, talos_standing, two_frames


def _files(folder: Path) -> list[str]:
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file())


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {name: (folder / name).read_bytes() for name in _files(folder)}


def _disk_full_write_text(self, *args, **kwargs):
    """Path.write_text on a full disk: the file is opened (truncated), then the write fails."""
    with open(self, "w"):
        pass
    raise OSError(errno.ENOSPC, "No space left on device", str(self))


def _disk_full_savefig(self, *args, **kwargs):
    raise OSError(errno.ENOSPC, "No space left on device")


def _interrupted_savefig(self, *args, **kwargs):
    raise KeyboardInterrupt


@pytest.mark.parametrize(
    "failure",
    [
        ("metrics.json write", pathlib.Path, "write_text", _disk_full_write_text, OSError),
        ("figure write", matplotlib.figure.Figure, "savefig", _disk_full_savefig, OSError),
        ("interrupted", matplotlib.figure.Figure, "savefig", _interrupted_savefig, KeyboardInterrupt),
    ],
    ids=lambda f: f[0],
)
def test_a_failed_rerun_keeps_the_previous_run(failure, tmp_path, monkeypatch):
    _, owner, name, replacement, error = failure
    out = tmp_path / "two_frames"
    first = two_frames.run(out, n_components=4)
    before = _snapshot(out)
    assert json.loads(before["metrics.json"]) == first
    monkeypatch.setattr(owner, name, replacement)
    with pytest.raises(error):
        two_frames.run(out, n_components=3)  # another model: every file would differ
    monkeypatch.undo()
    assert _snapshot(out) == before  # metrics.json, the model and the figure of the first run
    assert os.listdir(tmp_path) == ["two_frames"]  # no staging folder, no half-written folder


def test_a_rerun_without_video_removes_the_old_video(tmp_path):
    out = tmp_path / "talos_standing"
    first = talos_standing.run(out, duration=0.2, video=True)
    with_video = _files(out)
    assert "talos_standing.mp4" in with_video
    second = talos_standing.run(out, duration=0.2)
    assert _files(out) == ["metrics.json", "runs/standing.npz", "talos_standing.png"]
    assert with_video == sorted(first["files"]) and _files(out) == sorted(second["files"])
    assert json.loads((out / "metrics.json").read_text()) == second
    assert Path(second["plot"]) == out / "talos_standing.png"
    assert os.listdir(tmp_path) == ["talos_standing"]


@pytest.fixture
def quick_planar(monkeypatch):
    """At most 100 ticks per weight pair: the files are tested here, not the numbers."""
    monkeypatch.setattr(planar_priorities, "MAX_TICKS", 100)


def test_planar_priorities_writes_the_metrics_it_returns(quick_planar, tmp_path):
    out = tmp_path / "planar"
    metrics = planar_priorities.run(out, pairs=2)
    assert json.loads((out / "metrics.json").read_text()) == metrics
    assert (
        _files(out)
        == sorted(metrics["files"])
        == [
            "fig_6_10_feasible.png",
            "fig_6_9_conflict.png",
            "metrics.json",
            "runs/conflict.npz",
            "runs/feasible.npz",
        ]
    )
    assert all(Path(p).is_file() for p in metrics["figures"])


def test_planar_priorities_without_plots_writes_nothing(quick_planar, tmp_path):
    metrics = planar_priorities.run(tmp_path / "planar", pairs=2, plots=False)
    assert not (tmp_path / "planar").exists() and "figures" not in metrics
