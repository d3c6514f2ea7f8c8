"""Files of datasets and learned models: versioned, atomic, and checked on load.

A file is a NumPy ``.npz`` archive (``allow_pickle=False``: loading cannot run code)
holding named arrays and a JSON header ``{"format": "tpgmm-wbc", "kind": ...,
"version": ..., "metadata": {...}}``. Writes go to a temporary file in the target folder
which then replaces the target in one ``os.replace``: a crash leaves the old file or the
new one, never half of one.

Loading checks everything before any of it is used, and every problem raises
:class:`~tpgmm_wbc.errors.FileFormatError` naming the file and what was expected: a
missing file, one that is not a zip archive (a single ``.npy`` array, text, a pickle), a
truncated one, one of another format or kind or of a newer format version, a header
without a ``metadata`` mapping or with values of the wrong type (``true`` is not an
integer), arrays that are not real numbers (object arrays are never loaded), and arrays
that disagree with the header: a model's header states its structure (``n_frames``,
``n_components`` and the local ``dims``; files written before these were recorded state
``n_frames`` only) and the file must hold exactly the arrays of that structure, no fewer
and no more.
"""

from __future__ import annotations

import json
import os
import tempfile
import zipfile
import zlib
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path

import numpy as np

from ..errors import FileFormatError, InputError
from .demonstration import Dataset, Demonstration
from .gmm import GMM
from .task_parameters import TaskParameters
from .tpgmm import TPGMM

FORMAT = "tpgmm-wbc"
# Bump when the layout changes; loaders accept every version up to their own.
VERSIONS = {"dataset": 1, "gmm": 1, "tpgmm": 1, "bimanual_recording": 1, "run": 1, "aligned_demonstrations": 1}
HEADER_KEY = "__header__"
#: Keys of a model's header metadata that save_model writes from the model itself.
STRUCTURE_KEYS = {"tpgmm": ("n_frames", "n_components", "dims"), "gmm": ("n_components", "dim")}

PathLike = str | os.PathLike

# First bytes of a zip archive (with members, or empty) and of a single .npy array.
_ZIP_MAGIC = (b"PK\x03\x04", b"PK\x05\x06")
_NPY_MAGIC = b"\x93NUMPY"
_EXPECTED = f"expected a {FORMAT} .npz archive"


def umask() -> int:
    """The process's file-mode creation mask (read without changing it)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


def fsync(path: PathLike) -> None:
    """Flush a written file's data to disk."""
    with open(path, "rb") as stream:
        os.fsync(stream.fileno())


