"""On-disk cache of compiled MuJoCo models.

Compiling a humanoid from its URDF takes about a second (mesh parsing, convex hulls); a
compiled model saved as MuJoCo's binary format (MJB) loads in a tenth of that. An entry is
named by a hash of everything that shapes the model (the caller builds that key from the
URDF text, the definition, scene objects, mesh file stats, library versions and the source
of the code that edits the model), so a changed input never meets a stale entry.

File layout: ``MAGIC``, the 32-byte BLAKE2b digest of the payload, the MJB payload. A
truncated or altered file fails the digest check, is reported with a warning, and rebuilt.
Writes go to a temporary file in the same folder, then ``os.replace``: readers see either
the old entry or the new one, never a half-written file.

The folder is bounded: after each write the least recently used entries (by modification
time, which a hit refreshes) are deleted until the entries total at most ``max_bytes``
(default :data:`DEFAULT_MAX_BYTES`, or ``$TPGMM_WBC_CACHE_MAX_BYTES``). A model larger than
the bound is not stored (with a warning). An entry another process evicts between the
check and the read is a miss, not an error.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import tempfile
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import mujoco

from ..errors import InputError
from .errors import ModelCacheError

#: Environment variable overriding the cache folder.
CACHE_DIR_ENV = "TPGMM_WBC_CACHE_DIR"
#: Environment variable bounding the cache's total size: bytes, or with a suffix K, M or G
#: (KiB, MiB, GiB), e.g. ``256M``.
CACHE_MAX_BYTES_ENV = "TPGMM_WBC_CACHE_MAX_BYTES"
#: Default bound, 512 MiB. Entries are 35 MB (Talos, fixed base), 61 MB (floating base) and
#: 5.5 MB (the planar arm); one full test run compiles 7 models, 256 MB. The bound holds that
#: working set twice (every key changes when the code that edits models changes).
DEFAULT_MAX_BYTES = 512 * 1024**2
MAGIC = b"TPGMM-WBC-MJB-1\n"
_DIGEST_SIZE = 32
_UNITS = {"": 1, "K": 1024, "M": 1024**2, "G": 1024**3}


def cache_dir() -> Path:
    """``$TPGMM_WBC_CACHE_DIR``, else ``$XDG_CACHE_HOME/tpgmm-wbc``, else ``~/.cache/tpgmm-wbc``."""
    override = os.environ.get(CACHE_DIR_ENV)
    if override:
        return Path(override)
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "tpgmm-wbc"


def cache_max_bytes() -> int:
    """``$TPGMM_WBC_CACHE_MAX_BYTES`` (bytes, or with a suffix K, M, G), else :data:`DEFAULT_MAX_BYTES`.

    Raises:
        InputError: the variable is set to something else.
    """
    text = os.environ.get(CACHE_MAX_BYTES_ENV)
    if text is None:
        return DEFAULT_MAX_BYTES
    match = re.fullmatch(r"\s*(\d+)\s*([kKmMgG]?)\s*", text)
    if match is None:
        raise InputError(
            CACHE_MAX_BYTES_ENV, "a number of bytes >= 0, optionally with a suffix K, M or G (e.g. 256M)", repr(text)
        )
    return int(match.group(1)) * _UNITS[match.group(2).upper()]


def cache_key(inputs: dict[str, Any]) -> str:
    """Hex digest of a JSON-serialisable description of a model's inputs (sorted keys)."""
    text = json.dumps(inputs, sort_keys=True, default=str)
    return hashlib.blake2b(text.encode(), digest_size=20).hexdigest()


def _digest(payload: bytes) -> bytes:
    return hashlib.blake2b(payload, digest_size=_DIGEST_SIZE).digest()


def read_entry(path: Path) -> mujoco.MjModel:
    """Load one cache file.

    Raises:
        ModelCacheError: wrong magic, truncated, checksum mismatch or not loadable by MuJoCo.
    """
    try:
        blob = path.read_bytes()
    except FileNotFoundError:
        raise
    except OSError as exc:
        raise ModelCacheError(path, f"cannot be read ({exc})") from None
    header = len(MAGIC) + _DIGEST_SIZE
    if not blob.startswith(MAGIC) or len(blob) <= header:
        raise ModelCacheError(path, "not a tpgmm-wbc model cache file (bad header or truncated)")
    payload = blob[header:]
    if _digest(payload) != blob[len(MAGIC) : header]:
        raise ModelCacheError(path, "checksum mismatch (truncated or altered)")
    try:  # through MuJoCo's virtual file system: no second copy on disk
        return mujoco.MjModel.from_binary_path("model.mjb", {"model.mjb": payload})
    except Exception as exc:  # noqa: BLE001 - any load failure means an unusable entry
        raise ModelCacheError(path, f"MuJoCo cannot load it ({exc})") from None


