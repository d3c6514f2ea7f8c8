"""Both hands' poses in one TP-GMM: the data layout and frames of thesis §4.3.2.

A datapoint is ``xi = [t, x^L, e^L, x^R, e^R]`` (15-D: time, then for the left and the
right hand a position (3, m) and a unit quaternion ``[w, x, y, z]`` (4), base frame). The
learned quantity is the *attractor* of each hand (4.7, 4.9), not the pose itself. Two
frames (4.3.2):

- frame 1, "the other hand": the left hand's coordinates are expressed in the right
  hand's frame and vice versa, ``b_1 = [0, x^R, 0_4, x^L, 0_4]``,
  ``A_1 = blkdiag(1, R^R, Hplus(e^R), R^L, Hplus(e^L))``, from the *measured* poses —
  updated every tick, which is what couples the arms;
- frame 2, the object (e.g. the area to sweep): ``b_2 = [0, x_O, 0_4, x_O, 0_4]``,
  ``A_2 = blkdiag(1, R_O, Hplus(e_O), R_O, Hplus(e_O))``.

At run time the GMR output (14-D) splits back into per-hand attractors with covariances;
the orientation covariance, learned in quaternion space, maps into the space of angular
velocities where the controller's orientation task lives
(:func:`tpgmm_wbc.geometry.quaternion.tangent_covariance`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...checks import as_array, check_positive
from ...errors import InputError
from ...geometry import quaternion as quat
from ...geometry import quaternion_kernels as qk
from ...learning import attractor as ds
from ...learning.demonstration import Demonstration
from ...learning.pose_frames import pose_task_parameters
from ...learning.task_parameters import TaskParameters

DIM = 15
TIME = 0
LEFT_POSITION, LEFT_ORIENTATION = slice(1, 4), slice(4, 8)
RIGHT_POSITION, RIGHT_ORIENTATION = slice(8, 11), slice(11, 15)


@dataclass(frozen=True)
class Gains:
    """Spring–damper gains of both arms (4.6, 4.8); defaults are the thesis's (§4.3.1)."""

    left_kp: float = ds.LEFT_ARM_KP
    left_kv: float = ds.LEFT_ARM_KV
    right_kp: float = ds.RIGHT_ARM_KP
    right_kv: float = ds.RIGHT_ARM_KV
    ko: float = ds.ORIENTATION_KO
    kw: float = ds.ORIENTATION_KW

    def of(self, side: str) -> tuple[float, float, float, float]:
        """One arm's ``(Kp, Kv, Ko, Kw)``; ``side`` is ``"left"`` or ``"right"``."""
        if side == "left":
            return self.left_kp, self.left_kv, self.ko, self.kw
        if side == "right":
            return self.right_kp, self.right_kv, self.ko, self.kw
        raise InputError("side", "'left' or 'right'", repr(side))


@dataclass(frozen=True)
class HandTarget:
    """One hand's share of a GMR output, in the base frame.

    Attributes:
        position: attractor ``x_hat`` (3,), m.
        orientation: attractor ``e_hat`` (4,), unit quaternion (normalised GMR output).
        position_covariance: (3, 3), m^2.
        orientation_covariance: (3, 3), rad^2, in angular-velocity (rotation-vector)
            coordinates, world axes; see :func:`tpgmm_wbc.geometry.quaternion.tangent_covariance`.
    """

    position: np.ndarray
    orientation: np.ndarray
    position_covariance: np.ndarray
    orientation_covariance: np.ndarray


def other_hand_frame(
    left_position: object, left_orientation: object, right_position: object, right_orientation: object
) -> TaskParameters:
    """Frame 1 of (4.3.2) from the hands' poses, ``(3,)``/``(4,)`` or per step ``(T, 3)``/``(T, 4)``."""
    xl = as_array(left_position, "left_position", (..., 3))
    xr = as_array(right_position, "right_position", (..., 3))
    el = as_array(left_orientation, "left_orientation", (..., 4))
    er = as_array(right_orientation, "right_orientation", (..., 4))
    # The left hand's block takes the right hand's pose and vice versa.
    return pose_task_parameters(np.stack([xr, xl], axis=-2), np.stack([er, el], axis=-2), name="other hand")