def atomic_write(path: PathLike, write: Callable[[Path], object]) -> Path:
    """Write a file atomically: ``write(tmp)`` fills a temporary file beside ``path``, which
    is flushed to disk and then replaces ``path`` in one ``os.replace``. A failure leaves
    the old file (or none), never an empty or half-written one."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(handle)
    tmp = Path(name)
    try:
        write(tmp)
        fsync(tmp)
        # mkstemp creates the file readable by its owner only; give it the usual mode.
        os.chmod(tmp, 0o666 & ~umask())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def write_archive(path: PathLike, kind: str, arrays: dict[str, np.ndarray], metadata: dict | None = None) -> Path:
    """Atomically write ``arrays`` and a header of ``kind`` to ``path`` (``.npz``)."""
    header = {"format": FORMAT, "kind": kind, "version": VERSIONS[kind], "metadata": metadata or {}}
    payload = dict(arrays)
    payload[HEADER_KEY] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)

    def write(tmp: Path) -> None:
        with open(tmp, "wb") as stream:  # a file object: np.savez would append .npz to a name
            np.savez(stream, **payload)

    return atomic_write(path, write)


def _describe(value: object) -> str:
    text = json.dumps(value) if isinstance(value, (bool, int, float, str, type(None))) else type(value).__name__
    return text if len(text) < 60 else text[:57] + "..."


def _read_members(path: Path) -> dict[str, np.ndarray]:
    """Every member of the archive as an array; numpy's own errors never reach the caller."""
    with open(path, "rb") as stream:
        start = stream.read(len(_NPY_MAGIC))
    if start.startswith(_NPY_MAGIC):
        raise FileFormatError(path, f"a single NumPy array (.npy format), {_EXPECTED}")
    if not start.startswith(_ZIP_MAGIC):
        what = "an empty file" if not start else f"starts with {start!r}, not a zip archive"
        raise FileFormatError(path, f"not a readable {FORMAT} file ({what}), {_EXPECTED}")
    arrays: dict[str, np.ndarray] = {}
    try:
        with np.load(path, allow_pickle=False) as archive:
            for name in archive.files:
                try:
                    value = archive[name]
                except ValueError as exc:
                    if "pickle" in str(exc):  # an object array: never written by this library
                        raise FileFormatError(
                            path, f"array {name!r} holds Python objects, {_EXPECTED} of numeric arrays"
                        ) from None
                    raise
                if not isinstance(value, np.ndarray):  # a member that is not .npy data
                    raise FileFormatError(path, f"member {name!r} is not a NumPy array, {_EXPECTED}")
                arrays[name] = value
    except FileFormatError:
        raise
    except (zipfile.BadZipFile, EOFError, OSError, ValueError, KeyError, zlib.error, NotImplementedError) as exc:
        raise FileFormatError(
            path, f"not a readable {FORMAT} file (truncated or foreign: {exc}), {_EXPECTED}"
        ) from None
    except RuntimeError as exc:  # e.g. an encrypted member
        raise FileFormatError(path, f"not a readable {FORMAT} file ({exc}), {_EXPECTED}") from None
    return arrays


def _integer(value: object, where: str, path: PathLike, minimum: int = 0) -> int:
    """``value`` if it is an integer >= minimum (JSON ``true`` is not an integer)."""
    if not isinstance(value, int) or isinstance(value, bool) or value < minimum:
        raise FileFormatError(path, f"header {where}: expected an integer >= {minimum}, got {_describe(value)}")
    return value


def read_archive(path: PathLike, kind: str) -> tuple[dict[str, np.ndarray], dict]:
    """Read an archive written by :func:`write_archive`; returns ``(arrays, header)``.

    The header is checked: format, kind, version (an integer, not newer than this library
    reads) and ``metadata`` (a mapping, always present).
    """
    path = Path(path)
    if not path.is_file():
        raise FileFormatError(path, "no such file")
    arrays = _read_members(path)
    if HEADER_KEY not in arrays:
        raise FileFormatError(path, f"no {FORMAT} header: not a file of this library")
    try:
        header = json.loads(arrays.pop(HEADER_KEY).tobytes().decode())
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise FileFormatError(path, f"corrupt header: {exc}") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise FileFormatError(
            path,
            f"header names format {_describe(header.get('format')) if isinstance(header, dict) else _describe(header)}"
            f", expected {FORMAT!r}",
        )
    if header.get("kind") != kind:
        raise FileFormatError(path, f"holds a {header.get('kind')!r}, expected a {kind!r}")
    version = header.get("version")
    if not isinstance(version, int) or isinstance(version, bool) or version < 1:
        raise FileFormatError(path, f"invalid format version: expected an integer >= 1, got {_describe(version)}")
    if version > VERSIONS[kind]:
        raise FileFormatError(
            path, f"format version {version} is newer than this library reads ({VERSIONS[kind]}): upgrade tpgmm-wbc"
        )
    if "metadata" not in header:
        raise FileFormatError(path, "header has no 'metadata': expected a mapping (every tpgmm-wbc file has one)")
    if not isinstance(header["metadata"], dict):
        raise FileFormatError(path, f"header metadata: expected a mapping, got {_describe(header['metadata'])}")
    return arrays, header


