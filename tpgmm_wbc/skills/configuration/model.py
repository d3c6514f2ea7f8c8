"""A configuration-space TP-GMM (thesis ch. 5): learning from demonstrations, GMR over time
in every frame, and the frames' candidates and their product at one instant.

Every frame ``j`` sees each demonstration as ``[t, X_j]`` (its :meth:`local_data
<tpgmm_wbc.skills.configuration.frames.ConfigurationFrame.local_data>`); one EM fits the
components in all frames at once (3.51–3.54). At time ``t``, GMR in each frame gives
``N(mu_j(t), Sigma_j(t))`` in its local coordinates (3.41–3.46: the time row of every ``A_j``
is 1, so GMR needs no kinematics); the frame's operator at the measured configuration maps
it to a candidate configuration ``N(A_j mu_j + b_j, A_j Sigma_j A_j^T)`` (Table 5.1), and
the product of the candidates (3.56) is the configuration the skill asks for, with the
summed pseudo-inverse precision as its weight. This is :meth:`TPGMM.regress_per_frame
<tpgmm_wbc.learning.tpgmm.TPGMM.regress_per_frame>` with ``A = blkdiag(1, A_j)`` computed in
two steps (the tests check the two agree).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...checks import as_array, check_positive
from ...errors import InputError
from ...learning.gaussian import from_information
from ...learning.gmr import FixedGMR
from ...learning.storage import PathLike, read_model, save_model
from ...learning.tpgmm import PRODUCT_REG, TPGMM
from ...robots import Robot
from .frames import ConfigurationFrame, ObjectPose, PointsFrame, frame_from_description

SKILL = "configuration"
#: Default regularisers (variances added to every component, units of the data squared):
#: time (s^2), positions (m^2), quaternion components, joint angles (rad^2).
REG_TIME, REG_POSITION, REG_QUATERNION, REG_JOINT = 1e-4, 1e-6, 1e-5, 1e-5
#: How the regulariser enters EM (:meth:`tpgmm_wbc.learning.gmm.GMM.fit`): ``"constant"``,
#: added to every covariance after each M-step as pbdlib does. On the shaking demonstrations
#: (33 local dimensions, K = 10) the default ``"prior"`` (scaled by each component's weight)
#: let components of the carrying phase collapse onto each other and left three for the shake:
#: GMR kept 0.69–0.82 of the shoulders' amplitude over ten leave-one-out fits, against
#: 0.98–0.99 with ``"constant"`` (docs/shaking.md).
REG_MODE = "constant"
MAX_ITER = 1000  # EM iterations at most (the 33-D shaking model needs a few hundred for some K)


@dataclass
class Demonstration:
    """One configuration-space demonstration (already aligned in time, e.g. by DTW).

    Attributes:
        time: (T,) s from the start of the skill.
        q: (T, nq) configurations of the robot (canonical order, base first if floating).
        object_pose: the object's static pose (position (3,), quaternion (4,)).
    """

    time: np.ndarray
    q: np.ndarray
    object_pose: ObjectPose

    def __post_init__(self) -> None:
        self.time = as_array(self.time, "time", (None,))
        self.q = as_array(self.q, "q", (self.time.size, None))
        self.object_pose = (
            as_array(self.object_pose[0], "object_pose.position", (3,)),
            as_array(self.object_pose[1], "object_pose.orientation", (4,)),
        )


@dataclass
class Candidates:
    """The frames' candidate configurations at one instant and their product.

    Attributes (k = number of the skill's joints, rad): ``means`` P arrays (k,),
    ``covariances`` P arrays (k, k) (rank-deficient for pose frames), ``precisions`` their
    pseudo-inverses, ``mean`` (k,) and ``covariance`` (k, k) of the product, ``local`` the
    P local GMR means.
    """

    time: float
    means: list[np.ndarray]
    covariances: list[np.ndarray]
    precisions: list[np.ndarray]
    mean: np.ndarray
    covariance: np.ndarray
    local: list[np.ndarray] = field(default_factory=list)


class ConfigurationModel:
    """A TP-GMM over ``[t, X_j]`` in configuration-space frames, for the joints ``joints``.

    Args:
        tpgmm: the fitted model (frame ``j``'s local dimension ``1 + frames[j].local_dim``).
        frames: the frames, in the model's order.
        joints: the skill's joint names (the configuration the product lives in).
        duration: s, the demonstrations' (aligned) duration; GMR input is clamped to it.
    """

    def __init__(self, tpgmm: TPGMM, frames: Sequence[ConfigurationFrame], joints: Sequence[str], duration: float):
        self.tpgmm = tpgmm
        self.frames = list(frames)
        self.joints = list(joints)
        self.duration = check_positive(duration, "duration")
        if len(self.frames) != tpgmm.n_frames:
            raise InputError("frames", f"{tpgmm.n_frames} frames, as the model", f"{len(self.frames)}")
        self._bound_to = None
        # GMR over time in each frame: the mixture's factors, once
        self._regressors = [FixedGMR(tpgmm.priors, m, c, [0]) for m, c in zip(tpgmm.means, tpgmm.covariances)]

    def bind(self, model) -> None:
        """Resolve every frame on a control model (once per model)."""
        if self._bound_to is model:
            return
        for j, frame in enumerate(self.frames):
            frame.bind(model, self.joints)
            if 1 + frame.local_dim != self.tpgmm.local_dims[j]:
                raise InputError(
                    f"frames[{j}] ({frame.name})",
                    f"local dimension {self.tpgmm.local_dims[j] - 1} (the model's, without time)",
                    f"{frame.local_dim}",
                )
        self._bound_to = model

    # -- reproduction -----------------------------------------------------------------------
    def local_gmr(self, times: object) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per frame, the GMR over time in local coordinates: means (N, d_j), covariances
        (N, d_j, d_j) at ``times`` (N,) s (clamped to ``[0, duration]``)."""
        t = np.clip(as_array(times, "times", (None,)), 0.0, self.duration)[:, None]
        return [(result.mean, result.covariance) for result in (regress(t) for regress in self._regressors)]

    def candidates(
        self, model, object_pose: ObjectPose, local: list[tuple[np.ndarray, np.ndarray]]
    ) -> list[Candidates]:
        """Candidates and product at every row of ``local`` (:meth:`local_gmr`, N instants),
        with each frame's operator built once at the kinematics of the last ``model.update``."""
        self.bind(model)
        precision, information = 0.0, 0.0
        means, covariances, precisions = [], [], []
        for frame, (mu, sigma) in zip(self.frames, local):
            parameters = frame.task_parameters(model, object_pose)
            lam, eta = parameters.information(mu, sigma)  # (N, k, k), (N, k)
            mean, cov = parameters.transform(mu, sigma)
            means.append(mean)
            covariances.append(cov)
            precisions.append(lam)
            precision, information = precision + lam, information + eta
        mean, covariance = from_information(precision, information, PRODUCT_REG, name="configuration product")
        return [
            Candidates(
                0.0,
                [m[n] for m in means],
                [c[n] for c in covariances],
                [p[n] for p in precisions],
                mean[n],
                covariance[n],
                [mu[n] for mu, _ in local],
            )
            for n in range(mean.shape[0])
        ]

    def at(self, time: float, model, object_pose: ObjectPose) -> Candidates:
        """:meth:`candidates` at one time (s)."""
        result = self.candidates(model, object_pose, self.local_gmr([time]))[0]
        result.time = float(time)
        return result

    # -- files ------------------------------------------------------------------------------
    def metadata(self, robot: str = "") -> dict:
        return {
            "skill": SKILL,
            "robot": robot,
            "joints": self.joints,
            "frames": [f.describe() for f in self.frames],
            "duration": self.duration,
            "inputs": [0],
        }

    def save(self, path: PathLike, robot: str = "", extra: dict | None = None) -> Path:
        """An atomically written, versioned TP-GMM file whose metadata describes the frames."""
        return save_model(path, self.tpgmm, {**(extra or {}), **self.metadata(robot)})

    @classmethod
    def load(cls, path: PathLike) -> ConfigurationModel:
        """A model written by :meth:`save`.

        Raises:
            FileFormatError: not a TP-GMM file; InputError: not a configuration skill's.
        """
        tpgmm, metadata = read_model(path, "tpgmm")
        return cls.from_file_contents(tpgmm, metadata, str(path))

    @classmethod
    def from_file_contents(cls, tpgmm: TPGMM, metadata: dict, where: str = "model") -> ConfigurationModel:
        if metadata.get("skill") != SKILL:
            raise InputError(
                f"{where} metadata 'skill'",
                f"{SKILL!r} (a model saved by ConfigurationModel.save)",
                repr(metadata.get("skill")),
            )
        frames = [frame_from_description(d) for d in metadata["frames"]]
        return cls(tpgmm, frames, metadata["joints"], float(metadata["duration"]))


# ----------------------------------------------------------------------------- learning
def frame_data(
    robot: Robot | object, frames: Sequence[ConfigurationFrame], joints: Sequence[str], demos: Sequence[Demonstration]
) -> list[list[np.ndarray]]:
    """Per demonstration, per frame, ``[t, X_j]`` (T, 1 + d_j); pose frames learn their
    quaternion hemispheres from the data first."""
    from ...control.model import ControlModel

    model = robot if isinstance(robot, ControlModel) else ControlModel(robot)
    for frame in frames:
        frame.bind(model, joints)
    raw = [[frame.local_data(model, d.q, d.object_pose) for frame in frames] for d in demos]
    for j, frame in enumerate(frames):
        if isinstance(frame, PointsFrame):
            frame.learn_references([per_demo[j] for per_demo in raw])
            for per_demo in raw:
                per_demo[j] = frame.signed(per_demo[j])
    return [[np.column_stack([d.time, x]) for x in per_demo] for d, per_demo in zip(demos, raw)]


def default_reg(frames: Sequence[ConfigurationFrame]) -> list[np.ndarray]:
    """Per frame, the regulariser vector ``[time, local...]`` (:data:`REG_TIME` and so on)."""
    out = []
    for frame in frames:
        if isinstance(frame, PointsFrame):
            pose = [REG_POSITION] * 3 + ([REG_QUATERNION] * 4 if frame.orientation else [])
            out.append(np.array([REG_TIME] + pose * len(frame.points)))
        else:
            out.append(np.array([REG_TIME] + [REG_JOINT] * frame.local_dim))
    return out


def learn(
    robot: Robot | object,
    demos: Sequence[Demonstration],
    frames: Sequence[ConfigurationFrame],
    joints: Sequence[str],
    n_components: int = 10,
    reg: Sequence[np.ndarray] | None = None,
    seed: int = 0,
    data: list[list[np.ndarray]] | None = None,
    reg_mode: str = REG_MODE,
) -> ConfigurationModel:
    """Fit a configuration-space TP-GMM (EM initialised by time bins) on ``demos``.

    Args:
        robot: the robot (or a control model) whose kinematics give the frames' data.
        data: precomputed :func:`frame_data` (for several fits on the same data).
        reg_mode: see :data:`REG_MODE`.
    """
    if not demos:
        raise InputError("demos", "at least one demonstration", "none")
    data = data if data is not None else frame_data(robot, frames, joints, demos)
    local = [np.concatenate([per_demo[j] for per_demo in data]) for j in range(len(frames))]
    regs = list(reg) if reg is not None else default_reg(frames)
    tpgmm = TPGMM.fit(local, n_components, reg=regs, seed=seed, reg_mode=reg_mode, max_iter=MAX_ITER)
    duration = float(min(d.time[-1] for d in demos))
    return ConfigurationModel(tpgmm, frames, joints, duration)
