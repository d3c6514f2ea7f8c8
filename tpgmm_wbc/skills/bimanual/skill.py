"""Per-tick reproduction of a learned bimanual skill (thesis ch. 4): measured poses in,
desired hand velocities and task weights out.

Every tick (:meth:`BimanualSkill.step`, top to bottom):

1. **task parameters** from the measured hand poses: frame 1, "the other hand" (the
   right hand's pose for the left arm and vice versa, 4.3.2), and frame 2, the object
   (static, built once). The measured quaternions first get the sign of the hemisphere
   the model was trained on (nearest to the last attractor): frame 1 multiplies one
   hand's quaternion by the other's, so a sign flip of ``e^R`` (forward kinematics may
   return either sign) would flip the left hand's data in that frame and the product of
   frames would average ``q`` with ``-q``;
2. **TP-GMM product and GMR, per arm** at the current time (3.56, 3.41–3.46, information
   form, :class:`tpgmm_wbc.learning.online.OnlineTPGMR`): the attractor ``x_hat``, ``e_hat`` of
   each hand with its covariance; each quaternion attractor is normalised and given the
   sign nearest to the measured orientation (ch. 4.2.2, 4.3.1); its covariance is mapped
   into rotation-vector (angular velocity) coordinates, world axes
   (:func:`tpgmm_wbc.geometry.quaternion.tangent_covariance`);
3. **spring–dampers** (4.6, 4.8): ``a = Kp (x_hat - x) - Kv v`` and
   ``w_dot = Ko 2 log(e_hat * conj(e)) - Kw w``, integrated once per tick (semi-implicit
   Euler) into the desired pose ``x``, ``e`` and velocities ``v``, ``w``. The state starts
   at the measured pose; with ``compliance`` > 0 it is also drawn towards the measured
   pose every tick.

**Per arm.** The thesis learns one 15-D model of both arms "for compactness", in place of
one TP-GMM per arm (§4.3.2). We learn that one model (one EM, shared components) and
reproduce each arm from its marginal ``[t, x, e]`` in every frame (:func:`arm_model`):
the two per-arm TP-GMMs it stands for. Taking the product of the frames in all 15
dimensions instead is not the same: in frame 1 the two arms' local data are one relative
pose seen from either hand, so the model learns their near-deterministic correlation, and
with frame 1 moving with the measured hands the product then pins the *sum* of both
hands' motions to wherever the pair already is. That neutral direction, precise up to the
regularisation, lets the pair drift together and went unstable in physics with a
regularisation of 1e-5. With P = 1 the two ways give the same attractors (GMR of a fixed
frame only uses the marginals), which the tests check.

**Position and orientation, per frame.** By default, in every frame each hand's position
and orientation are independent given time (:func:`without_pose_coupling`; the frames'
``[t, x]`` and ``[t, e]`` marginals are the learned ones). With the learned cross-covariance
(``pose_coupling=True``), the product of frames trades position for orientation: in frame 1
the other hand's orientation spread across the demonstrations swings a hand's local
position on the lever arm between the hands, together with its local orientation, so the
product reads a displaced other hand as a turned one and turns the hand's orientation
attractor (on the sweeping model, about 0.8 rad per m of the right hand's displacement
along y). Closed through the measured poses, that coupling is what made P = 2 keep the
relative *angle* between the hands worse than P = 1 under a push (docs/sweeping.md).
With P = 1 it changes nothing (one fixed frame).

As a :class:`~tpgmm_wbc.skills.skill.Skill` (:meth:`BimanualSkill.update`, the control
loop's skill stage) the result goes into the QP through the one bridge
(:func:`tpgmm_wbc.skills.skill.apply`): each hand's desired pose as the target of its
position and orientation tasks (whose gains set the feedback), its velocity as their
feed-forward, and each task's weight as the learned precision ``Sigma^-1``.
(Driving the QP with the spring acting on the measured pose alone, ``compliance=1``, is
unstable on our position-servoed joints: their lag enters the spring–damper loop.)
"""

from __future__ import annotations

from dataclasses import dataclass
from time import perf_counter
from typing import TYPE_CHECKING

import numpy as np