def require_arrays(
    arrays: Mapping[str, np.ndarray], path: PathLike, names: Iterable[str], exact: bool = False, why: str = ""
) -> list[np.ndarray]:
    """The arrays ``names`` (in order), each of real numbers; ``exact``: no other array may
    be present (``why`` says what decided the names, for the message)."""
    names = list(names)
    missing = [n for n in names if n not in arrays]
    if missing:
        raise FileFormatError(path, f"missing arrays {missing}" + (f" ({why})" if why else ""))
    if exact:
        extra = sorted(set(arrays) - set(names))
        if extra:
            raise FileFormatError(path, f"arrays {extra} that the header does not name" + (f" ({why})" if why else ""))
    out = []
    for name in names:
        array = arrays[name]
        if array.dtype.kind not in "fiu":
            raise FileFormatError(path, f"array {name!r}: expected real numbers, got dtype {array.dtype}")
        out.append(array)
    return out


def _require(arrays: dict[str, np.ndarray], path: PathLike, *names: str) -> list[np.ndarray]:
    return require_arrays(arrays, path, names)


# ---------------------------------------------------------------- models
def _structure(model: GMM | TPGMM) -> dict:
    if isinstance(model, TPGMM):
        return {"n_frames": model.n_frames, "n_components": model.n_components, "dims": list(model.local_dims)}
    return {"n_components": model.n_components, "dim": model.dim}


def save_model(path: PathLike, model: GMM | TPGMM, metadata: dict | None = None) -> Path:
    """Save a :class:`GMM` or :class:`TPGMM` (parameters only; the fit history is not kept).

    The header's metadata holds ``metadata`` and the model's structure (:data:`STRUCTURE_KEYS`);
    ``metadata`` may repeat those keys (e.g. metadata read back from a file) but not contradict them.
    """
    if not isinstance(model, (GMM, TPGMM)):
        raise InputError("model", "a GMM or a TPGMM", type(model).__name__)
    structure = _structure(model)
    metadata = dict(metadata or {})
    for key, value in structure.items():
        if key in metadata and metadata[key] != value:
            raise InputError(
                f"metadata[{key!r}]",
                f"the model's own value {value!r} or no such key (save_model writes it)",
                repr(metadata[key]),
            )
    metadata.update(structure)
    if isinstance(model, TPGMM):
        arrays = {"priors": model.priors}
        for j, (m, c) in enumerate(zip(model.means, model.covariances)):
            arrays[f"means_{j}"] = m
            arrays[f"covariances_{j}"] = c
        return write_archive(path, "tpgmm", arrays, metadata)
    arrays = {"priors": model.priors, "means": model.means, "covariances": model.covariances}
    return write_archive(path, "gmm", arrays, metadata)


def _agree(path: PathLike, metadata: dict, key: str, actual: object, what: str) -> None:
    """A structure key of the header, when present, must state what the arrays hold."""
    if key not in metadata:
        return
    stated = metadata[key]
    if key in ("dims",):
        ok = isinstance(stated, list) and all(isinstance(d, int) and not isinstance(d, bool) for d in stated)
        if not ok:
            raise FileFormatError(path, f"header metadata.{key}: expected a list of integers, got {_describe(stated)}")
    else:
        _integer(stated, f"metadata.{key}", path, minimum=1)
    if stated != actual:
        raise FileFormatError(path, f"header metadata.{key} is {stated!r} but the arrays hold {what} {actual!r}")


def read_model(path: PathLike, kind: str = "tpgmm") -> tuple[GMM | TPGMM, dict]:
    """A model saved by :func:`save_model` and its header metadata; ``kind`` is ``"tpgmm"`` or ``"gmm"``.

    Raises:
        FileFormatError: see the module docstring.
    """
    if kind not in ("tpgmm", "gmm"):
        raise InputError("kind", "'tpgmm' or 'gmm'", repr(kind))
    arrays, header = read_archive(path, kind)
    metadata = header["metadata"]
    try:
        if kind == "gmm":
            model: GMM | TPGMM = GMM(
                *require_arrays(arrays, path, ("priors", "means", "covariances"), exact=True, why="a GMM")
            )
            _agree(path, metadata, "n_components", model.n_components, "components")
            _agree(path, metadata, "dim", model.dim, "dimension")
            return model, metadata
        if "n_frames" not in metadata:
            raise FileFormatError(path, "header metadata has no n_frames: expected the TP-GMM's number of frames")
        n_frames = _integer(metadata["n_frames"], "metadata.n_frames", path, minimum=1)
        names = ["priors"] + [f"means_{j}" for j in range(n_frames)] + [f"covariances_{j}" for j in range(n_frames)]
        priors, *rest = require_arrays(arrays, path, names, exact=True, why=f"header n_frames {n_frames}")
        model = TPGMM(priors, rest[:n_frames], rest[n_frames:])
    except InputError as exc:
        raise FileFormatError(path, f"inconsistent model arrays: {exc}") from None
    _agree(path, metadata, "n_components", model.n_components, "components")
    _agree(path, metadata, "dims", list(model.local_dims), "local dimensions")
    return model, metadata