def object_frame(position: object, orientation: object, n_steps: int | None = None) -> TaskParameters:
    """Frame 2 of (4.3.2): the object's pose ``(3,)``, ``(4,)`` for both hands' blocks,
    repeated over ``n_steps`` if given."""
    p = as_array(position, "object position", (3,))
    e = as_array(orientation, "object orientation", (4,))
    positions, orientations = np.stack([p, p]), np.stack([e, e])
    if n_steps is not None:
        positions = np.repeat(positions[None], n_steps, axis=0)
        orientations = np.repeat(orientations[None], n_steps, axis=0)
    return pose_task_parameters(positions, orientations, name="object")


def attractor_demonstration(
    time: object,
    left_position: object,
    left_orientation: object,
    right_position: object,
    right_orientation: object,
    object_position: object,
    object_orientation: object,
    gains: Gains = Gains(),
    with_other_hand: bool = True,
    reference: object = quat.IDENTITY,
    metadata: dict | None = None,
) -> Demonstration:
    """A recorded bimanual demonstration turned into learning data (4.7, 4.9, 4.3.2).

    Args:
        time: ``(T,)`` s, uniformly sampled.
        left_position, right_position: ``(T, 3)`` m, base frame.
        left_orientation, right_orientation: ``(T, 4)`` unit quaternions, any signs.
        object_position, object_orientation: the object's (static) pose ``(3,)``, ``(4,)``.
        gains: spring–damper gains for the attractors.
        with_other_hand: include frame 1 (P = 2); otherwise only the object (P = 1).
        reference: the sign of each hand's first quaternion is chosen nearest to this
            one, then each sequence is made sign-continuous (ch. 4.3.1), so that all
            demonstrations lie on one hemisphere.

    Returns:
        a :class:`~tpgmm_wbc.learning.demonstration.Demonstration` whose data are
        ``[t, x_hat^L, e_hat^L, x_hat^R, e_hat^R]`` and whose frames are built from the
        smoothed measured poses.
    """
    t = as_array(time, "time", (None,))
    steps = np.diff(t)
    if steps.size == 0 or steps.min() <= 0 or np.ptp(steps) > 1e-6 * steps.mean():
        raise InputError("time", "uniformly sampled, increasing time stamps")
    dt = float(steps.mean())
    ref = quat.check_unit(reference, "reference")
    hands = {}
    for side, x, e, kp, kv in (
        ("left", left_position, left_orientation, gains.left_kp, gains.left_kv),
        ("right", right_position, right_orientation, gains.right_kp, gains.right_kv),
    ):
        x = as_array(x, f"{side}_position", (t.size, 3))
        e = quat.check_unit(e, f"{side}_orientation")
        e = quat.make_continuous(e if np.dot(e[0], ref) >= 0 else -e)
        position = ds.position_attractor_from_demonstration(x, dt, kp, kv)
        orientation = ds.orientation_attractor_from_demonstration(e, dt, gains.ko, gains.kw)
        hands[side] = (position, orientation)
    (pl, ol), (pr, orr) = hands["left"], hands["right"]
    data = np.column_stack([t, pl.attractor, ol.attractor, pr.attractor, orr.attractor])
    frames = [object_frame(object_position, object_orientation, t.size)]
    if with_other_hand:
        frames.insert(0, other_hand_frame(pl.value, ol.value, pr.value, orr.value))
    meta = {"gains": gains.__dict__, "dt": dt, **(metadata or {})}
    return Demonstration(t, data, frames, metadata=meta)


