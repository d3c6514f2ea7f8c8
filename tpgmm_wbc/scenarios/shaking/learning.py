"""Learning the shaking skill (thesis §5.3): the demonstrations aligned in time by DTW, then
configuration-space TP-GMMs over the upper body's joints.

* **Alignment** (:func:`align_runs`): DTW (:func:`tpgmm_wbc.learning.alignment.align`) on the
  palms' positions in the bottle frame and the shoulder pitch joints, standardised; every
  demonstration's joints are warped onto the timeline of the one of median length. The
  result has a file of its own (:meth:`AlignedDemonstrations.save`/``load``: everything,
  the DTW result included), for the metrics of a run in another process (a sweep's cell).
* **Models** (:func:`learn_models`), each over ``[t, X_j]`` with K = 10 components:
  ``P2``, the thesis's model (per arm P = 2, here both arms in one model): the bottle frame
  (5.15) of both palms through the upper-body pseudo-inverse (5.19–5.21) and the joint frame
  (5.13); the ablations ``joint_frame_only`` and ``bottle_frame_only`` (P = 1); and
  ``null_space``: the bottle frame and both elbows' poses in the null space of the palms
  (5.17), for the null-space experiment.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...control.model import ControlModel
from ...errors import FileFormatError, InputError
from ...geometry import quaternion as quat
from ...learning.alignment import AlignmentResult, align
from ...learning.storage import PathLike, read_archive, require_arrays, write_archive
from ...robots import Robot
from ...skills.configuration import (
    ConfigurationFrame,
    ConfigurationModel,
    Demonstration,
    JointFrame,
    NullSpaceFrame,
    PointsFrame,
    frame_data,
    frame_from_description,
    learn,
)
from .motion import SHAKE_JOINTS
from .scene import HAND_FRAMES
from .teacher import RATE, TeacherRun

N_COMPONENTS = 10
BIC_CANDIDATES = (6, 8, 10, 12, 14)
PALMS = [HAND_FRAMES["left"], HAND_FRAMES["right"]]
ELBOWS = ["left_elbow_link", "right_elbow_link"]
MODELS = ("P2", "joint_frame_only", "bottle_frame_only", "null_space")
#: Singular values of the elbows' ``J~ N`` (m/rad) below this get no step: near such an
#: algorithmic singularity the candidate's step (~1/s) and its variance blow up together, and
#: with no other frame constraining that direction the product follows the step.
SECONDARY_FLOOR = 0.02


def skill_joints(robot: Robot) -> list[str]:
    """The upper body: waist, left arm, right arm (the order of ``q`` in (5.20))."""
    groups = robot.definition.joint_groups
    return [*groups["waist"], *groups["left_arm"], *groups["right_arm"]]


def model_frames(name: str) -> list[ConfigurationFrame]:
    """Fresh frames of one of :data:`MODELS`."""
    frames = {
        "P2": lambda: [PointsFrame(PALMS, relative=True, name="bottle"), JointFrame()],
        "joint_frame_only": lambda: [JointFrame()],
        "bottle_frame_only": lambda: [PointsFrame(PALMS, relative=True, name="bottle")],
        "null_space": lambda: [
            PointsFrame(PALMS, relative=True, name="bottle"),
            NullSpaceFrame(PALMS, ELBOWS, name="elbows", orientation=False, floor=SECONDARY_FLOOR),
        ],
    }
    return frames[name]()


@dataclass
class AlignedDemonstrations:
    """The demonstrations on one timeline.

    Attributes:
        demos: one :class:`~tpgmm_wbc.skills.configuration.Demonstration` per run, ``time`` the
            reference's samples (s) and ``q`` the warped joints.
        alignment: the DTW result (paths, distances, reference index).
        phases: the reference demonstration's phase starts (s, ``end`` its end).
        frequency: Hz, the reference's shake frequency (the aligned timeline's).
        amplitude: rad, the demonstrations' mean shake amplitude (their teacher's).
        ramp: s, the reference's shake amplitude ramp.
        joint_names: the robot's joints (the columns of every ``q``; fixed base).
    """

    demos: list[Demonstration]
    alignment: AlignmentResult
    phases: dict[str, float]
    frequency: float
    amplitude: float
    ramp: float
    joint_names: list[str]

    @property
    def time(self) -> np.ndarray:
        return self.demos[0].time

    def joint_columns(self, joint: str) -> int:
        """The column of ``joint`` in the demonstrations' ``q``."""
        return self.joint_names.index(joint)

    # -- files ------------------------------------------------------------------------------
    def save(self, path: PathLike) -> Path:
        """Write everything, the DTW result included, atomically to ``path`` (``.npz``, kind
        ``aligned_demonstrations``): what a reproduction's metrics need in another process
        (a sweep's learned folder, ``docs/sweeps.md``). Arrays: ``time (T,)``, ``q (M, T, n)``,
        ``object_position (M, 3)``, ``object_orientation (M, 4)``, ``features (M, T, d)``,
        ``distances (M,)``, ``mean``/``scale (d,)``, ``paths (sum L_m, 2)`` (the paths one after
        the other, ``path_lengths (M,)``)."""
        a = self.alignment
        arrays = {
            "time": self.time,
            "q": np.stack([d.q for d in self.demos]),
            "object_position": np.stack([d.object_pose[0] for d in self.demos]),
            "object_orientation": np.stack([d.object_pose[1] for d in self.demos]),
            "features": a.features,
            "distances": a.distances,
            "mean": a.mean,
            "scale": a.scale,
            "paths": np.concatenate(a.paths).astype(np.int64),
            "path_lengths": np.array([len(p) for p in a.paths], dtype=np.int64),
        }
        metadata = {
            "reference": int(a.reference),
            "phases_s": dict(self.phases),
            "frequency_hz": self.frequency,
            "amplitude_rad": self.amplitude,
            "ramp_s": self.ramp,
            "joint_names": list(self.joint_names),
        }
        return write_archive(path, ALIGNED_KIND, arrays, metadata)

    @classmethod
    def load(cls, path: PathLike) -> AlignedDemonstrations:
        """Read a file written by :meth:`save` (the same arrays, bit for bit).

        Raises:
            FileFormatError: not such a file, a missing array or header entry, or arrays that
                do not fit each other.
        """
        arrays, header = read_archive(path, ALIGNED_KIND)
        time, q, position, orientation, features, distances, mean, scale, paths, lengths = require_arrays(
            arrays, path, _ALIGNED_ARRAYS, exact=True, why="an aligned-demonstrations file"
        )
        meta = header["metadata"]
        missing = [
            k
            for k in ("reference", "phases_s", "frequency_hz", "amplitude_rad", "ramp_s", "joint_names")
            if k not in meta
        ]
        if missing:
            raise FileFormatError(path, f"header metadata: missing {missing}")
        m = q.shape[0] if q.ndim == 3 else -1
        if (
            m < 1
            or time.shape != (q.shape[1],)
            or position.shape != (m, 3)
            or orientation.shape != (m, 4)
            or features.shape[:2] != (m, time.size)
            or lengths.shape != (m,)
            or int(lengths.sum()) != paths.shape[0]
        ):
            raise FileFormatError(path, "inconsistent aligned-demonstrations arrays")
        try:
            demos = [Demonstration(time, q[i], (position[i], orientation[i])) for i in range(m)]
        except InputError as exc:
            raise FileFormatError(path, f"inconsistent aligned-demonstrations arrays: {exc}") from None
        alignment = AlignmentResult(
            [{"q": d.q} for d in demos],
            features,
            np.split(paths, np.cumsum(lengths)[:-1]),
            int(meta["reference"]),
            distances,
            mean,
            scale,
        )
        return cls(
            demos,
            alignment,
            {k: float(v) for k, v in meta["phases_s"].items()},
            float(meta["frequency_hz"]),
            float(meta["amplitude_rad"]),
            float(meta["ramp_s"]),
            list(meta["joint_names"]),
        )


