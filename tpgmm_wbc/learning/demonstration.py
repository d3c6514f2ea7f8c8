"""Demonstrations: what a teacher showed, with the task parameters of every step.

A :class:`Demonstration` is one recording: time stamps, the demonstrated data ``xi``
(global coordinates), the P frames ``{A_{t,j}, b_{t,j}}`` of every step and, where the
data are projected rather than transformed (thesis ch. 6), the local data of each frame.
A :class:`Dataset` is a list of them with what learning needs (the local data of all
demonstrations, stacked). Files: :mod:`tpgmm_wbc.learning.storage`.
"""

from __future__ import annotations

import json
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..checks import as_array
from ..errors import InputError, ShapeError
from .task_parameters import TaskParameters


def json_metadata(metadata: object) -> dict:
    """``metadata`` as it will read back from a file (tuples become lists, and so on)."""
    if not isinstance(metadata, dict):
        raise InputError("metadata", "a dict", type(metadata).__name__)
    try:
        return json.loads(json.dumps(metadata))
    except (TypeError, ValueError) as exc:
        raise InputError("metadata", "a JSON-serialisable dict", str(exc)) from None


@dataclass
class Demonstration:
    """One demonstration of ``T`` steps.

    Attributes:
        time: ``(T,)`` seconds, strictly increasing.
        data: ``(T, D)`` the demonstrated coordinates (e.g. ``[t, x, e]`` of (4.5)).
        frames: P per-step :class:`~tpgmm_wbc.learning.task_parameters.TaskParameters` of
            ``T`` steps each.
        local: optional P arrays ``(T, d_j)``: the data seen from each frame when they
            are given directly instead of computed by (3.50).
        metadata: JSON-serialisable information (teacher, units, scenario, ...), kept
            in the form it reads back from a file.
    """

    time: np.ndarray
    data: np.ndarray
    frames: list[TaskParameters]
    local: list[np.ndarray] | None = None
    metadata: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.time = as_array(self.time, "time", (None,))
        n = self.time.shape[0]
        if n < 2 or (np.diff(self.time) <= 0).any():
            raise InputError("time", "at least 2 strictly increasing time stamps")
        self.data = as_array(self.data, "data", (n, None))
        self.frames = list(self.frames)
        for j, f in enumerate(self.frames):
            if not isinstance(f, TaskParameters):
                raise InputError(f"frames[{j}]", "a TaskParameters", type(f).__name__)
            if f.n_steps != n or f.global_dim != self.data.shape[1]:
                raise ShapeError(
                    f"frames[{j}]",
                    f"{n} steps of {self.data.shape[1]} global dimensions",
                    f"{f.n_steps} steps of {f.global_dim}",
                )
        if self.local is not None:
            if len(self.local) != len(self.frames):
                raise ShapeError("local", f"one array per frame ({len(self.frames)})", f"{len(self.local)}")
            self.local = [
                as_array(x, f"local[{j}]", (n, f.local_dim)) for j, (x, f) in enumerate(zip(self.local, self.frames))
            ]
        self.metadata = json_metadata(self.metadata)

    @property
    def n_steps(self) -> int:
        return self.time.shape[0]

    def local_data(self) -> list[np.ndarray]:
        """The data seen from each frame: given, or computed by (3.50)."""
        if self.local is not None:
            return self.local
        return [f.to_local(self.data) for f in self.frames]


class Dataset:
    """An ordered collection of demonstrations sharing frame count and dimensions."""

    def __init__(self, demonstrations: Sequence[Demonstration], metadata: dict | None = None):
        self.demonstrations = list(demonstrations)
        self.metadata = metadata or {}
        if not self.demonstrations:
            raise InputError("demonstrations", "at least one demonstration")
        first = self.demonstrations[0]
        for m, demo in enumerate(self.demonstrations):
            if not isinstance(demo, Demonstration):
                raise InputError(f"demonstrations[{m}]", "a Demonstration", type(demo).__name__)
            dims = [f.local_dim for f in demo.frames]
            if demo.data.shape[1] != first.data.shape[1] or dims != [f.local_dim for f in first.frames]:
                raise ShapeError(
                    f"demonstrations[{m}]",
                    f"D={first.data.shape[1]} and local dims {[f.local_dim for f in first.frames]} like the first",
                    f"D={demo.data.shape[1]}, local dims {dims}",
                )
        self.metadata = json_metadata(self.metadata)

    def __len__(self) -> int:
        return len(self.demonstrations)

    def __iter__(self) -> Iterator[Demonstration]:
        return iter(self.demonstrations)

    def __getitem__(self, index: int) -> Demonstration:
        return self.demonstrations[index]

    def local_data(self) -> list[np.ndarray]:
        """P arrays ``(sum_m T_m, d_j)``: every demonstration seen from each frame, for
        :meth:`tpgmm_wbc.learning.tpgmm.TPGMM.fit`."""
        per_demo = [demo.local_data() for demo in self.demonstrations]
        return [np.concatenate([local[j] for local in per_demo]) for j in range(len(per_demo[0]))]

    def data(self) -> np.ndarray:
        """``(sum_m T_m, D)``: all demonstrated data, stacked."""
        return np.concatenate([demo.data for demo in self.demonstrations])