def hand_target(mean: object, covariance: object, reference: object | None = None) -> HandTarget:
    """One hand's attractor and covariances from a GMR output over its ``[x, e]`` (7-D).

    Args:
        mean: (7,) GMR mean of ``[x, e]``.
        covariance: (7, 7).
        reference: optional measured orientation (4,): the attractor's sign is chosen
            nearest to it, so the orientation task never turns the long way round (ch. 4.3.1).
    """
    mu = as_array(mean, "mean", (7,))
    sigma = as_array(covariance, "covariance", (7, 7))
    norm = check_positive(float(np.linalg.norm(mu[3:])), "|quaternion mean|")
    return hand_target_of_checked(
        mu, sigma, norm, None if reference is None else as_array(reference, "reference", (4,))
    )


def hand_target_of_checked(mu: np.ndarray, sigma: np.ndarray, norm: float, reference: np.ndarray | None) -> HandTarget:
    """:func:`hand_target` of inputs already checked (the per-tick path): ``mu`` (7,),
    ``sigma`` (7, 7), ``norm = |mu[3:]| > 0``, ``reference`` (4,) or None."""
    e = mu[3:] / norm
    if reference is not None:
        e = qk.nearest_sign(e, reference)
    return HandTarget(
        mu[:3].copy(), e, sigma[:3, :3].copy(), qk.tangent_covariance(mu[3:], sigma[3:, 3:], norm, "world")
    )


def hand_targets_of_checked(
    means: np.ndarray, covariances: np.ndarray, references: np.ndarray
) -> tuple[HandTarget, HandTarget]:
    """Both hands' :func:`hand_target_of_checked` at once (the per-tick path): ``means (2, 7)``,
    ``covariances (2, 7, 7)`` (each hand's GMR output over its ``[x, e]``), measured
    ``references (2, 4)``; ``(left, right)``. The same arithmetic on a batch of two.

    Raises:
        InputError: as :func:`hand_target`, naming the hand, for a zero quaternion mean.
    """
    mu = means[:, 3:]
    norms = np.sqrt(np.einsum("hi,hi->h", mu, mu))
    if not norms.min() > 0.0:  # the per-hand path names the hand
        for side, mean, covariance, reference in zip(("left", "right"), means, covariances, references):
            norm = check_positive(float(np.linalg.norm(mean[3:])), f"|{side} quaternion attractor|")
            hand_target_of_checked(mean, covariance, norm, reference)
    unit = mu / norms[:, None]
    e = qk.nearest_sign(unit, references)
    jacobian = 2.0 * qk.hminus(qk.conj(unit))[:, 1:, :] / norms[:, None, None]  # as qk.tangent_covariance
    tangent = jacobian @ covariances[:, 3:, 3:] @ np.swapaxes(jacobian, -1, -2)
    tangent = 0.5 * (tangent + np.swapaxes(tangent, -1, -2))
    positions, position_covariances = means[:, :3].copy(), covariances[:, :3, :3].copy()
    return (
        HandTarget(positions[0], e[0], position_covariances[0], tangent[0]),
        HandTarget(positions[1], e[1], position_covariances[1], tangent[1]),
    )


def split_output(
    mean: object, covariance: object, reference: tuple[object, object] | None = None
) -> tuple[HandTarget, HandTarget]:
    """Per-hand attractors and covariances from a GMR output over ``xi[1:]`` (14-D).

    Args:
        mean: (14,) GMR mean of ``[x^L, e^L, x^R, e^R]``.
        covariance: (14, 14).
        reference: optional ``(e^L, e^R)`` measured orientations (see :func:`hand_target`).

    Returns:
        ``(left, right)`` :class:`HandTarget`.
    """
    mu = as_array(mean, "mean", (DIM - 1,))
    sigma = as_array(covariance, "covariance", (DIM - 1, DIM - 1))
    left, right = slice(0, 7), slice(7, 14)
    return (
        hand_target(mu[left], sigma[left, left], None if reference is None else reference[0]),
        hand_target(mu[right], sigma[right, right], None if reference is None else reference[1]),
    )