ALIGNED_KIND = "aligned_demonstrations"
_ALIGNED_ARRAYS = (
    "time",
    "q",
    "object_position",
    "object_orientation",
    "features",
    "distances",
    "mean",
    "scale",
    "paths",
    "path_lengths",
)


def _features(robot: Robot, run: TeacherRun) -> np.ndarray:
    """``(T, 8)``: both palms' positions in the bottle frame and the shoulder pitch joints."""
    rec = run.recording
    columns = []
    for side in ("left", "right"):
        position = getattr(rec, f"{side}_position")
        columns.append((position - run.pose.position) @ run.pose.rotation)
    idx = [robot.joint_names.index(j) for j in SHAKE_JOINTS]
    columns.append(rec.q[:, idx])
    return np.column_stack(columns)


def align_runs(robot: Robot, runs: Sequence[TeacherRun], window: int | None = None) -> AlignedDemonstrations:
    """DTW-align the teacher's runs (:data:`RATE` samples) onto the median-length one."""
    result = align(
        [_features(robot, r) for r in runs],
        [{"q": r.recording.q} for r in runs],
        window=window,
    )
    reference = runs[result.reference]
    n = result.series[0]["q"].shape[0]
    time = np.arange(n) / RATE
    demos = [Demonstration(time, s["q"], (r.pose.position, r.pose.quaternion)) for s, r in zip(result.series, runs)]
    return AlignedDemonstrations(
        demos,
        result,
        dict(reference.motion.phase_starts),
        float(reference.motion.frequency),
        float(np.mean([r.motion.amplitude for r in runs])),
        float(reference.motion.ramp),
        list(robot.joint_names),
    )