from ...checks import as_array, check_positive
from ...errors import InputError
from ...geometry import quaternion as quat
from ...geometry import quaternion_kernels as qk
from ...learning.attractor import OrientationSpringDamper, PositionSpringDamper
from ...learning.gaussian import independent_given
from ...learning.online import ACTIVE, BORDER, NEAR, OnlineTPGMR
from ...learning.pose_frames import PoseFrameBuilder
from ...learning.tpgmm import TPGMM
from ..skill import Skill, TaskCommand
from .attractor_kernel import DONE, ZERO_QUATERNION, attractors_into, poses_pass
from .coupling import HandCoupling
from .layout import (
    LEFT_ORIENTATION,
    LEFT_POSITION,
    RIGHT_ORIENTATION,
    RIGHT_POSITION,
    TIME,
    Gains,
    HandTarget,
    hand_targets_of_checked,
)

if TYPE_CHECKING:
    from ...control.model import ControlModel


@dataclass
class HandCommand:
    """One hand's output of a tick.

    Attributes:
        target: the attractor and its covariances (:class:`~tpgmm_wbc.skills.bimanual.layout.HandTarget`).
        position: (3,) m and orientation: (4,): the desired pose (the spring–damper's state).
        velocity: (3,) m/s and angular_velocity: (3,) rad/s, world axes: desired velocities.
    """

    target: HandTarget
    position: np.ndarray
    orientation: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray


@dataclass
class SkillTiming:
    """Seconds of the last step: task parameters, TP-GMM (product + GMR), spring–dampers.

    The compiled tick (``BimanualSkill(compiled=True)``) builds the frames inside its one
    kernel call: ``frames`` is then 0 and ``tpgmm`` the whole of steps 1–2."""

    frames: float = 0.0
    tpgmm: float = 0.0
    dynamics: float = 0.0


SIDES = ("left", "right")
# Each arm's coordinates [t, x, e] in the 15-D layout [t, x^L, e^L, x^R, e^R].
ARM_DIMS = {
    "left": np.r_[TIME, LEFT_POSITION.start : LEFT_ORIENTATION.stop],
    "right": np.r_[TIME, RIGHT_POSITION.start : RIGHT_ORIENTATION.stop],
}


def arm_model(model: TPGMM, side: str) -> TPGMM:
    """The marginal of a 15-D bimanual TP-GMM over one arm's ``[t, x, e]`` (8-D) in every
    frame: same priors, the arm's rows of each component's means and covariances."""
    if side not in ARM_DIMS:
        raise InputError("side", "'left' or 'right'", repr(side))
    dims = ARM_DIMS[side]
    return TPGMM(
        model.priors, [m[:, dims] for m in model.means], [c[:, dims[:, None], dims] for c in model.covariances]
    )


# An arm's coordinates [t, x, e] in its 8-D model.
ARM_TIME, ARM_POSITION, ARM_ORIENTATION = np.arange(1), np.arange(1, 4), np.arange(4, 8)


def without_pose_coupling(arm: TPGMM) -> TPGMM:
    """An arm's model (8-D, :func:`arm_model`) with position and orientation independent
    given time in every frame and component (:func:`tpgmm_wbc.learning.gaussian.independent_given`):
    each frame's ``[t, x]`` and ``[t, e]`` marginals, hence the GMR of every fixed frame,
    are unchanged; only the product of frames no longer trades one for the other."""
    if set(arm.local_dims) != {8}:
        raise InputError("arm", "an arm's 8-D [t, x, e] model (arm_model)", f"dimensions {arm.local_dims}")
    return TPGMM(
        arm.priors, arm.means, [independent_given(c, ARM_TIME, ARM_POSITION, ARM_ORIENTATION) for c in arm.covariances]
    )


