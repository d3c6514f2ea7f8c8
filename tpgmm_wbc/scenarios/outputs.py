"""A run's output folder, replaced as a whole: complete and consistent, or as it was.

A scenario writes its files into a staging folder, a hidden sibling of the output folder (on
the same file system: ``tempfile.mkdtemp(dir=out.parent)``), and commits them with its
metrics::

    with RunOutputs(out_dir) as outputs:
        save_model(outputs.path("model.npz"), model)
        figure.savefig(outputs.path("figure.png"))
        metrics["figures"] = [outputs.final("figure.png")]
        outputs.commit(metrics)

:meth:`RunOutputs.commit` lists the staged files in ``metrics["files"]`` (paths relative to
the folder, ``metrics.json`` included), writes ``metrics.json`` last (itself atomically: a
temporary file, flushed to disk, then ``os.replace``), then swaps the folders: the old output
folder is moved aside, the staging folder moved in, the old one deleted. An error or an
interrupt before the swap removes the staging folder and leaves the old output folder as it
was; a completed rerun leaves only its own files (the figures of experiments not rerun go
with the old folder).

The folder replaced must hold nothing the run would lose: it is replaced if it is empty, if it
holds a ``metrics.json`` (the folder of an earlier run), or if the new run rewrites every file
in it; otherwise :class:`OutputFolderError` is raised and nothing is changed. (A mistaken
``--out .`` or ``--out ~`` does not delete a home folder.)
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from ..errors import InputError
from ..learning.storage import atomic_write, fsync, umask

#: The metrics file, written last, on success only.
METRICS = "metrics.json"


class OutputFolderError(InputError):
    """The output folder cannot be replaced without losing files no run wrote (or it holds the
    working directory)."""


def json_value(value: object) -> object:
    """NumPy scalars and arrays as JSON values (``json.dumps(..., default=json_value)``);
    a :class:`TypeError` for anything else."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


def write_json(path: str | os.PathLike, value: Any, default: Callable[[Any], Any] | None = None) -> Path:
    """Write ``value`` as JSON to ``path`` atomically: a failure leaves the old file (or none),
    never an empty or half-written one."""
    text = json.dumps(value, indent=2, default=default) + "\n"  # before any file is touched
    return atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def _entries(folder: Path) -> list[str]:
    """Every file (or link, or empty folder) under ``folder``, relative, sorted."""
    found = []
    for root, dirs, files in os.walk(folder):
        base = Path(root)
        found += [(base / f).relative_to(folder).as_posix() for f in files]
        found += [(base / d).relative_to(folder).as_posix() for d in dirs if (base / d).is_symlink()]
        if not dirs and not files and base != folder:
            found.append(base.relative_to(folder).as_posix() + "/")
    return sorted(found)


class RunOutputs:
    """The staged outputs of one run into ``out_dir`` (see the module docstring).

    Args:
        out_dir: the output folder; created (with its parents) or replaced on commit. A
            symbolic link to a folder is followed: its target is replaced, the link kept.

    Raises:
        OutputFolderError: ``out_dir`` is empty, a file system root, or holds the working
            directory.
        OSError: the staging folder cannot be created (e.g. ``NotADirectoryError`` when a
            parent is a file, ``PermissionError``).
    """

    def __init__(self, out_dir: str | os.PathLike):
        if not str(out_dir):
            raise OutputFolderError("out_dir", "a folder", "an empty path")
        self.out = Path(out_dir)
        self.target = self.out.resolve() if self.out.is_symlink() else self.out.absolute()
        if self.target.parent == self.target:
            raise OutputFolderError("out_dir", "a folder below a file system root", repr(str(out_dir)))
        cwd = Path.cwd().resolve()
        if cwd == self.target.resolve() or self.target.resolve() in cwd.parents:
            raise OutputFolderError("out_dir", "a folder that does not hold the working directory", repr(str(out_dir)))
        self.staging: Path | None = None
        self.committed = False

    # -- context ---------------------------------------------------------------------------
    def __enter__(self) -> RunOutputs:
        if os.path.lexists(self.target) and not self.target.is_dir():
            raise NotADirectoryError(errno.ENOTDIR, "Not a directory", str(self.out))
        for folder in self.target.parents:  # the nearest existing parent must be a folder
            if os.path.lexists(folder):
                if not folder.is_dir():
                    raise NotADirectoryError(errno.ENOTDIR, "Not a directory", str(folder))
                break
        self.target.parent.mkdir(parents=True, exist_ok=True)
        self.staging = Path(tempfile.mkdtemp(dir=self.target.parent, prefix=f".{self.target.name}.", suffix=".partial"))
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.discard()

    def discard(self) -> None:
        """Remove the staging folder (a run that failed, or was not committed)."""
        if self.staging is not None and not self.committed:
            shutil.rmtree(self.staging, ignore_errors=True)

    # -- paths -----------------------------------------------------------------------------
    @property
    def folder(self) -> Path:
        """The staging folder: where the run writes now."""
        if self.staging is None:
            raise RuntimeError("RunOutputs is used outside its `with` block")
        return self.staging

    def path(self, name: str | os.PathLike) -> Path:
        """Where to write the output ``name`` (relative to the output folder) now: in the
        staging folder, its parent folders created."""
        path = self.folder / name
        path.parent.mkdir(parents=True, exist_ok=True)
        return path

    def final(self, path: str | os.PathLike) -> str:
        """The path an output will have once committed (``out_dir / name``), for the metrics;
        ``path`` is relative to the output folder or a path inside the staging folder."""
        path = Path(path)
        if path.is_absolute():
            path = path.relative_to(self.folder)
        return str(self.out / path)

    # -- commit ----------------------------------------------------------------------------
    def commit(self, metrics: dict, default: Callable[[Any], Any] | None = None) -> dict:
        """List the staged files in ``metrics["files"]``, write ``metrics.json`` last, and
        replace the output folder with the staging folder. Returns ``metrics``."""
        staging = self.folder
        files = [name for name in _entries(staging) if name != METRICS and not name.endswith("/")]
        metrics["files"] = sorted([*files, METRICS])
        for name in files:
            if (staging / name).is_file():
                fsync(staging / name)
        write_json(staging / METRICS, metrics, default=default)
        os.chmod(staging, 0o777 & ~umask())  # mkdtemp makes it private to its owner
        self._replace(set(metrics["files"]))
        self.committed = True
        return metrics

    def _replace(self, new_files: set[str]) -> None:
        target, staging = self.target, self.folder
        if not os.path.lexists(target):
            os.rename(staging, target)
            return
        if not target.is_dir():
            raise NotADirectoryError(errno.ENOTDIR, "Not a directory", str(self.out))
        old = _entries(target)
        if old and METRICS not in old:
            lost = [name for name in old if name not in new_files]
            if lost:
                shown = ", ".join(lost[:5]) + (f" and {len(lost) - 5} more" if len(lost) > 5 else "")
                raise OutputFolderError(
                    "out_dir",
                    "a new folder, an empty one or the output folder of an earlier run (with a metrics.json)",
                    f"{self.out} holding files this run does not write ({shown}); choose another folder or remove them",
                )
        aside = Path(tempfile.mkdtemp(dir=target.parent, prefix=f".{target.name}.", suffix=".old"))
        os.rename(target, aside)  # onto the empty folder mkdtemp reserved
        try:
            os.rename(staging, target)
        except BaseException:
            os.rename(aside, target)
            raise
        shutil.rmtree(aside, ignore_errors=True)


__all__ = ["METRICS", "OutputFolderError", "RunOutputs", "json_value", "write_json"]
