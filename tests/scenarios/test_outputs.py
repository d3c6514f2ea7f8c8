"""RunOutputs: a run's files are staged beside the output folder and replace it as a whole,
metrics.json last; a failure at any step leaves the old folder as it was."""

import json
import os
from pathlib import Path

import pytest

from tpgmm_wbc.errors import InputError
from tpgmm_wbc.scenarios import outputs as outputs_module
from tpgmm_wbc.scenarios.outputs import METRICS, OutputFolderError, RunOutputs, write_json


def _tree(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _old_run(folder: Path) -> dict[str, bytes]:
    (folder / "sub").mkdir(parents=True)
    (folder / "old_figure.png").write_bytes(b"old figure")
    (folder / "sub" / "data.npz").write_bytes(b"old data")
    (folder / METRICS).write_text('{"old": true}')
    return _tree(folder)


def test_nothing_appears_before_the_commit_and_everything_after(tmp_path):
    out = tmp_path / "out"
    with RunOutputs(out) as run:
        run.path("sub/data.npz").write_bytes(b"new data")
        run.path("figure.png").write_bytes(b"figure")
        assert not out.exists() and run.folder.parent == tmp_path
        metrics = run.commit({"value": 1, "figures": [run.final("figure.png")]})
    assert metrics["files"] == ["figure.png", METRICS, "sub/data.npz"]
    assert json.loads((out / METRICS).read_text()) == metrics
    assert metrics["figures"] == [str(out / "figure.png")]
    assert _tree(out) == {"figure.png": b"figure", METRICS: (out / METRICS).read_bytes(), "sub/data.npz": b"new data"}
    assert os.listdir(tmp_path) == ["out"]
    assert (out.stat().st_mode & 0o777) == 0o777 & ~_umask()
    assert ((out / METRICS).stat().st_mode & 0o777) == 0o666 & ~_umask()


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_a_rerun_replaces_the_whole_folder(tmp_path):
    out = tmp_path / "out"
    _old_run(out)
    with RunOutputs(out) as run:
        run.path("figure.png").write_bytes(b"new")
        run.commit({})
    assert sorted(_tree(out)) == ["figure.png", METRICS]
    assert os.listdir(tmp_path) == ["out"]


@pytest.mark.parametrize("failure", ["during the run", "metrics.json", "moving the new folder in"])
def test_a_failure_leaves_the_old_folder(failure, tmp_path, monkeypatch):
    out = tmp_path / "out"
    before = _old_run(out)
    if failure == "metrics.json":
        monkeypatch.setattr(outputs_module.os, "replace", _fail)
    if failure == "moving the new folder in":
        renames = []
        real = os.rename

        def rename(source, destination):
            renames.append(source)
            if len(renames) == 2:  # the first moves the old folder aside
                raise OSError(28, "No space left on device")
            return real(source, destination)

        monkeypatch.setattr(outputs_module.os, "rename", rename)
    with pytest.raises(OSError):
        with RunOutputs(out) as run:
            run.path("figure.png").write_bytes(b"new")
            if failure == "during the run":
                raise OSError(28, "No space left on device")
            run.commit({"new": True})
    monkeypatch.undo()
    assert _tree(out) == before
    assert os.listdir(tmp_path) == ["out"]


def _fail(*args, **kwargs):
    raise OSError(28, "No space left on device")


def test_an_interrupt_leaves_the_old_folder(tmp_path):
    out = tmp_path / "out"
    before = _old_run(out)
    with pytest.raises(KeyboardInterrupt):
        with RunOutputs(out) as run:
            run.path("figure.png").write_bytes(b"half")
            raise KeyboardInterrupt
    assert _tree(out) == before and os.listdir(tmp_path) == ["out"]


def test_a_folder_with_files_no_run_wrote_is_not_replaced(tmp_path):
    out = tmp_path / "notes"
    out.mkdir()
    (out / "thesis.tex").write_text("precious")
    with pytest.raises(OutputFolderError, match="thesis.tex"):
        with RunOutputs(out) as run:
            run.path("figure.png").write_bytes(b"new")
            run.commit({})
    assert _tree(out) == {"thesis.tex": b"precious"} and os.listdir(tmp_path) == ["notes"]
    assert issubclass(OutputFolderError, InputError)


def test_a_folder_whose_files_the_run_rewrites_is_replaced(tmp_path):
    """E.g. docs/controller: the committed figures of planar_priorities, without metrics.json."""
    out = tmp_path / "docs"
    out.mkdir()
    (out / "figure.png").write_bytes(b"old")
    with RunOutputs(out) as run:
        run.path("figure.png").write_bytes(b"new")
        run.commit({})
    assert (out / "figure.png").read_bytes() == b"new"


def test_an_empty_path_a_root_or_the_working_directory_are_refused(tmp_path, monkeypatch):
    with pytest.raises(OutputFolderError):
        RunOutputs("")
    with pytest.raises(OutputFolderError):
        RunOutputs("/")
    monkeypatch.chdir(tmp_path)
    for folder in (".", tmp_path, tmp_path.parent):
        with pytest.raises(OutputFolderError, match="working directory"):
            RunOutputs(folder)


def test_a_path_under_a_file_is_not_a_directory(tmp_path):
    (tmp_path / "file").write_text("")
    with pytest.raises(NotADirectoryError, match="file"):
        with RunOutputs(tmp_path / "file" / "sub" / "out"):
            pass
    with pytest.raises(NotADirectoryError):
        with RunOutputs(tmp_path / "file"):
            pass
    assert os.listdir(tmp_path) == ["file"]


def test_a_symbolic_link_to_the_folder_is_kept(tmp_path):
    real = tmp_path / "real"
    _old_run(real)
    link = tmp_path / "link"
    link.symlink_to(real)
    with RunOutputs(link) as run:
        run.path("figure.png").write_bytes(b"new")
        metrics = run.commit({"figures": [run.final("figure.png")]})
    assert link.is_symlink() and sorted(_tree(real)) == ["figure.png", METRICS]
    assert metrics["figures"] == [str(link / "figure.png")]


def test_write_json_keeps_the_old_file_when_serialising_or_writing_fails(tmp_path, monkeypatch):
    path = tmp_path / METRICS
    path.write_text('{"old": 1}')
    with pytest.raises(TypeError):
        write_json(path, {"value": object()})
    monkeypatch.setattr(outputs_module.os, "replace", _fail)
    with pytest.raises(OSError):
        write_json(path, {"new": 1})
    assert path.read_text() == '{"old": 1}' and os.listdir(tmp_path) == [METRICS]