def _checked_poses(
    left_position: object, left_orientation: object, right_position: object, right_orientation: object
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(x_L, e_L, x_R, e_R)``: finite (3,) positions and unit (4,) quaternions, or a named error.

    Poses that pass with a margin (unit norms within half the tolerance) are accepted by a few
    operations on all four at once; any other goes through the named checks, which decide."""
    try:
        poses = [
            np.asarray(v, dtype=float) for v in (left_position, left_orientation, right_position, right_orientation)
        ]
    except (TypeError, ValueError):
        poses = None
    if poses is not None and [v.shape for v in poses] == [(3,), (4,), (3,), (4,)]:
        xl, el, xr, er = poses
        # NaN fails every comparison: the named checks report it
        if poses_pass(xl, el, xr, er, 0.5 * quat.UNIT_ATOL):
            return xl, el, xr, er
    return (
        as_array(left_position, "left_position", (3,)),
        quat.check_unit(left_orientation, "left_orientation"),
        as_array(right_position, "right_position", (3,)),
        quat.check_unit(right_orientation, "right_orientation"),
    )


class BimanualSkill(Skill):
    """A learned bimanual TP-GMM over ``[t, x^L, e^L, x^R, e^R]`` driving both hands.

    As a :class:`~tpgmm_wbc.skills.skill.Skill` (:meth:`update`, called by the control loop
    each tick) it reads both hands' measured poses from the kinematics and returns, for each
    hand's position and orientation task, the spring–damper's pose as the target, its
    velocity as the feed-forward and the attractor's covariance (orientation: rotation
    vector, world axes) for the weight.

    Args:
        model: the TP-GMM (15-D, frames: ``(other hand, object)`` when P = 2, ``(object,)``
            when P = 1).
        object_position: (3,) m; object_orientation: (4,): the object's pose (base frame).
        gains: the spring–dampers' gains (default: the thesis's, §4.3.1).
        compliance: per tick, the fraction by which the spring–damper's pose moves to the
            measured pose before it is stepped (0: the state evolves on its own and the QP
            tracks it; 1: the spring acts on the measured pose itself).
        pose_coupling: keep the learned covariance between each hand's position and
            orientation given time in every frame (default False: independent, see the
            module's docstring).
        frames: the hands' frames of the robot, per side (default :attr:`FRAMES`).
        tasks: per side, the names of the hand's position and orientation tasks (default
            :attr:`TASKS`).
        delay: s of loop time before the skill's clock starts (its time input is held at 0:
            the robot settles at the start pose).
        compiled: steps 1–2 by one compiled kernel
            (:func:`tpgmm_wbc.skills.bimanual.attractor_kernel.attractors_into`); False: by
            the numpy path, its reference (the same numbers to rounding).

    Attributes:
        springs: per side, the position and orientation spring–dampers (4.6, 4.8)
            (:class:`~tpgmm_wbc.learning.attractor.PositionSpringDamper`,
            :class:`~tpgmm_wbc.learning.attractor.OrientationSpringDamper`); None until the
            first step, which starts them at the measured pose, at rest.
        timing: the last step's :class:`SkillTiming`.
        last: the last :meth:`update`'s ``{"left": HandCommand, "right": HandCommand, "t": s}``.
    """

    name = "bimanual"
    FRAMES = {"left": "left_tool", "right": "right_tool"}
    TASKS = {"left": ("left_position", "left_orientation"), "right": ("right_position", "right_orientation")}

    def __init__(
        self,
        model: TPGMM,
        object_position: object,
        object_orientation: object,
        gains: Gains = Gains(),
        compliance: float = 0.0,
        pose_coupling: bool = False,
        frames: dict[str, str] | None = None,
        tasks: dict[str, tuple[str, str]] | None = None,
        delay: float = 0.0,
        compiled: bool = True,
    ):
        if not (0.0 <= compliance <= 1.0):
            raise InputError("compliance", "a fraction in [0, 1]", repr(compliance))
        if model.n_frames not in (1, 2) or set(model.local_dims) != {15}:
            raise InputError(
                "model",
                "a 15-D bimanual TP-GMM with 1 (object) or 2 (other hand, object) frames",
                f"{model.n_frames} frames of dimensions {model.local_dims}",
            )
        self.compliance = float(compliance)
        self.model = model
        self.with_other_hand = model.n_frames == 2
        self.gains = gains
        self.pose_coupling = bool(pose_coupling)
        arms = {side: arm_model(model, side) for side in SIDES}
        if not self.pose_coupling:
            arms = {side: without_pose_coupling(arm) for side, arm in arms.items()}
        # Both arms in one batch: one set of array operations per tick for the two products;
        # the object frame is fixed (OnlineTPGMR.fix_frames), frame 1 moves every tick.
        self.compiled = bool(compiled)
        self._arms = OnlineTPGMR([arms[side] for side in SIDES], in_dims=(0,), compiled=self.compiled)
        self._builder = PoseFrameBuilder(1)  # frames of one pose block: [t, x, e]
        # The same frames with the dimensions as OnlineTPGMR.step_moving_checked takes them.
        self._tick_builder = PoseFrameBuilder(1, order=self._arms.order, compiled=self.compiled)
        self._no_moving_frame = (np.zeros((2, 0, 8, 8)), np.zeros((2, 0, 8)))  # P = 1: the object only
        # The compiled tick's work space: its moving frames and inputs (as step_moving_checked
        # takes them, for the reference path when it must decide) and GMR outputs.
        moving = int(self.with_other_hand)
        self._work = (np.zeros((2, moving, 8, 8)), np.zeros((2, moving, 8)), np.zeros((2, 1)))
        self._gmr = (np.zeros((2, 7)), np.zeros((2, 7, 7)))
        self.set_object(object_position, object_orientation)
        self.frames = dict(self.FRAMES if frames is None else frames)
        self.tasks = dict(self.TASKS if tasks is None else tasks)
        if set(self.frames) != set(SIDES) or set(self.tasks) != set(SIDES):
            raise InputError(
                "frames, tasks", "one entry per side (left, right)", f"{sorted(self.frames)}, {sorted(self.tasks)}"
            )
        self.task_names = tuple(name for side in SIDES for name in self.tasks[side])
        if not (np.isfinite(delay) and delay >= 0.0):
            raise InputError("delay", "a non-negative number of seconds", repr(delay))
        self.delay = float(delay)
        self.timing = SkillTiming()
        self.last: dict[str, object] = {}
        self._handles: dict[str, int] = {}
        self._hemisphere = self._model_orientations()
        self.reset()

    def set_object(self, position: object, orientation: object) -> None:
        """Move the object frame (frame 2, or the only frame when P = 1)."""
        p = as_array(position, "object_position", (3,))
        e = quat.check_unit(orientation, "object_orientation")
        A, b = self._builder.build(p[None, None], e[None, None])
        # The object frame of each arm, fixed: (2 arms, 1, 8, 8) and (2, 1, 8); A^+ = A^T.
        self._arms.fix_frames(np.repeat(np.swapaxes(A, -1, -2)[None], 2, axis=0), np.repeat(b[None], 2, axis=0))
        self.object_position, self.object_orientation = p.copy(), e.copy()

    def reset(self) -> None:
        """Spring–dampers unset (the next step starts them at the measured pose, at rest);
        measured quaternion signs referred to the model again."""
        self.springs: dict[str, tuple[PositionSpringDamper, OrientationSpringDamper] | None] = {s: None for s in SIDES}
        self._references = np.stack([self._hemisphere[side] for side in SIDES])  # (2, 4), left then right

    def _start_springs(self, side: str, position: np.ndarray, orientation: np.ndarray) -> None:
        kp, kv, ko, kw = self.gains.of(side)
        self.springs[side] = (PositionSpringDamper(kp, kv, position), OrientationSpringDamper(ko, kw, orientation))

    def _model_orientations(self) -> dict[str, np.ndarray]:
        """Each hand's mean orientation in the base frame as the object frame sees it (the
        prior-weighted mean of the components' local quaternions): the training hemisphere."""
        j = self.model.n_frames - 1  # the object frame
        local = self.model.priors @ self.model.means[j]
        out = {}
        for side, block in (("left", LEFT_ORIENTATION), ("right", RIGHT_ORIENTATION)):
            q = local[block] / check_positive(np.linalg.norm(local[block]), f"model's mean {side} quaternion")
            out[side] = quat.multiply(self.object_orientation, q)
        return out

    def attractors(
        self,
        time: float,
        left_position: object,
        left_orientation: object,
        right_position: object,
        right_orientation: object,
    ) -> tuple[HandTarget, HandTarget]:
        """Steps 1–2: the frames from the measured poses and the GMR attractors at ``time`` s."""
        return self._attractors(
            float(time), *_checked_poses(left_position, left_orientation, right_position, right_orientation)
        )

    def _attractors(
        self, time: float, xl: np.ndarray, el: np.ndarray, xr: np.ndarray, er: np.ndarray
    ) -> tuple[HandTarget, HandTarget]:
        """:meth:`attractors` of checked poses (finite (3,) positions, unit (4,) quaternions)."""
        if self.compiled:
            return self._compiled_attractors(time, xl, el, xr, er)
        return self._reference_attractors(time, xl, el, xr, er)

    def _compiled_attractors(
        self, time: float, xl: np.ndarray, el: np.ndarray, xr: np.ndarray, er: np.ndarray
    ) -> tuple[HandTarget, HandTarget]:
        """:meth:`_attractors` by one kernel call; where it cannot decide, the reference path's
        steps from the kernel's frames (the product and GMR, or the named error of a zero
        quaternion attractor)."""
        start = perf_counter()
        positions, orientations = np.empty((2, 3)), np.empty((2, 4))
        position_covariances, tangents = np.empty((2, 3, 3)), np.empty((2, 3, 3))
        W, b, x = self._work
        means, covariances = self._gmr
        status = attractors_into(
            time,
            xl,
            el,
            xr,
            er,
            self._references,
            *self._arms.moving_terms(),
            self._tick_builder.position,
            NEAR,
            ACTIVE,
            BORDER,
            W,
            b,
            x,
            means,
            covariances,
            positions,
            orientations,
            position_covariances,
            tangents,
        )
        if status != DONE:
            measured = qk.nearest_sign(np.stack([el, er]), self._references)
            if status != ZERO_QUATERNION:
                means, covariances = self._arms.step_moving_checked(W, b, x)
            left, right = hand_targets_of_checked(means, covariances, measured)  # or its named error
            self._references = np.stack([left.orientation, right.orientation])
        else:
            left = HandTarget(positions[0], orientations[0], position_covariances[0], tangents[0])
            right = HandTarget(positions[1], orientations[1], position_covariances[1], tangents[1])
        self.timing.frames, self.timing.tpgmm = 0.0, perf_counter() - start
        return left, right

    def _reference_attractors(
        self, time: float, xl: np.ndarray, el: np.ndarray, xr: np.ndarray, er: np.ndarray
    ) -> tuple[HandTarget, HandTarget]:
        """:meth:`_attractors` by numpy, the reference of the compiled tick."""
        start = perf_counter()
        measured = qk.nearest_sign(np.stack([el, er]), self._references)  # (2, 4), left then right
        if self.with_other_hand:
            # frame 1: the left arm's is the right hand's pose and vice versa (4.3.2)
            A, b = self._tick_builder.build_checked(np.stack([xr, xl])[:, None], measured[::-1, None])
            W, b = np.swapaxes(A, -1, -2)[:, None], b[:, None]
        else:
            W, b = self._no_moving_frame
        middle = perf_counter()
        means, covariances = self._arms.step_moving_checked(W, b, np.full((2, 1), time))
        left, right = hand_targets_of_checked(means, covariances, measured)
        self._references = np.stack([left.orientation, right.orientation])
        end = perf_counter()
        self.timing.frames, self.timing.tpgmm = middle - start, end - middle
        return left, right

    def coupling(
        self,
        time: float,
        left_position: object,
        left_orientation: object,
        right_position: object,
        right_orientation: object,
        step: float = 1e-5,
    ) -> HandCoupling:
        """How each hand's attractor follows the other hand's measured pose at ``time`` s and
        these poses: central differences (``step`` m and rad) of :meth:`attractors`, on
        positions and on rotation vectors, base-frame axes
        (:class:`~tpgmm_wbc.skills.bimanual.coupling.HandCoupling`). Zero with P = 1. The skill's state
        (spring–dampers, quaternion sign references) is left as it was."""
        step = check_positive(step, "step")
        base = list(_checked_poses(left_position, left_orientation, right_position, right_orientation))
        saved, timing = self._references.copy(), SkillTiming(**vars(self.timing))

        def attractor(side: str, pose: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
            self._references = saved.copy()
            targets = dict(zip(SIDES, self.attractors(time, *pose)))
            return targets[side].position, targets[side].orientation

        jacobians = {}
        # The left attractor against the right hand's pose (pose[2:4]), and the other way round.
        for follower, offset in (("left", 2), ("right", 0)):
            J = np.zeros((6, 6))
            for j in range(6):
                ends = []
                for sign in (1.0, -1.0):
                    pose = list(base)
                    delta = np.zeros(3)
                    delta[j % 3] = sign * step
                    if j < 3:
                        pose[offset] = base[offset] + delta
                    else:  # a rotation by delta about the base axes: exp(delta / 2) * e
                        pose[offset + 1] = qk.mul(qk.exp(0.5 * delta), base[offset + 1])
                    ends.append(attractor(follower, pose))
                (x_plus, e_plus), (x_minus, e_minus) = ends
                J[:3, j] = (x_plus - x_minus) / (2 * step)
                J[3:, j] = 2 * qk.log(qk.nearest_sign(qk.mul(e_plus, qk.conj(e_minus)), quat.IDENTITY)) / (2 * step)
            jacobians[follower] = J
        self._references, self.timing = saved, timing
        return HandCoupling(jacobians["left"], jacobians["right"])

    def step(
        self,
        time: float,
        dt: float,
        left_position: object,
        left_orientation: object,
        right_position: object,
        right_orientation: object,
    ) -> tuple[HandCommand, HandCommand]:
        """One tick: attractors (steps 1–2), then the spring–dampers (step 3) over ``dt`` s.

        Args:
            time: s since the skill started (the model's input).
            dt: s, the control tick.
            left_position, right_position: measured (3,) m, base frame.
            left_orientation, right_orientation: measured unit quaternions (4,).

        Returns:
            ``(left, right)`` :class:`HandCommand`.
        """
        dt = check_positive(dt, "dt")
        return self._step(
            float(time), dt, *_checked_poses(left_position, left_orientation, right_position, right_orientation)
        )

    def _step(
        self, time: float, dt: float, xl: np.ndarray, el: np.ndarray, xr: np.ndarray, er: np.ndarray
    ) -> tuple[HandCommand, HandCommand]:
        """:meth:`step` of checked arguments (``dt`` > 0, poses as :meth:`_attractors` takes)."""
        targets = self._attractors(time, xl, el, xr, er)
        start = perf_counter()
        measured = {"left": (xl, el), "right": (xr, er)}
        beta = self.compliance
        out = []
        for side, target in zip(SIDES, targets):
            x_m, e_m = measured[side]
            if self.springs[side] is None:  # the state starts at the measured pose, at rest
                self._start_springs(side, x_m, quat.nearest_sign(e_m, target.orientation))
            position, orientation = self.springs[side]
            if beta > 0.0:  # the state gives way to the measured pose (an admittance)
                position.position = position.position + beta * (x_m - position.position)
                e = orientation.orientation
                pull = qk.log(quat.nearest_sign(qk.mul(e_m, qk.conj(e)), quat.IDENTITY))
                orientation.orientation = qk.mul(qk.exp(beta * pull), e)
            # (4.6), (4.8), semi-implicit Euler: velocity first, then the pose with it
            x, v = position.advance(target.position, dt)  # the attractors are checked GMR outputs
            e, w = orientation.advance(target.orientation, dt)
            out.append(HandCommand(target, x, e, v, w))
        self.timing.dynamics = perf_counter() - start
        return out[0], out[1]

    # -- the thesis's impedance loop (tpgmm_wbc.runtime.impedance) ------------------------
    def impedance_targets(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Hand frame -> the last update's attractor ``(x_hat (3,) m, e_hat (4,))``, in the
        control model's world frame (the base frame of a mounted robot): what a torque-level
        spring–damper (4.6, 4.8) pulls each hand toward. Empty before the first update."""
        if not self.last:
            return {}
        return {
            self.frames[side]: (self.last[side].target.position, self.last[side].target.orientation) for side in SIDES
        }

    def impedance_gains(self) -> dict[str, tuple[float, float, float, float]]:
        """Hand frame -> the spring–dampers' gains ``(Kp, Kv, Ko, Kw)`` (thesis §4.3.1), as
        the impedance's stiffness N/m, damping N s/m, rotational stiffness N m/rad and damping
        N m s/rad."""
        return {self.frames[side]: self.gains.of(side) for side in SIDES}

    # -- the control loop's stage 4 (tpgmm_wbc.skills.skill.Skill) -------------------------
    def start(self, model: ControlModel) -> None:
        """Resolve the hands' frames in the loop's kinematics; spring–dampers unset."""
        self._handles = {side: model.frame(frame) for side, frame in self.frames.items()}
        self.reset()

    def update(self, time: float, dt: float, model: ControlModel) -> dict[str, TaskCommand]:
        """One tick from the measured hand poses (``model`` at the measured joints): the skill's
        time is ``max(time - delay, 0)``; returns the four hand tasks' commands."""
        if not self._handles:
            self._handles = {side: model.frame(frame) for side, frame in self.frames.items()}
        poses = {side: model.frame_pose(h) for side, h in self._handles.items()}  # wxyz_xyz, measured
        t = max(time - self.delay, 0.0)
        # The kinematics of a measured state the loop found finite: finite positions and unit
        # quaternions (a frame pose is wxyz_xyz), so the per-tick path skips the checks.
        left, right = poses["left"], poses["right"]
        commands = self._step(t, check_positive(dt, "dt"), left[4:], left[:4], right[4:], right[:4])
        self.last = {"left": commands[0], "right": commands[1], "t": t}
        out = {}
        for side, command in zip(SIDES, commands):
            position_task, orientation_task = self.tasks[side]
            target = command.target
            out[position_task] = TaskCommand(command.position, command.velocity, target.position_covariance)
            out[orientation_task] = TaskCommand(
                command.orientation, command.angular_velocity, target.orientation_covariance
            )
        return out
