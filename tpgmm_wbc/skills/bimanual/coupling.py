"""How much each hand's attractor follows the other hand: the learned bimanual coupling.

With P = 2 (thesis §4.3.2) frame 1 of each arm is the other hand's measured pose, so a
displaced right hand moves the left hand's attractor (Fig. 4.7). To first order, at one
time and pose,

    d[x_hat^L; theta_hat^L] = J_LR d[x^R; theta^R],   d[x_hat^R; theta_hat^R] = J_RL d[x^L; theta^L],

with ``x`` positions (m) and ``theta`` rotation vectors (rad), base-frame axes; ``J_LR`` and
``J_RL`` are (6, 6). For one frame of isotropic precision ``lambda_1`` (the other hand) and
one of ``lambda_2`` (the object), the position block of ``J_LR`` is ``lambda_1 / (lambda_1 +
lambda_2) I``: the product of Gaussians (3.56) weighs the frames by their precisions.

**What it predicts for a push.** Let a push move the right hand by ``u`` (6,) away from where
its controller holds it, and let each attractor be tracked at steady state. Then ``d^R = u +
J_RL d^L`` and ``d^L = J_LR d^R``, so the error of the relative pose ``d^R - d^L`` is

    (I - J_LR) (I - J_RL J_LR)^-1 u,

against ``u`` for P = 1 (``J = 0``). In one dimension with ``alpha = J_LR`` and ``beta = J_RL``
the ratio is ``(1 - alpha) / (1 - alpha beta)``; with precisions from demonstrations where
the left hand's spread in the object frame is ``a``, the right hand's ``b`` and the relative
pose's ``r`` (variances), it is ``(b + r) / (a + b + r)``:

- hands that vary independently (``r = a + b``): ``(a + 2b) / (2a + 2b)``, at least 1/2;
- the left hand at the right's pose plus an independent offset (``a = b + r``): exactly 1/2;
- below 1/2 only if the right hand's variation is a partial copy of the left's; for a copy
  ``k`` times the size, ``g / (1 + g)`` with ``g = k^2 + (1 - k)^2``, at best 1/3 (k = 1/2).

Transients (the spring–dampers' lag) and the robot's own dynamics come on top.

This module is the linear algebra of that prediction; the Jacobians come from
:meth:`tpgmm_wbc.skills.bimanual.skill.BimanualSkill.coupling` (finite differences of the real
per-tick product and GMR).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...checks import as_array
from ...errors import InputError

POSITION, ROTATION = slice(0, 3), slice(3, 6)


@dataclass(frozen=True)
class HandCoupling:
    """First-order coupling of the two hands' attractors at one time and pose.

    Attributes:
        left_from_right: ``J_LR`` (6, 6): d[left attractor position (m), rotation vector
            (rad)] / d[right hand's measured position, rotation vector], base-frame axes.
        right_from_left: ``J_RL`` (6, 6), the other way round.
    """

    left_from_right: np.ndarray
    right_from_left: np.ndarray

    def relative_error(self, push: object) -> np.ndarray:
        """(6,) steady-state error of the relative pose ``d^R - d^L`` (position m, rotation
        rad) for the right hand pushed by ``push`` (6,) off its held pose; ``push`` itself is
        that error with one frame (P = 1). See the module's docstring."""
        u = as_array(push, "push", (6,))
        eye = np.eye(6)
        try:
            d_right = np.linalg.solve(eye - self.right_from_left @ self.left_from_right, u)
        except np.linalg.LinAlgError:
            raise InputError(
                "coupling", "I - J_RL J_LR invertible (the hands must not follow each other fully)"
            ) from None
        return (eye - self.left_from_right) @ d_right

    def relative_error_ratio(self, push: object) -> float:
        """|relative error| / |push|, over the push's own block: its position part if it has
        one, else its rotation part (so that metres and radians are not mixed)."""
        u = as_array(push, "push", (6,))
        block = POSITION if np.any(u[POSITION]) else ROTATION
        size = float(np.linalg.norm(u[block]))
        if size == 0.0:
            raise InputError("push", "a non-zero displacement (6,)", repr(u))
        return float(np.linalg.norm(self.relative_error(u)[block]) / size)

    def followed(self, kind: str, axis: int) -> tuple[float, float]:
        """``(alpha, beta)``: how much the left attractor follows the right hand along one
        base axis (``kind`` ``"position"`` or ``"rotation"``, ``axis`` 0–2), and the right the
        left: the diagonal entries of ``J_LR`` and ``J_RL``."""
        blocks = {"position": 0, "rotation": 3}
        if kind not in blocks:
            raise InputError("kind", "'position' or 'rotation'", repr(kind))
        if axis not in (0, 1, 2):
            raise InputError("axis", "0, 1 or 2", repr(axis))
        i = blocks[kind] + axis
        return float(self.left_from_right[i, i]), float(self.right_from_left[i, i])


def mean_coupling(couplings: list[HandCoupling]) -> HandCoupling:
    """The entry-wise mean of several couplings (e.g. over the times of a push)."""
    if not couplings:
        raise InputError("couplings", "at least one HandCoupling", "none")
    return HandCoupling(
        np.mean([c.left_from_right for c in couplings], axis=0), np.mean([c.right_from_left for c in couplings], axis=0)
    )
