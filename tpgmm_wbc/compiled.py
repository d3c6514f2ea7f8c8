"""Compiled kernels: numba's decorator with the project's flags, and a cache that cannot go stale.

Every per-tick kernel of the package is decorated with :func:`kernel` (``numba.njit`` with
``cache=True, nogil=True``; no fastmath, so that NaN and infinity checks hold, except a kernel
that asks for the contraction of ``a * b + c`` into fused multiply-adds alone, as the product
kernel does). numba's own cache checks only the source file of the function it compiled, so
a kernel that calls a kernel of another module (``objective_kernels`` calls ``se3_kernels``)
would keep running its old machine code after that other module changed. The cache therefore
lives in a folder keyed by the size and modification time of every module that uses numba
(:func:`cache_folder`): any edit of any kernel module starts a fresh cache, compiled on first
use (tens of seconds for all kernels) and loaded from disk afterwards.

The folder is ``$XDG_CACHE_HOME/tpgmm-wbc/numba/<key>`` (``~/.cache`` without
``XDG_CACHE_HOME``); making a new one removes the folders of other keys not written to for a
week (a cache takes a few MB).
A ``NUMBA_CACHE_DIR`` set by the user is respected as it is; a cache folder
that cannot be created leaves numba's default (``__pycache__`` beside each module).
"""

from __future__ import annotations

import hashlib
import math
import os
import re
import shutil
import time
from collections.abc import Callable
from functools import lru_cache
from pathlib import Path
from typing import Any

import numba

_PACKAGE = Path(__file__).resolve().parent
_MARKERS = re.compile(r"\bnumba\b|import kernel\b")
#: s after which another key's cache folder is removed when a new one is made (7 days).
STALE_AFTER = 7 * 24 * 3600.0


def kernel_sources(package: Path = _PACKAGE) -> list[Path]:
    """The package's modules with compiled kernels (they use numba or :func:`kernel`), sorted."""
    return sorted(p for p in package.rglob("*.py") if _MARKERS.search(p.read_text(encoding="utf-8")))


def cache_key(sources: list[Path]) -> str:
    """A short hash of each source's name, size and modification time (ns): an upgrade of the
    package rewrites them all, an edit changes one."""
    digest = hashlib.sha1()
    for path in sources:
        stat = path.stat()
        digest.update(f"{path.name}:{stat.st_size}:{stat.st_mtime_ns};".encode())
    return digest.hexdigest()[:16]


@lru_cache(maxsize=1)
def cache_folder() -> str | None:
    """The kernels' cache folder (created), or None where numba's default is kept."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    folder = base / "tpgmm-wbc" / "numba" / cache_key(kernel_sources())
    try:
        if not folder.exists():
            folder.mkdir(parents=True)
            _remove_stale(folder.parent, keep=folder)
    except OSError:
        return None
    return str(folder) if os.access(folder, os.W_OK) else None


def _remove_stale(parent: Path, keep: Path, age: float = STALE_AFTER) -> None:
    """Remove the other keys' folders not written to for ``age`` s (each compile writes into
    its key's folder; a checkout whose folder was removed compiles again)."""
    now = time.time()
    for other in parent.iterdir():
        if other != keep and other.is_dir() and now - other.stat().st_mtime > age:
            shutil.rmtree(other, ignore_errors=True)


def kernel(function: Callable[..., Any] | None = None, **options: Any) -> Any:
    """``numba.njit(cache=True, nogil=True, **options)`` with the cache in :func:`cache_folder`.

    Use as ``@kernel`` or ``@kernel(inline="always")``. numba fixes a function's cache folder
    when it is decorated, so the folder is set for the decoration only (other numba users of
    the process keep theirs).
    """

    def decorate(fn: Callable[..., Any]) -> Any:
        folder = cache_folder()
        previous = numba.config.CACHE_DIR
        if folder is not None:
            numba.config.CACHE_DIR = folder
        try:
            return numba.njit(cache=True, nogil=True, **options)(fn)
        finally:
            numba.config.CACHE_DIR = previous

    return decorate if function is None else decorate(function)


def free_cores(load: Callable[[], tuple[float, float, float]] | None = None, cores: int | None = None) -> int:
    """Cores that a parallel kernel may use without waiting: numba's thread count, less the
    cores busy with other work by the 1-minute load average (which counts the calling
    thread itself as one): ``round(cores + 1 - load)``, between 1 and numba's threads.

    Args:
        load: returns the 1-, 5- and 15-minute load averages (default ``os.getloadavg``).
        cores: the cores to share (default numba's thread count, ``NUMBA_NUM_THREADS``).

    A parallel call lasts as long as its slowest thread, so a thread that waits for a busy
    core holds up the whole call: on this project's 2-core machine two threads were 1.7x
    faster than one on free cores, and slower under other work. Where the load average is
    not available (not a Unix), 1.
    """
    cores = numba.config.NUMBA_NUM_THREADS if cores is None else cores
    try:
        busy = (load or os.getloadavg)()[0]
    except (OSError, AttributeError):
        return 1
    return min(cores, max(1, math.floor(cores + 1.5 - busy)))
