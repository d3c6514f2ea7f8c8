"""A sweep's results: one ``metrics.json`` per cell, and the table rebuilt from them.

``<out>/cells/<cell id>/metrics.json`` (written atomically: a temporary file, then
``os.replace``) holds the cell's ``id``, ``scenario``, ``experiment``, full ``parameters``,
``status`` (``ok``/``failed``), ``metrics``, ``error`` (None or the one-line error),
``wall_time_s`` and the experiment's own ``details``. A cell whose file exists is finished:
a rerun skips it (a failed one too, unless retried).

``<out>/results.csv`` has one row per cell of the sweep file, in the design's order:
``id``, every parameter, the file's metrics, ``status``, ``error``, ``wall_time_s`` (empty
for a cell not run yet, e.g. after an interrupt).
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

from ..learning.storage import atomic_write
from ..scenarios.outputs import json_value, write_json
from .design import Cell

CELLS = "cells"
RECORD = "metrics.json"
TABLE = "results.csv"


def record_path(out: Path, cell_id: str) -> Path:
    return out / CELLS / cell_id / RECORD


def write_record(out: Path, record: dict) -> Path:
    """Write a cell's record atomically."""
    return write_json(record_path(out, record["id"]), record, default=json_value)


def read_record(out: Path, cell_id: str) -> dict | None:
    """The record of a cell, or None if it has none (or an unreadable one: run it again)."""
    path = record_path(out, cell_id)
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return record if isinstance(record, dict) and record.get("status") in ("ok", "failed") else None


def _cell_text(value: object) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value)


def table(out: Path, cells: list[Cell], parameters: list[str], metrics: list[str]) -> list[dict[str, str]]:
    """The rows of :data:`TABLE` (see the module docstring), as text."""
    rows = []
    for cell in cells:
        record = read_record(out, cell.id) or {}
        row = {"id": cell.id}
        row |= {name: _cell_text(cell.params[name]) for name in parameters}
        row |= {name: _cell_text(record.get("metrics", {}).get(name)) for name in metrics}
        row |= {
            "status": record.get("status", ""),
            "error": record.get("error") or "",
            "wall_time_s": _cell_text(record.get("wall_time_s")),
        }
        rows.append(row)
    return rows


def write_table(out: Path, cells: list[Cell], parameters: list[str], metrics: list[str]) -> Path:
    """Rebuild :data:`TABLE` from the cells' records, atomically."""
    buffer = io.StringIO()
    writer = csv.DictWriter(
        buffer, fieldnames=["id", *parameters, *metrics, "status", "error", "wall_time_s"], lineterminator="\n"
    )
    writer.writeheader()
    writer.writerows(table(out, cells, parameters, metrics))
    text = buffer.getvalue()
    return atomic_write(out / TABLE, lambda tmp: tmp.write_text(text, encoding="utf-8"))


__all__ = ["CELLS", "RECORD", "TABLE", "read_record", "record_path", "table", "write_record", "write_table"]
