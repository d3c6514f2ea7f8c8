"""Files of datasets and learned models: versioned, atomic, and checked on load.

A file is a NumPy ``.npz`` archive (``allow_pickle=False``: loading cannot run code)
holding named arrays and a JSON header ``{"format": "tpgmm-wbc", "kind": ...,
"version": ...}``. Writes go to a temporary file in the target folder which then
replaces the target in one ``os.replace``: a crash leaves the old file or the new one,
never half of one. Loading a truncated file, a file of another format or kind, or one
written by a newer format version raises :class:`~tpgmm_wbc.errors.FileFormatError`.
"""

from __future__ import annotations

import json
import os
import tempfile
import zipfile
from pathlib import Path

import numpy as np

from ..errors import FileFormatError, InputError
from .demonstration import Dataset, Demonstration
from .gmm import GMM
from .task_parameters import TaskParameters
from .tpgmm import TPGMM

FORMAT = "tpgmm-wbc"
# Bump when the layout changes; loaders accept every version up to their own.
VERSIONS = {"dataset": 1, "gmm": 1, "tpgmm": 1, "bimanual_recording": 1}
HEADER_KEY = "__header__"

PathLike = str | os.PathLike


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_archive(path: PathLike, kind: str, arrays: dict[str, np.ndarray], metadata: dict | None = None) -> Path:
    """Atomically write ``arrays`` and a header of ``kind`` to ``path`` (``.npz``)."""
    path = Path(path)
    header = {"format": FORMAT, "kind": kind, "version": VERSIONS[kind], "metadata": metadata or {}}
    payload = dict(arrays)
    payload[HEADER_KEY] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(handle, "wb") as stream:
            np.savez(stream, **payload)
            stream.flush()
            os.fsync(stream.fileno())
        # mkstemp creates the file readable by its owner only; give it the usual mode.
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def read_archive(path: PathLike, kind: str) -> tuple[dict[str, np.ndarray], dict]:
    """Read an archive written by :func:`write_archive`; returns ``(arrays, header)``."""
    path = Path(path)
    if not path.is_file():
        raise FileFormatError(path, "no such file")
    try:
        with np.load(path, allow_pickle=False) as archive:
            arrays = {name: archive[name] for name in archive.files}
    except (zipfile.BadZipFile, EOFError, OSError, ValueError, KeyError) as exc:
        raise FileFormatError(path, f"not a readable {FORMAT} file (truncated or foreign): {exc}") from None
    if HEADER_KEY not in arrays:
        raise FileFormatError(path, f"no {FORMAT} header: not a file of this library")
    try:
        header = json.loads(arrays.pop(HEADER_KEY).tobytes().decode())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise FileFormatError(path, f"corrupt header: {exc}") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise FileFormatError(
            path,
            f"header names format {header.get('format') if isinstance(header, dict) else header!r}, "
            f"expected {FORMAT!r}",
        )
    if header.get("kind") != kind:
        raise FileFormatError(path, f"holds a {header.get('kind')!r}, expected a {kind!r}")
    version = header.get("version")
    if not isinstance(version, int) or version < 1:
        raise FileFormatError(path, f"invalid format version {version!r}")
    if version > VERSIONS[kind]:
        raise FileFormatError(
            path, f"format version {version} is newer than this library reads ({VERSIONS[kind]}): upgrade tpgmm-wbc"
        )
    return arrays, header


def _require(arrays: dict[str, np.ndarray], path: PathLike, *names: str) -> list[np.ndarray]:
    missing = [n for n in names if n not in arrays]
    if missing:
        raise FileFormatError(path, f"missing arrays {missing}")
    return [arrays[n] for n in names]


# ---------------------------------------------------------------- models
def save_model(path: PathLike, model: GMM | TPGMM, metadata: dict | None = None) -> Path:
    """Save a :class:`GMM` or :class:`TPGMM` (parameters only; the fit history is not kept)."""
    if isinstance(model, TPGMM):
        arrays = {"priors": model.priors}
        for j, (m, c) in enumerate(zip(model.means, model.covariances)):
            arrays[f"means_{j}"] = m
            arrays[f"covariances_{j}"] = c
        return write_archive(path, "tpgmm", arrays, {"n_frames": model.n_frames, **(metadata or {})})
    if isinstance(model, GMM):
        arrays = {"priors": model.priors, "means": model.means, "covariances": model.covariances}
        return write_archive(path, "gmm", arrays, metadata)
    raise InputError("model", "a GMM or a TPGMM", type(model).__name__)


