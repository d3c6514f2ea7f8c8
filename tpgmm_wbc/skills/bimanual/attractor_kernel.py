"""Compiled per-tick attractors of both arms: steps 1–2 of
:class:`tpgmm_wbc.skills.bimanual.skill.BimanualSkill` in one call.

From the measured hand poses to both hands' attractors and covariances (``docs/method.md``
§4): the measured quaternions get the sign nearest to the last attractors,
frame 1 "the other hand" (4.3.2) is built for each arm
(:func:`tpgmm_wbc.learning.pose_frames.pose_frame_into`), both arms' products and GMRs run at
the current time (3.56, 3.41–3.46, :func:`tpgmm_wbc.learning.online_kernel.moving_step`),
and each quaternion attractor is normalised, given the sign nearest to the measured
orientation and its covariance mapped to rotation-vector coordinates, world axes
(:func:`tpgmm_wbc.geometry.quaternion_kernels.tangent_covariance_into`). The numpy path of
the skill (``BimanualSkill(compiled=False)``) is the reference.

numba's on-disk cache of :func:`attractors_into` is keyed to this file only: after editing a
kernel it calls (``learning/online_kernel.py``, ``learning/pose_frames.py``,
``geometry/quaternion_kernels.py``) delete this package's ``__pycache__/*.nbi``, ``*.nbc``
(or touch this file), or the old code keeps running.
"""

from __future__ import annotations

import math

import numpy as np

from ...compiled import kernel
from ...geometry.quaternion_kernels import tangent_covariance_into, unit_attractor_into
from ...learning.online_kernel import moving_step
from ...learning.pose_frames import pose_frame_into

# Return values of attractors_into.
DONE, REFERENCE_STEP, ZERO_QUATERNION = 0, 1, 2


@kernel
def poses_pass(xl: np.ndarray, el: np.ndarray, xr: np.ndarray, er: np.ndarray, margin: float) -> bool:
    """Whether ``(3,)`` positions ``xl``, ``xr`` are finite (``|xl|^2 + |xr|^2`` is) and
    ``(4,)`` quaternions ``el``, ``er`` have unit norms within ``margin`` (NaN fails): the
    skill's fast acceptance of measured poses, in one call."""
    unit = True
    for e in (el, er):
        squared = 0.0
        for i in range(4):
            squared += e[i] * e[i]
        unit &= abs(math.sqrt(squared) - 1.0) <= margin
    squared = 0.0
    for i in range(3):
        squared += xl[i] * xl[i] + xr[i] * xr[i]
    return unit and math.isfinite(squared)


@kernel
def attractors_into(
    time: float,
    xl: np.ndarray,
    el: np.ndarray,
    xr: np.ndarray,
    er: np.ndarray,
    references: np.ndarray,
    lam_fixed: np.ndarray,
    eta_fixed: np.ndarray,
    precision: np.ndarray,
    p_mu: np.ndarray,
    log_priors: np.ndarray,
    position: np.ndarray,
    near: float,
    active: float,
    border: float,
    W: np.ndarray,
    b: np.ndarray,
    x: np.ndarray,
    means: np.ndarray,
    covariances: np.ndarray,
    positions: np.ndarray,
    orientations: np.ndarray,
    position_covariances: np.ndarray,
    tangents: np.ndarray,
) -> int:
    """Both arms' attractors at ``time`` s from checked measured poses.

    Args:
        time: the model's input, s.
        xl, xr: ``(3,)`` measured hand positions, m; el, er: ``(4,)`` unit quaternions.
        references: ``(2, 4)`` the last attractors' orientations (left, right); set to the new
            ones on success.
        lam_fixed, eta_fixed, precision, p_mu, log_priors: the batch of both arms'
            :meth:`~tpgmm_wbc.learning.online.OnlineTPGMR.moving_terms` (``B = 2``; ``M = 1``
            moving frame, the other hand, or ``M = 0``).
        position: ``(8,)`` where each of an arm's dimensions ``[t, x, e]`` lands in the
            order of :attr:`~tpgmm_wbc.learning.online.OnlineTPGMR.order`.
        near, active, border: :data:`~tpgmm_wbc.learning.online.NEAR`,
            :data:`~tpgmm_wbc.learning.online.ACTIVE`, :data:`~tpgmm_wbc.learning.online.BORDER`.
        W, b, x: written, the moving frames ``(2, M, 8, 8)``, ``(2, M, 8)`` and inputs
            ``(2, 1)`` as :meth:`~tpgmm_wbc.learning.online.OnlineTPGMR.step_moving_checked`
            takes them (for the reference path when it must decide).
        means, covariances: written, ``(2, 7)``, ``(2, 7, 7)``: each arm's GMR output over
            ``[x, e]``.
        positions, orientations, position_covariances, tangents: written, ``(2, 3)``,
            ``(2, 4)``, ``(2, 3, 3)``, ``(2, 3, 3)``: the hands' targets
            (:class:`~tpgmm_wbc.skills.bimanual.layout.HandTarget`'s fields).

    Returns:
        :data:`DONE`; :data:`REFERENCE_STEP` where the product and GMR must go through the
        reference path (``W``, ``b``, ``x`` are set); :data:`ZERO_QUATERNION` for a
        quaternion attractor of zero norm (``means``, ``covariances`` are set).
    """
    measured = np.empty((2, 4))
    for hand in range(2):
        e = el if hand == 0 else er
        dot = 0.0
        for i in range(4):
            dot += e[i] * references[hand, i]
        for i in range(4):
            measured[hand, i] = -e[i] if dot < 0.0 else e[i]
    if W.shape[1] == 1:  # frame 1: the left arm's is the right hand's pose and vice versa (4.3.2)
        p = np.empty((1, 3))
        q = np.empty((1, 4))
        for arm in range(2):
            other = xr if arm == 0 else xl
            for i in range(3):
                p[0, i] = other[i]
            for i in range(4):
                q[0, i] = measured[1 - arm, i]
            pose_frame_into(p, q, 1, position, W[arm, 0], b[arm, 0], True)
    x[0, 0] = time
    x[1, 0] = time
    columns = np.arange(8)  # the frames are built in order
    if moving_step(
        lam_fixed, eta_fixed, precision, p_mu, log_priors, W, b, x, columns, near, active, border, means, covariances
    ):
        return REFERENCE_STEP
    for hand in range(2):
        norm = unit_attractor_into(means[hand, 3:], measured[hand], orientations[hand])
        if not norm > 0.0:
            return ZERO_QUATERNION
        tangent_covariance_into(means[hand, 3:], covariances[hand, 3:, 3:], norm, tangents[hand])
        for i in range(3):
            positions[hand, i] = means[hand, i]
            for j in range(3):
                position_covariances[hand, i, j] = covariances[hand, i, j]
    for hand in range(2):
        for i in range(4):
            references[hand, i] = orientations[hand, i]
    return DONE
