"""What the sweeping videos and viewer draw: each hand's learned attractor and its precision.

For each hand, from the skill's last tick (:attr:`BimanualSkill.last`):

* the attractor ``x_hat`` (the GMR output): a small opaque sphere;
* its position covariance: the translucent ellipsoid of :data:`N_SIGMA` standard
  deviations (semi-axes ``N_SIGMA * sqrt(eigenvalues)`` along the eigenvectors,
  :func:`tpgmm_wbc.simulation.overlays.covariance_ellipsoid`); small where the
  demonstrations agree (a precise, stiff task), large where they vary;
* optionally the spring-damper's commanded pose (the QP's target): a small cube turned
  by the commanded orientation, in a darker shade.

Left hand blue, right hand orange. The skill works in the robot's base frame; the sweeping
Talos has a fixed base whose kinematics report poses in MuJoCo's world frame (the base link
at its mounting height, not at the origin), so the base-frame data are drawn as they are.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ...geometry import quaternion as quat
from ...simulation.overlays import add_box, add_ellipsoid, add_sphere, covariance_ellipsoid
from ...skills.bimanual.skill import BimanualSkill

N_SIGMA = 2.0  # standard deviations spanned by the ellipsoids' semi-axes
COLOURS = {"left": (0.15, 0.45, 1.0), "right": (1.0, 0.55, 0.1)}  # RGB per hand
ELLIPSOID_ALPHA = 0.3
ATTRACTOR_RADIUS = 0.008  # m
COMMAND_HALF_SIZE = 0.006  # m, the commanded pose's cube
GEOMS_PER_HAND = 3  # ellipsoid, attractor, commanded pose


class HandOverlay:
    """Draws the hands' attractors and covariances of ``skill`` (set before each frame;
    nothing is drawn before the skill's first tick).

    Args:
        n_sigma: standard deviations of the ellipsoids.
        commanded: also mark the spring-damper's commanded pose.

    Call it with a :class:`mujoco.MjvScene` (a :class:`~tpgmm_wbc.simulation.SceneRenderer`
    overlay, or a passive viewer's ``user_scn``); it appends at most
    ``GEOMS_PER_HAND`` geoms per hand, fewer when the scene is full.
    """

    def __init__(self, n_sigma: float = N_SIGMA, commanded: bool = True):
        self.n_sigma = n_sigma
        self.commanded = commanded
        self.skill: BimanualSkill | None = None

    def __call__(self, scene: mujoco.MjvScene) -> None:
        last = self.skill.last if self.skill is not None else {}
        for side, rgb in COLOURS.items():
            command = last.get(side)
            if command is None:
                continue
            target = command.target
            ellipsoid = covariance_ellipsoid(
                target.position, target.position_covariance, self.n_sigma, name=f"{side} position covariance"
            )
            add_ellipsoid(scene, ellipsoid, (*rgb, ELLIPSOID_ALPHA))
            add_sphere(scene, target.position, ATTRACTOR_RADIUS, (*rgb, 1.0))
            if self.commanded:
                dark = tuple(0.5 * np.asarray(rgb))
                add_box(scene, command.position, COMMAND_HALF_SIZE, (*dark, 1.0), quat.to_matrix(command.orientation))


__all__ = ["COLOURS", "GEOMS_PER_HAND", "N_SIGMA", "HandOverlay"]