def load_model(path: PathLike, kind: str = "tpgmm") -> GMM | TPGMM:
    """Load a model saved by :func:`save_model`; ``kind`` is ``"tpgmm"`` or ``"gmm"``."""
    if kind not in ("tpgmm", "gmm"):
        raise InputError("kind", "'tpgmm' or 'gmm'", repr(kind))
    arrays, header = read_archive(path, kind)
    try:
        if kind == "gmm":
            return GMM(*_require(arrays, path, "priors", "means", "covariances"))
        n_frames = header["metadata"].get("n_frames")
        if not isinstance(n_frames, int) or n_frames < 1:
            raise FileFormatError(path, f"invalid n_frames {n_frames!r}")
        means = _require(arrays, path, *[f"means_{j}" for j in range(n_frames)])
        covs = _require(arrays, path, *[f"covariances_{j}" for j in range(n_frames)])
        (priors,) = _require(arrays, path, "priors")
        return TPGMM(priors, means, covs)
    except InputError as exc:
        raise FileFormatError(path, f"inconsistent model arrays: {exc}") from None


# -------------------------------------------------------------- datasets
def save_dataset(path: PathLike, dataset: Dataset) -> Path:
    """Save every demonstration of ``dataset`` with its frames, local data and metadata."""
    if not isinstance(dataset, Dataset):
        raise InputError("dataset", "a Dataset", type(dataset).__name__)
    arrays: dict[str, np.ndarray] = {}
    demos_meta = []
    for m, demo in enumerate(dataset):
        arrays[f"d{m}_time"] = demo.time
        arrays[f"d{m}_data"] = demo.data
        frames_meta = []
        for j, f in enumerate(demo.frames):
            arrays[f"d{m}_f{j}_A"] = f.A
            arrays[f"d{m}_f{j}_b"] = f.b
            given = f.pinv_given
            if given:
                arrays[f"d{m}_f{j}_pinv"] = f.A_pinv
            frames_meta.append({"name": f.name, "pinv_given": given})
        if demo.local is not None:
            for j, x in enumerate(demo.local):
                arrays[f"d{m}_local{j}"] = x
        demos_meta.append({"frames": frames_meta, "has_local": demo.local is not None, "metadata": demo.metadata})
    return write_archive(path, "dataset", arrays, {"dataset": dataset.metadata, "demonstrations": demos_meta})


def load_dataset(path: PathLike) -> Dataset:
    """Load a dataset saved by :func:`save_dataset`; a round trip is exact."""
    arrays, header = read_archive(path, "dataset")
    meta = header.get("metadata", {})
    demos = []
    try:
        for m, dmeta in enumerate(meta["demonstrations"]):
            time, data = _require(arrays, path, f"d{m}_time", f"d{m}_data")
            frames = []
            for j, fmeta in enumerate(dmeta["frames"]):
                A, b = _require(arrays, path, f"d{m}_f{j}_A", f"d{m}_f{j}_b")
                pinv = _require(arrays, path, f"d{m}_f{j}_pinv")[0] if fmeta["pinv_given"] else None
                frames.append(TaskParameters(A, b, pinv, name=fmeta["name"]))
            local = None
            if dmeta["has_local"]:
                local = _require(arrays, path, *[f"d{m}_local{j}" for j in range(len(frames))])
            demos.append(Demonstration(time, data, frames, local, dmeta["metadata"]))
        return Dataset(demos, meta.get("dataset", {}))
    except (KeyError, TypeError) as exc:
        raise FileFormatError(path, f"inconsistent dataset header: missing {exc}") from None
    except InputError as exc:
        raise FileFormatError(path, f"inconsistent dataset arrays: {exc}") from None
