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
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import mujoco

from .errors import ModelCacheError

#: Environment variable overriding the cache folder.
CACHE_DIR_ENV = "TPGMM_WBC_CACHE_DIR"
MAGIC = b"TPGMM-WBC-MJB-1\n"
_DIGEST_SIZE = 32


def cache_dir() -> Path:
    """``$TPGMM_WBC_CACHE_DIR``, else ``$XDG_CACHE_HOME/tpgmm-wbc``, else ``~/.cache/tpgmm-wbc``."""
    override = os.environ.get(CACHE_DIR_ENV)
    if override:
        return Path(override)
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "tpgmm-wbc"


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
    blob = path.read_bytes()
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
    """A folder of compiled models, one file per key.

    Args:
        directory: the folder; default :func:`cache_dir`.
        enabled: False to always compile (nothing read or written).
    """

    def __init__(self, directory: Path | None = None, enabled: bool = True):
        self.directory = Path(directory) if directory is not None else cache_dir()
        self.enabled = enabled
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
                return model
            except ModelCacheError as exc:
                warnings.warn(f"ignoring unusable model cache entry: {exc}; recompiling", stacklevel=3)
        model = compile_model()
        self.last_hit = False
        try:
            write_entry(path, model)
        except OSError as exc:  # a read-only cache folder must not stop the robot from loading
            warnings.warn(f"cannot write model cache {path}: {exc}", stacklevel=3)
        return model