def learn_models(
    robot: Robot,
    aligned: AlignedDemonstrations,
    names: Sequence[str] = MODELS,
    n_components: int = N_COMPONENTS,
    bic_candidates: Sequence[int] = (),
) -> tuple[dict[str, ConfigurationModel], dict[int, float]]:
    """The models ``names`` (K = ``n_components``) and the BIC of ``P2`` for other K."""
    kin = ControlModel(robot)
    joints = skill_joints(robot)
    models, bic = {}, {}
    for name in names:
        frames = model_frames(name)
        data = frame_data(kin, frames, joints, aligned.demos)
        models[name] = learn(kin, aligned.demos, frames, joints, n_components, data=data)
        if name == "P2":
            local = [np.concatenate([d[j] for d in data]) for j in range(len(frames))]
            for k in bic_candidates:
                fitted = models[name] if k == n_components else learn(kin, aligned.demos, frames, joints, k, data=data)
                bic[int(k)] = float(fitted.tpgmm.bic(local))
    return models, bic


def local_demonstrations(
    robot: Robot, model: ConfigurationModel, aligned: AlignedDemonstrations
) -> list[list[np.ndarray]]:
    """The aligned demonstrations seen from each of ``model``'s frames, ``[t, X_j]`` per demo
    (in the hemispheres the model learned; for figures)."""
    kin = ControlModel(robot)
    frames = [frame_from_description(f.describe()) for f in model.frames]  # the model's stay bound
    for frame in frames:
        frame.bind(kin, model.joints)
    return [
        [np.column_stack([demo.time, frame.local_data(kin, demo.q, demo.object_pose)]) for frame in frames]
        for demo in aligned.demos
    ]


def frame_poses(robot: Robot, q: np.ndarray, frames: Sequence[str]) -> np.ndarray:
    """Forward kinematics along ``q`` (T, nq): the poses (T, m, 7) ``[w, x, y, z, x, y, z]``
    of ``frames`` (world frame; fixed base)."""
    kin = ControlModel(robot)
    handles = [kin.frame(f) for f in frames]
    out = np.empty((q.shape[0], len(handles), 7))
    for t, q_t in enumerate(q):
        kin.update(q_t)
        out[t] = [kin.frame_pose(h) for h in handles]
    return out


def aligned_recordings(robot: Robot, aligned: AlignedDemonstrations, runs: Sequence[TeacherRun]) -> list:
    """The aligned demonstrations as :class:`~tpgmm_wbc.skills.bimanual.recording.BimanualRecording`
    files' contents: the reference's timeline, the warped joints, the palms' poses by forward
    kinematics of them (fixed base: world frame), the bottle pose; ``v`` by central differences."""
    from ...skills.bimanual.recording import BimanualRecording

    out = []
    for demo, run in zip(aligned.demos, runs):
        poses = frame_poses(robot, demo.q, PALMS)
        quaternions = quat.make_continuous(poses[:, :, :4])
        out.append(
            BimanualRecording(
                time=demo.time,
                left_position=poses[:, 0, 4:],
                left_orientation=quaternions[:, 0],
                right_position=poses[:, 1, 4:],
                right_orientation=quaternions[:, 1],
                q=demo.q,
                v=np.gradient(demo.q, demo.time, axis=0),
                object_position=run.pose.position,
                object_orientation=run.pose.quaternion,
                metadata={
                    **run.recording.metadata,
                    "aligned": {
                        "by": "DTW (tpgmm_wbc.learning.alignment.align)",
                        "reference": aligned.alignment.reference,
                    },
                },
            )
        )
    return out
