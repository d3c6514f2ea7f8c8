"""Bimanual recordings: what a demonstration of a two-handed skill measured, as a file.

A :class:`BimanualRecording` is the raw material of learning (before attractors and task
parameters): time stamps, both hands' measured poses, the robot's joint states and the pose
of the object the skill refers to (e.g. the area to sweep). Users bring their own recordings
in this format (from a motion-capture rig, kinesthetic teaching or another simulator):
build one from arrays and :meth:`BimanualRecording.save` it, or write the same ``.npz``
layout (see ``docs/sweeping.md``). :meth:`BimanualRecording.demonstration` turns it into
learning data (:func:`tpgmm_wbc.skills.bimanual.layout.attractor_demonstration`).

File: a versioned, atomically written archive of kind ``bimanual_recording``
(:mod:`tpgmm_wbc.learning.storage`) with arrays ``time (T,)`` s, ``left_position``,
``right_position (T, 3)`` m, ``left_orientation``, ``right_orientation (T, 4)`` unit
quaternions ``[w, x, y, z]`` (base frame), ``q (T, n)`` rad, ``v (T, n)`` rad/s (may have
n = 0), ``object_position (3,)``, ``object_orientation (4,)``, and JSON metadata (joint
names, robot, frames, anything else).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...checks import as_array
from ...errors import FileFormatError, InputError
from ...geometry import quaternion as quat
from ...learning.demonstration import Demonstration, json_metadata
from ...learning.storage import PathLike, read_archive, require_arrays, write_archive
from . import layout as bimanual

KIND = "bimanual_recording"
_ARRAYS = (
    "time",
    "left_position",
    "left_orientation",
    "right_position",
    "right_orientation",
    "q",
    "v",
    "object_position",
    "object_orientation",
)


@dataclass
class BimanualRecording:
    """One recorded bimanual demonstration (base frame, SI units).

    Attributes:
        time: (T,) s, increasing, uniformly sampled (>= 100 Hz for the thesis's gains).
        left_position, right_position: (T, 3) m.
        left_orientation, right_orientation: (T, 4) unit quaternions (any signs).
        q, v: (T, n) joint angles (rad) and velocities (rad/s); n may be 0.
        object_position: (3,) m; object_orientation: (4,): the object's (static) pose.
        metadata: JSON-serialisable (``joint_names``, ``robot``, ``teacher``...).
    """

    time: np.ndarray
    left_position: np.ndarray
    left_orientation: np.ndarray
    right_position: np.ndarray
    right_orientation: np.ndarray
    q: np.ndarray
    v: np.ndarray
    object_position: np.ndarray
    object_orientation: np.ndarray
    metadata: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.time = as_array(self.time, "time", (None,))
        n = self.time.size
        if n < 2 or (np.diff(self.time) <= 0).any():
            raise InputError("time", "at least 2 strictly increasing time stamps")
        for side in ("left", "right"):
            setattr(self, f"{side}_position", as_array(getattr(self, f"{side}_position"), f"{side}_position", (n, 3)))
            setattr(
                self,
                f"{side}_orientation",
                quat.check_unit(
                    as_array(getattr(self, f"{side}_orientation"), f"{side}_orientation", (n, 4)), f"{side}_orientation"
                ),
            )
        self.q = as_array(self.q, "q", (n, None))
        self.v = as_array(self.v, "v", self.q.shape)
        self.object_position = as_array(self.object_position, "object_position", (3,))
        self.object_orientation = quat.check_unit(self.object_orientation, "object_orientation")
        self.metadata = json_metadata(self.metadata)

    @property
    def n_steps(self) -> int:
        return self.time.size

    @property
    def rate(self) -> float:
        """Sampling rate, Hz."""
        return float((self.n_steps - 1) / (self.time[-1] - self.time[0]))

    def demonstration(
        self, gains: bimanual.Gains = bimanual.Gains(), with_other_hand: bool = True, reference: object = quat.IDENTITY
    ) -> Demonstration:
        """Learning data: attractors (4.7, 4.9) and the frames of (4.3.2); see
        :func:`tpgmm_wbc.skills.bimanual.layout.attractor_demonstration` (time restarts at 0)."""
        return bimanual.attractor_demonstration(
            self.time - self.time[0],
            self.left_position,
            self.left_orientation,
            self.right_position,
            self.right_orientation,
            self.object_position,
            self.object_orientation,
            gains=gains,
            with_other_hand=with_other_hand,
            reference=reference,
            metadata={"recording": self.metadata},
        )

    @classmethod
    def from_samples(
        cls,
        samples: dict[str, np.ndarray],
        frames: dict[str, str],
        rate: float,
        object_position: object,
        object_orientation: object,
        metadata: dict | None = None,
    ) -> BimanualRecording:
        """A recording of what a :class:`~tpgmm_wbc.simulation.Recorder` sampled every
        ``1 / rate`` s (its :meth:`~tpgmm_wbc.simulation.Recorder.arrays`): the hands'
        ``frames`` (``{"left": frame, "right": frame}``), ``q`` and ``v``, time stamps exact
        multiples of the period from 0.

        Raises:
            RuntimeError: the sampled clock drifted from ``rate`` (a bug, not an input error).
        """
        time = np.arange(len(samples["time"])) / rate  # exact stamps (the sampled clock, to 1e-12)
        if np.abs(time - (samples["time"] - samples["time"][0])).max() > 1e-6:
            raise RuntimeError("recording clock drifted from the sampling rate")
        hands = {side: (samples[f"{frame}/position"], samples[f"{frame}/quaternion"]) for side, frame in frames.items()}
        return cls(
            time=time,
            left_position=hands["left"][0],
            left_orientation=hands["left"][1],
            right_position=hands["right"][0],
            right_orientation=hands["right"][1],
            q=samples["q"],
            v=samples["v"],
            object_position=object_position,
            object_orientation=object_orientation,
            metadata=metadata or {},
        )

    def save(self, path: PathLike) -> Path:
        """Write atomically to ``path`` (``.npz``, kind ``bimanual_recording``)."""
        return write_archive(path, KIND, {name: getattr(self, name) for name in _ARRAYS}, self.metadata)

    @classmethod
    def load(cls, path: PathLike) -> BimanualRecording:
        """Read a file written by :meth:`save` (or in its layout).

        Raises:
            FileFormatError: not such a file, a missing array, or arrays that do not fit.
        """
        arrays, header = read_archive(path, KIND)  # checks the header and its metadata mapping
        values = require_arrays(arrays, path, _ARRAYS)  # present, and real numbers
        try:
            return cls(**dict(zip(_ARRAYS, values)), metadata=header["metadata"])
        except InputError as exc:
            raise FileFormatError(path, f"inconsistent recording arrays: {exc}") from None