def load_model(path: PathLike, kind: str = "tpgmm") -> GMM | TPGMM:
    """Load a model saved by :func:`save_model`; ``kind`` is ``"tpgmm"`` or ``"gmm"``."""
    return read_model(path, kind)[0]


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


_TYPE_NAMES = {list: "a list", dict: "a mapping", bool: "true or false", str: "a string"}


def _field(mapping: dict, key: str, kind: type, where: str, path: PathLike, default: object = ...) -> object:
    """``mapping[key]`` of type ``kind`` (a located FileFormatError otherwise)."""
    if key not in mapping:
        if default is not ...:
            return default
        raise FileFormatError(path, f"header {where}.{key}: expected {_TYPE_NAMES[kind]}, got nothing")
    value = mapping[key]
    if not isinstance(value, kind):
        raise FileFormatError(path, f"header {where}.{key}: expected {_TYPE_NAMES[kind]}, got {_describe(value)}")
    return value


def load_dataset(path: PathLike) -> Dataset:
    """Load a dataset saved by :func:`save_dataset`; a round trip is exact."""
    arrays, header = read_archive(path, "dataset")
    meta = header["metadata"]
    demos_meta = _field(meta, "demonstrations", list, "metadata", path)
    dataset_meta = _field(meta, "dataset", dict, "metadata", path, default={})
    demos, names = [], []
    try:
        for m, dmeta in enumerate(demos_meta):
            where = f"metadata.demonstrations[{m}]"
            if not isinstance(dmeta, dict):
                raise FileFormatError(path, f"header {where}: expected a mapping, got {_describe(dmeta)}")
            frames_meta = _field(dmeta, "frames", list, where, path)
            has_local = _field(dmeta, "has_local", bool, where, path)
            demo_meta = _field(dmeta, "metadata", dict, where, path)
            names += [f"d{m}_time", f"d{m}_data"]
            time, data = _require(arrays, path, f"d{m}_time", f"d{m}_data")
            frames = []
            for j, fmeta in enumerate(frames_meta):
                fwhere = f"{where}.frames[{j}]"
                if not isinstance(fmeta, dict):
                    raise FileFormatError(path, f"header {fwhere}: expected a mapping, got {_describe(fmeta)}")
                name = _field(fmeta, "name", str, fwhere, path)
                pinv_given = _field(fmeta, "pinv_given", bool, fwhere, path)
                frame_names = [f"d{m}_f{j}_A", f"d{m}_f{j}_b"] + ([f"d{m}_f{j}_pinv"] if pinv_given else [])
                names += frame_names
                A, b, *pinv = _require(arrays, path, *frame_names)
                frames.append(TaskParameters(A, b, pinv[0] if pinv else None, name=name))
            local = None
            if has_local:
                local_names = [f"d{m}_local{j}" for j in range(len(frames))]
                names += local_names
                local = _require(arrays, path, *local_names)
            demos.append(Demonstration(time, data, frames, local, demo_meta))
        require_arrays(arrays, path, names, exact=True, why=f"{len(demos_meta)} demonstrations in the header")
        return Dataset(demos, dataset_meta)
    except InputError as exc:
        raise FileFormatError(path, f"inconsistent dataset arrays: {exc}") from None
