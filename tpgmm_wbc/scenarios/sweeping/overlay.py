"""What the sweeping videos and viewer draw: each hand's learned attractor and its precision.

For each hand, from the skill's last tick (:attr:`BimanualSkill.last`):

* the attractor ``x_hat`` (the GMR output): a small opaque sphere;
* its position covariance: the translucent ellipsoid of :data:`N_SIGMA` standard
  deviations (semi-axes ``N_SIGMA * sqrt(eigenvalues)`` along the eigenvectors,
  :func:`tpgmm_wbc.simulation.overlays.covariance_ellipsoid`); small where the
  demonstrations agree (a precise, stiff task), large where they vary;
* optionally the spring-damper's commanded pose (the QP's target): a small cube turned
  by the commanded orientation, in a darker shade.

Left hand blue, right hand magenta (Talos's grippers are orange). The attractors lie
inside the grippers and the ellipsoids are about as large (2 sigma: 1-2 cm semi-axes on
the sweeping model), also mostly within the broom's handle (13 mm radius), so with
``fade`` the grippers and the handle are drawn translucent
(:func:`~tpgmm_wbc.simulation.overlays.fade_geoms`; a renderer's scene only: a viewer's
user scene holds no model geoms). The skill works in the robot's base frame; the sweeping
Talos has a fixed base whose kinematics report poses in MuJoCo's world frame (the base link
at its mounting height, not at the origin), so the base-frame data are drawn as they are.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ...geometry import quaternion as quat
from ...simulation.overlays import (
    add_box,
    add_ellipsoid,
    add_sphere,
    body_geoms,
    covariance_ellipsoid,
    fade_geoms,
    subtree_bodies,
)
from ...skills.bimanual.skill import BimanualSkill
from .scene import BROOM

N_SIGMA = 3.0  # standard deviations spanned by the ellipsoids' semi-axes (97 % of a 3-D Gaussian)
COLOURS = {"left": (0.1, 0.4, 1.0), "right": (0.95, 0.1, 0.85)}  # RGB per hand
ELLIPSOID_ALPHA = 0.5
GRIPPERS = ("gripper_left_base_link", "gripper_right_base_link")  # faded with their fingers
FADED_ALPHA = 0.25  # of the grippers and the broom's handle (which runs through both tool frames)
ATTRACTOR_RADIUS = 0.003  # m
COMMAND_HALF_SIZE = 0.003  # m, the commanded pose's cube
GEOMS_PER_HAND = 3  # ellipsoid, attractor, commanded pose


class HandOverlay:
    """Draws the hands' attractors and covariances of ``skill`` (set before each frame;
    nothing is drawn before the skill's first tick).

    Args:
        n_sigma: standard deviations of the ellipsoids.
        commanded: also mark the spring-damper's commanded pose.
        fade: the MuJoCo model whose grippers (:data:`GRIPPERS` and their fingers) and
            broom handle to draw translucent, or None (a viewer's user scene).

    Call it with a :class:`mujoco.MjvScene` (a :class:`~tpgmm_wbc.simulation.SceneRenderer`
    overlay, or a passive viewer's ``user_scn``); it appends at most
    ``GEOMS_PER_HAND`` geoms per hand, fewer when the scene is full.
    """

    def __init__(self, n_sigma: float = N_SIGMA, commanded: bool = True, fade: mujoco.MjModel | None = None):
        self.n_sigma = n_sigma
        self.commanded = commanded
        self.skill: BimanualSkill | None = None
        self._faded = None
        if fade is not None:
            bodies = np.setdiff1d(
                np.concatenate([subtree_bodies(fade, root) for root in GRIPPERS]), subtree_bodies(fade, BROOM)
            )
            broom = body_geoms(fade, [fade.body(BROOM).id])
            handle = broom[fade.geom_type[broom] == mujoco.mjtGeom.mjGEOM_CAPSULE]  # not the head
            self._faded = np.concatenate([body_geoms(fade, bodies), handle])

    def __call__(self, scene: mujoco.MjvScene) -> None:
        if self._faded is not None:
            fade_geoms(scene, self._faded, FADED_ALPHA)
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