def write_entry(path: Path, model: mujoco.MjModel) -> None:
    """Save ``model`` to ``path`` atomically (temporary file then ``os.replace``)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=path.parent) as tmp:
        mjb = Path(tmp) / "model.mjb"
        mujoco.mj_saveModel(model, str(mjb), None)
        payload = mjb.read_bytes()
        staged = Path(tmp) / "entry"
        staged.write_bytes(MAGIC + _digest(payload) + payload)
        os.replace(staged, path)


class ModelCache:
    """A folder of compiled models, one file per key, of bounded total size.

    Args:
        directory: the folder; default :func:`cache_dir`.
        enabled: False to always compile (nothing read or written).
        max_bytes: bound on the entries' total size; default :func:`cache_max_bytes`
            (``$TPGMM_WBC_CACHE_MAX_BYTES`` or :data:`DEFAULT_MAX_BYTES`).
    """

    def __init__(self, directory: Path | None = None, enabled: bool = True, max_bytes: int | None = None):
        self.directory = Path(directory) if directory is not None else cache_dir()
        self.enabled = enabled
        if max_bytes is None:  # a disabled cache does not read the variable
            max_bytes = cache_max_bytes() if enabled else DEFAULT_MAX_BYTES
        if not isinstance(max_bytes, int) or isinstance(max_bytes, bool) or max_bytes < 0:
            raise InputError("max_bytes", "a number of bytes >= 0 (an integer)", repr(max_bytes))
        self.max_bytes = max_bytes
        self.last_hit: bool | None = None

    def path_of(self, key: str) -> Path:
        return self.directory / f"{key}.mjb"

    def get_or_compile(self, key: str, compile_model: Callable[[], mujoco.MjModel]) -> mujoco.MjModel:
        """The cached model of ``key``, or ``compile_model()`` (then stored).

        A corrupt entry is never used: it is reported with a warning and replaced.
        """
        if not self.enabled:
            self.last_hit = False
            return compile_model()
        path = self.path_of(key)
        if path.exists():
            try:
                model = read_entry(path)
                self.last_hit = True
                _touch(path)  # most recently used
                return model
            except FileNotFoundError:  # evicted by another process meanwhile: a miss
                pass
            except ModelCacheError as exc:
                warnings.warn(f"ignoring unusable model cache entry: {exc}; recompiling", stacklevel=3)
        model = compile_model()
        self.last_hit = False
        size = len(MAGIC) + _DIGEST_SIZE + mujoco.mj_sizeModel(model)
        if size > self.max_bytes:
            warnings.warn(
                f"model of {size} bytes not cached: larger than the cache bound of {self.max_bytes} bytes "
                f"(ModelCache(max_bytes=...) or ${CACHE_MAX_BYTES_ENV})",
                stacklevel=3,
            )
            return model
        try:
            write_entry(path, model)
            _touch(path)
            self.evict(keep=path)
        except OSError as exc:  # a read-only cache folder must not stop the robot from loading
            warnings.warn(f"cannot write model cache {path}: {exc}", stacklevel=3)
        return model

    def entries(self) -> list[tuple[Path, int, int]]:
        """``(path, bytes, last use in ns)`` of every entry, least recently used first."""
        out = []
        for path in self.directory.glob("*.mjb"):
            try:
                stat = path.stat()
            except FileNotFoundError:  # evicted meanwhile
                continue
            out.append((path, stat.st_size, stat.st_mtime_ns))
        return sorted(out, key=lambda entry: (entry[2], entry[0].name))

    def total_bytes(self) -> int:
        return sum(size for _, size, _ in self.entries())

    def evict(self, keep: Path | None = None) -> list[Path]:
        """Delete the least recently used entries (never ``keep``) until the total is at most
        ``max_bytes``; returns the deleted paths."""
        entries = self.entries()
        total = sum(size for _, size, _ in entries)
        deleted = []
        for path, size, _ in entries:
            if total <= self.max_bytes:
                break
            if path == keep:
                continue
            path.unlink(missing_ok=True)
            total -= size
            deleted.append(path)
        return deleted


_last_touch = 0


def _touch(path: Path) -> None:
    """Mark ``path`` as just used: its modification time, strictly increasing within a process
    (access times are unreliable: many file systems are mounted ``relatime`` or ``noatime``)."""
    global _last_touch
    now = max(time.time_ns(), _last_touch + 1)
    _last_touch = now
    try:
        os.utime(path, ns=(now, now))
    except OSError:  # a read-only cache: the order of use is then that of the writes
        pass
