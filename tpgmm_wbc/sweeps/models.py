"""The learned models of a sweep: one folder per learning key, complete or absent.

``<out>/models/<learning id>/`` holds what the scenario's ``learn`` wrote (the model file
and, e.g., the demonstrations) and ``learned.json`` naming the model file. A learning is
written into a hidden staging folder that is renamed into place once complete, so a folder
with ``learned.json`` is always whole; a rerun reuses it instead of learning again.

For Ray, a learned folder travels as a :class:`Bundle` (``{file name: bytes}``): a cluster
has no shared disk, so the driver puts it into Ray's object store and each worker unpacks it
once into its own temporary folder (:func:`unpack`, named by the bundle's hash).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path

#: The file that marks a complete learning folder and names its model file.
MARKER = "learned.json"

Bundle = dict[str, bytes]


def model_file(folder: Path) -> Path | None:
    """The model file of a complete learning folder, or None (absent or incomplete)."""
    marker = folder / MARKER
    if not marker.is_file():
        return None
    return folder / json.loads(marker.read_text(encoding="utf-8"))["model"]


def model_name(bundle: Bundle) -> str:
    """The model file's name in a bundle (from its marker)."""
    return json.loads(bundle[MARKER].decode("utf-8"))["model"]


def learn_into(folder: Path, learn: Callable[[Path], Path]) -> Path:
    """Run ``learn(staging) -> model file`` in a staging folder beside ``folder``, mark it
    complete and rename it to ``folder``; returns the model file there. A failure leaves no
    ``folder``."""
    folder.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(dir=folder.parent, prefix=f".{folder.name}.", suffix=".partial"))
    try:
        model = Path(learn(staging))
        (staging / MARKER).write_text(json.dumps({"model": model.name}) + "\n", encoding="utf-8")
        if folder.exists():  # a stale incomplete folder (no marker) from an older version
            shutil.rmtree(folder)
        os.rename(staging, folder)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return folder / model.name


def pack(folder: Path) -> Bundle:
    """The files of a complete learning folder as ``{name: bytes}``."""
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def unpack(bundle: Bundle, root: Path | None = None) -> Path:
    """Write a bundle into ``root/<hash>/`` (default: the system's temporary folder) unless it is
    there already; returns its model file. Each file is written atomically, so concurrent
    workers on one machine may unpack the same bundle."""
    digest = hashlib.sha256()
    for name in sorted(bundle):
        digest.update(name.encode())
        digest.update(bundle[name])
    folder = Path(root or tempfile.gettempdir()) / "tpgmm-wbc-sweeps" / digest.hexdigest()[:16]
    if model_file(folder) is None:
        folder.mkdir(parents=True, exist_ok=True)
        for name in sorted(bundle, key=lambda n: n == MARKER):  # the marker last
            handle, tmp = tempfile.mkstemp(dir=folder, prefix=f".{name}.", suffix=".tmp")
            with os.fdopen(handle, "wb") as stream:
                stream.write(bundle[name])
            os.replace(tmp, folder / name)
    model = model_file(folder)
    assert model is not None  # the bundle of a complete folder holds its marker
    return model


__all__ = ["MARKER", "Bundle", "learn_into", "model_file", "model_name", "pack", "unpack"]
