"""Configuration-space frames (thesis ch. 5, Table 5.1; ``docs/method.md`` §5), evaluated on
the control model every tick.

A frame turns one Gaussian of its local coordinates (a stack of poses, or joint angles) into
a candidate configuration of the skill's joints, ``q_hat = A mu + b`` with ``(A, b)`` built at
the measured configuration (:mod:`tpgmm_wbc.learning.jacobian_frames`). The same frame also
says what the demonstrations look like from it (:meth:`ConfigurationFrame.local_data`), so
learning and reproduction cannot disagree on the coordinates.

Conventions: ``columns`` are the skill's joints as indices into the joint part of ``v``;
Jacobians are world-aligned ``[linear; angular]`` restricted to those columns — for both
hands over the waist and both arms that is the upper-body Jacobian (5.19), whose waist
columns are shared by both hands, and its pseudo-inverse is the least-norm solution (5.21).
Poses are ``[x (3) m; e (4) unit quaternion w, x, y, z]`` per point, stacked. The object is
a static pose ``(position (3,), quaternion (4,))`` (the thesis's bottle frame, which does
not move with the bottle once grasped, §5.3).

Quaternion signs: a linear operator cannot see the double cover, so each point's local
quaternion is kept in the hemisphere of a reference learned with the data
(:attr:`PointsFrame.references`); the measured orientation gets the matching sign before
``A`` is built.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ...checks import as_array
from ...errors import InputError
from ...geometry import quaternion as quat
from ...geometry import quaternion_kernels as qk
from ...learning import jacobian_frames as jf
from ...learning.task_parameters import TaskParameters

if TYPE_CHECKING:
    from ...control.model import ControlModel

#: An object pose: position (3,) m and unit quaternion (4,), world frame.
ObjectPose = tuple[np.ndarray, np.ndarray]
IDENTITY_POSE: ObjectPose = (np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))


class ConfigurationFrame(ABC):
    """One frame of a configuration-space TP-GMM: local coordinates and ``(A, b)``.

    Use :meth:`bind` once (resolves frame handles and the joints' columns), then
    :meth:`parameters` every tick after ``model.update(q)``.
    """

    kind: str = "frame"

    def __init__(self, name: str):
        self.name = name
        self.columns = np.zeros(0, dtype=int)
        self._v = np.zeros(0, dtype=int)
        self._q = np.zeros(0, dtype=int)

    def bind(self, model: ControlModel, joints: Sequence[str]) -> None:
        """Resolve the skill's joints (names of ``model.robot``) and this frame's points."""
        self.columns = np.array([model.joint_index(j) for j in joints], dtype=int)
        self._v = model.n_base_v + self.columns
        self._q = model.n_base_q + self.columns

    @property
    @abstractmethod
    def local_dim(self) -> int:
        """``d``, the dimension of this frame's local coordinates."""

    @abstractmethod
    def parameters(self, model: ControlModel, object_pose: ObjectPose) -> tuple[np.ndarray, np.ndarray]:
        """``A`` (k, d) and ``b`` (k,) at the kinematics of the last ``model.update``."""

    @abstractmethod
    def local_data(self, model: ControlModel, q: np.ndarray, object_pose: ObjectPose) -> np.ndarray:
        """``(T, d)``: configurations ``q`` (T, nq) seen from this frame (``model`` is updated)."""

    def task_parameters(self, model: ControlModel, object_pose: ObjectPose) -> TaskParameters:
        """:meth:`parameters` as task parameters (their pseudo-inverse from an SVD of ``A``)."""
        A, b = self.parameters(model, object_pose)
        return TaskParameters(A, b, name=self.name)

    def describe(self) -> dict:
        """JSON description (model files), read back by :func:`frame_from_description`."""
        return {"kind": self.kind, "name": self.name}


class JointFrame(ConfigurationFrame):
    """(5.13) The skill's joint angles in a fixed frame: ``A = I``, ``b = 0``."""

    kind = "joints"

    def __init__(self, name: str = "joints"):
        super().__init__(name)
        self._identity: TaskParameters | None = None

    def bind(self, model: ControlModel, joints: Sequence[str]) -> None:
        super().bind(model, joints)
        A, b = jf.joint_space(self.columns.size)
        self._identity = TaskParameters(A, b, A_pinv=A, name=self.name)  # constant: I is its own inverse

    @property
    def local_dim(self) -> int:
        return self.columns.size

    def parameters(self, model: ControlModel, object_pose: ObjectPose) -> tuple[np.ndarray, np.ndarray]:
        return jf.joint_space(self.columns.size)

    def task_parameters(self, model: ControlModel, object_pose: ObjectPose) -> TaskParameters:
        return self._identity

    def local_data(self, model: ControlModel, q: np.ndarray, object_pose: ObjectPose) -> np.ndarray:
        return as_array(q, "q", (None, model.nq))[:, self._q].copy()


class PointsFrame(ConfigurationFrame):
    """(5.14)/(5.15) Poses of several points, absolute or relative to the object, through
    the damped pseudo-inverse of their stacked Jacobian (the upper-body Jacobian 5.19–5.21
    for two hands). Local coordinates: ``[x_i; e_i]`` of every point in the object's frame
    (``relative=True``) or the world's.

    Args:
        points: frame names of the robot definition (or links).
        relative: (5.15) if True, (5.14) otherwise.
        orientation: False for the points' positions only (local ``[x_i]``, 3 per point:
            the position rows of the operators).
        c: the orientation map's factor (2 exact, the default; 1 the thesis's (5.5)).
        damping: of the pseudo-inverse (:data:`tpgmm_wbc.learning.jacobian_frames.DAMPING`).
    """

    kind = "points"

    def __init__(
        self,
        points: Sequence[str],
        relative: bool = True,
        name: str | None = None,
        c: float = jf.EXACT,
        damping: float = jf.DAMPING,
        orientation: bool = True,
    ):
        points = list(points)
        if not points or len(set(points)) != len(points):
            raise InputError("points", "a non-empty list of distinct frame names", repr(points))
        super().__init__(name or ("object" if relative else "poses"))
        self.points = points
        self.relative = bool(relative)
        self.orientation = bool(orientation)
        self.c = float(c)
        self.damping = float(damping)
        #: (m, 4): each point's local quaternion hemisphere (set by learning)
        self.references = np.tile([1.0, 0.0, 0.0, 0.0], (len(points), 1))
        self._handles: list[int] = []

    def bind(self, model: ControlModel, joints: Sequence[str]) -> None:
        super().bind(model, joints)
        self._handles = [model.frame(p) for p in self.points]

    @property
    def width(self) -> int:
        """Local coordinates per point: 7 (pose) or 3 (position)."""
        return 7 if self.orientation else 3

    @property
    def local_dim(self) -> int:
        return self.width * len(self.points)

    def describe(self) -> dict:
        return {
            **super().describe(),
            "points": self.points,
            "relative": self.relative,
            "orientation": self.orientation,
            "c": self.c,
            "damping": self.damping,
            "references": self.references.tolist(),
        }

    # -- per tick ----------------------------------------------------------------------------
    def jacobian(self, model: ControlModel) -> np.ndarray:
        """The stacked Jacobian (6m, k) of the points over the skill's joints (5.19); (3m, k),
        the linear rows, for positions only."""
        return self._stacked(model, self._handles, 6 if self.orientation else 3)

    def _stacked(self, model: ControlModel, handles: Sequence[int], rows: int) -> np.ndarray:
        return np.vstack([model.frame_jacobian(h)[:rows, self._v] for h in handles])

    def _poses(self, model: ControlModel, object_pose: ObjectPose) -> tuple[np.ndarray, np.ndarray]:
        """Positions (m, 3) and orientations (m, 4), each quaternion in its reference's
        hemisphere as seen from the object."""
        positions = np.array([model.frame_position(h) for h in self._handles])
        orientations = np.array([model.frame_pose(h)[:4] for h in self._handles])
        local = qk.mul(qk.conj(self._object(object_pose)[1]), orientations)
        flip = np.sum(local * self.references, axis=-1) < 0
        orientations[flip] *= -1.0
        return positions, orientations

    def _object(self, object_pose: ObjectPose) -> ObjectPose:
        """The frame the local poses are in: the object's (relative) or the world's."""
        return object_pose if self.relative else IDENTITY_POSE

    def parameters(self, model: ControlModel, object_pose: ObjectPose) -> tuple[np.ndarray, np.ndarray]:
        return self._through(jf.damped_pinv(self.jacobian(model), self.damping), model, object_pose)

    def _through(self, P: np.ndarray, model: ControlModel, object_pose: ObjectPose) -> tuple[np.ndarray, np.ndarray]:
        """``(A, b)`` of the points' poses through the inverse ``P`` (k, 6m) (checked once: the
        object pose by the skill, the rest by construction)."""
        x_o, e_o = self._object(object_pose)
        if not self.orientation:
            positions = np.array([model.frame_position(h) for h in self._handles])
            return jf.stacked_positions(P, positions, model.q[self._q], np.asarray(x_o), np.asarray(e_o))
        positions, orientations = self._poses(model, object_pose)
        return jf.stacked_frames(P, positions, orientations, model.q[self._q], np.asarray(x_o), np.asarray(e_o), self.c)

    # -- learning ----------------------------------------------------------------------------
    def local_data(self, model: ControlModel, q: np.ndarray, object_pose: ObjectPose) -> np.ndarray:
        q = as_array(q, "q", (None, model.nq))
        x_o, e_o = self._object(object_pose)
        rotation, inverse = quat.to_matrix(e_o), qk.conj(np.asarray(e_o, float))
        out = np.empty((q.shape[0], self.local_dim))
        w = self.width
        for t, q_t in enumerate(q):
            model.update(q_t)
            for i, h in enumerate(self._handles):
                out[t, w * i : w * i + 3] = rotation.T @ (model.frame_position(h) - x_o)
                if self.orientation:
                    out[t, w * i + 3 : w * i + 7] = qk.mul(inverse, model.frame_pose(h)[:4])
        return self.signed(out)

    def signed(self, local: np.ndarray) -> np.ndarray:
        """``local`` (T, 7m) with every quaternion in its reference's hemisphere."""
        local = local.copy()
        if not self.orientation:
            return local
        for i in range(len(self.points)):
            e = local[:, 7 * i + 3 : 7 * i + 7]
            e[np.sum(e * self.references[i], axis=-1) < 0] *= -1.0
        return local

    def learn_references(self, local: Sequence[np.ndarray]) -> None:
        """Each point's hemisphere from demonstrations' local data (T_m, 7m): the sign-
        aligned mean of its quaternions (first sample of the first demonstration as seed)."""
        stacked = np.concatenate(list(local))
        if not self.orientation:
            return
        for i in range(len(self.points)):
            e = stacked[:, 7 * i + 3 : 7 * i + 7]
            seed = e[0]
            aligned = np.where((e @ seed < 0)[:, None], -e, e)
            mean = aligned.mean(axis=0)
            self.references[i] = mean / np.linalg.norm(mean)


class NullSpaceFrame(PointsFrame):
    """(5.17)/(5.18) Poses of secondary points in the null space of primary points.

    The secondary points' inverse is ``(J~ N)^+`` (``form="prioritised"``, the default: it
    moves a reachable secondary point to its target to first order) or the thesis's
    ``N J~^+`` (``"thesis"``); ``N`` is the null space of the primary points' stacked
    Jacobian. The primary task's motion is unchanged by this frame's candidate to first
    order (``docs/method.md`` §5).

    Args:
        primary: points whose motion has priority (e.g. both hands).
        points: the secondary points (e.g. the elbows), absolute (5.17, ``relative=False``,
            the default) or relative to the object (5.18).
        floor: singular values of ``J~ N`` (m/rad) below it get no step
            (:func:`~tpgmm_wbc.learning.jacobian_frames.secondary_inverse`).
    """

    kind = "null_space"

    def __init__(
        self,
        primary: Sequence[str],
        points: Sequence[str],
        relative: bool = False,
        form: str = "prioritised",
        name: str | None = None,
        c: float = jf.EXACT,
        damping: float = jf.DAMPING,
        orientation: bool = True,
        floor: float = jf.SINGULAR_FLOOR,
    ):
        if form not in ("prioritised", "thesis"):
            raise InputError("form", "'prioritised' or 'thesis'", repr(form))
        super().__init__(points, relative, name or "null_space", c, damping, orientation)
        self.floor = float(floor)
        self.primary = list(primary)
        if not self.primary:
            raise InputError("primary", "a non-empty list of frame names", repr(primary))
        self.form = form
        self._primary: list[int] = []

    def bind(self, model: ControlModel, joints: Sequence[str]) -> None:
        super().bind(model, joints)
        self._primary = [model.frame(p) for p in self.primary]

    def describe(self) -> dict:
        return {**super().describe(), "primary": self.primary, "form": self.form, "floor": self.floor}

    def parameters(self, model: ControlModel, object_pose: ObjectPose) -> tuple[np.ndarray, np.ndarray]:
        primary = self._stacked(model, self._primary, 6)  # the primary points' full poses
        P = jf.secondary_inverse(primary, self.jacobian(model), self.form, self.damping, self.floor)
        return self._through(P, model, object_pose)


def frame_from_description(description: dict) -> ConfigurationFrame:
    """A frame from :meth:`ConfigurationFrame.describe` (a model file's metadata).

    Raises:
        InputError: an unknown kind or missing keys.
    """
    try:
        kind = description["kind"]
        if kind == JointFrame.kind:
            return JointFrame(description["name"])
        common = {
            "relative": bool(description["relative"]),
            "name": description["name"],
            "c": float(description["c"]),
            "damping": float(description["damping"]),
            "orientation": bool(description.get("orientation", True)),
        }
        if kind == PointsFrame.kind:
            frame = PointsFrame(description["points"], **common)
        elif kind == NullSpaceFrame.kind:
            frame = NullSpaceFrame(
                description["primary"],
                description["points"],
                form=description["form"],
                floor=float(description.get("floor", jf.SINGULAR_FLOOR)),
                **common,
            )
        else:
            raise InputError("frame kind", "'joints', 'points' or 'null_space'", repr(kind))
        frame.references = as_array(description["references"], "references", (len(frame.points), 4))
        return frame
    except (KeyError, TypeError) as exc:
        raise InputError("frame description", "the keys written by describe()", f"{description!r} ({exc})") from None
