"""Decorations drawn into a rendered MuJoCo scene: markers and covariance ellipsoids.

Two layers:

* :func:`covariance_ellipsoid`, a pure function: a centre (3,) m and a position covariance
  (3, 3) m^2 to the ellipsoid of ``n_sigma`` standard deviations: its semi-axes (MuJoCo's
  ellipsoid ``size``, m) and the rotation whose columns are the principal axes;
* :func:`add_geom` (with :func:`add_ellipsoid`, :func:`add_sphere`, :func:`add_box`),
  which appends decorative geoms to a :class:`mujoco.MjvScene` after
  ``mujoco.mjv_updateScene`` and before rendering, within the scene's ``maxgeom``. The
  same scene functions serve :class:`~tpgmm_wbc.simulation.SceneRenderer` (its
  ``overlays``) and the passive viewer (``handle.user_scn``);
* :func:`fade_geoms` (with :func:`subtree_bodies`, :func:`body_geoms`), which makes some
  of the model's own geoms translucent in a frame, so that an overlay inside them shows.

Everything is in MuJoCo's world frame; a caller with data in another frame converts it
first. This module knows nothing about skills: a scenario decides what to draw.

>>> e = covariance_ellipsoid([0.5, 0.1, 0.8], np.diag([1e-4, 4e-4, 9e-4]), n_sigma=2.0)
>>> np.round(np.sort(e.size), 4).tolist()
[0.02, 0.04, 0.06]
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from ..checks import as_array, check_positive
from ..errors import InputError

#: Relative tolerance of the symmetry and positive-semidefiniteness checks (of the
#: covariance's largest absolute entry).
COVARIANCE_TOLERANCE = 1e-9


@dataclass(frozen=True)
class Ellipsoid:
    """An ellipsoid in MuJoCo's terms.

    Attributes:
        position: centre (3,), m, world frame.
        size: semi-axes (3,), m, along the columns of ``rotation`` (ascending).
        rotation: (3, 3), a proper rotation (det +1) whose columns are the principal axes
            in world coordinates (MuJoCo's geom ``xmat``, local to world).
    """

    position: np.ndarray
    size: np.ndarray
    rotation: np.ndarray


def covariance_ellipsoid(
    centre: object, covariance: object, n_sigma: float = 2.0, name: str = "covariance"
) -> Ellipsoid:
    """The ``n_sigma`` ellipsoid of a Gaussian ``N(centre, covariance)``.

    With ``covariance = R diag(l) R^T`` (eigen-decomposition, ``l`` ascending), the
    semi-axes are ``n_sigma * sqrt(l)`` along the columns of ``R`` (made a proper
    rotation). A semidefinite covariance gives zero semi-axes along its null space.

    Args:
        centre: (3,) m.
        covariance: (3, 3) m^2, symmetric positive semidefinite.
        n_sigma: standard deviations the semi-axes span (> 0).
        name: the covariance's name in error messages (e.g. ``"left covariance"``).

    Raises:
        ShapeError, NonFiniteError: ``centre`` or ``covariance`` of the wrong shape or not finite.
        InputError: ``covariance`` not symmetric or with a negative eigenvalue; ``n_sigma`` <= 0.
    """
    position = as_array(centre, "centre", (3,))
    sigma = as_array(covariance, name, (3, 3))
    n_sigma = check_positive(n_sigma, "n_sigma")
    scale = float(np.abs(sigma).max())
    tolerance = COVARIANCE_TOLERANCE * max(scale, np.finfo(float).tiny)
    asymmetry = float(np.abs(sigma - sigma.T).max())
    if asymmetry > tolerance:
        raise InputError(name, "a symmetric matrix", f"|S - S^T| up to {asymmetry:.3g}")
    values, vectors = np.linalg.eigh(0.5 * (sigma + sigma.T))
    if values[0] < -tolerance:
        raise InputError(name, "a positive semidefinite matrix", f"eigenvalue {values[0]:.3g}")
    if np.linalg.det(vectors) < 0:
        vectors[:, 0] = -vectors[:, 0]
    size = n_sigma * np.sqrt(np.clip(values, 0.0, None))
    return Ellipsoid(position=position, size=size, rotation=vectors)


def add_geom(
    scene: mujoco.MjvScene,
    geom_type: mujoco.mjtGeom,
    position: object,
    size: object,
    rgba: Sequence[float],
    rotation: object | None = None,
) -> bool:
    """Append one decorative geom to ``scene``; False (and nothing added) if it is full.

    Args:
        scene: a scene after ``mujoco.mjv_updateScene`` (or a viewer's ``user_scn``).
        geom_type: e.g. ``mujoco.mjtGeom.mjGEOM_ELLIPSOID``.
        position: (3,) m, world frame.
        size: (3,) MuJoCo's geom size for the type (m).
        rgba: (4,) colour and opacity in [0, 1].
        rotation: (3, 3) local to world (default identity).
    """
    if scene.ngeom >= scene.maxgeom:
        return False
    pos = as_array(position, "position", (3,))
    half = as_array(size, "size", (3,))
    colour = as_array(rgba, "rgba", (4,))
    mat = np.eye(3) if rotation is None else as_array(rotation, "rotation", (3, 3))
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(geom, int(geom_type), half, pos, mat.reshape(9), colour.astype(np.float32))
    geom.category = int(mujoco.mjtCatBit.mjCAT_DECOR)
    scene.ngeom += 1
    return True


def add_ellipsoid(scene: mujoco.MjvScene, ellipsoid: Ellipsoid, rgba: Sequence[float]) -> bool:
    """Append ``ellipsoid`` (see :func:`covariance_ellipsoid`); False if the scene is full."""
    return add_geom(
        scene, mujoco.mjtGeom.mjGEOM_ELLIPSOID, ellipsoid.position, ellipsoid.size, rgba, ellipsoid.rotation
    )


def add_sphere(scene: mujoco.MjvScene, position: object, radius: float, rgba: Sequence[float]) -> bool:
    """Append a sphere of ``radius`` m at ``position`` (3,) m; False if the scene is full."""
    radius = check_positive(radius, "radius")
    return add_geom(scene, mujoco.mjtGeom.mjGEOM_SPHERE, position, (radius, radius, radius), rgba)


def add_box(
    scene: mujoco.MjvScene, position: object, half_size: float, rgba: Sequence[float], rotation: object | None = None
) -> bool:
    """Append a cube of half edge ``half_size`` m at ``position`` (3,) m, turned by
    ``rotation`` (3, 3) (e.g. to show an orientation); False if the scene is full."""
    half_size = check_positive(half_size, "half_size")
    return add_geom(scene, mujoco.mjtGeom.mjGEOM_BOX, position, (half_size,) * 3, rgba, rotation)


def subtree_bodies(model: mujoco.MjModel, root: str) -> np.ndarray:
    """Ids of body ``root`` and of all bodies below it in ``model``'s tree (sorted)."""
    root_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, root)
    if root_id < 0:
        raise InputError("root", "a body of the model", repr(root))
    inside = np.zeros(model.nbody, dtype=bool)
    inside[root_id] = True
    for body in range(root_id + 1, model.nbody):  # parents come before their children
        inside[body] = inside[model.body_parentid[body]]
    return np.flatnonzero(inside)


def fade_geoms(scene: mujoco.MjvScene, geoms: object, alpha: float) -> int:
    """Make the model's geoms ``geoms`` (ids) at most ``alpha`` opaque in this frame, so
    that overlays inside them (an attractor within a gripper) show; returns how many were
    faded. Run it after ``mjv_updateScene`` (a :class:`SceneRenderer` overlay); a viewer's
    ``user_scn`` holds no model geoms."""
    ids = np.asarray(geoms, dtype=int)
    selected = np.zeros(int(ids.max()) + 1 if ids.size else 0, dtype=bool)
    selected[ids] = True
    faded = 0
    for i in range(scene.ngeom):
        geom = scene.geoms[i]
        if geom.objtype == mujoco.mjtObj.mjOBJ_GEOM and geom.objid < selected.size and selected[geom.objid]:
            geom.rgba[3] = min(float(geom.rgba[3]), alpha)
            faded += 1
    return faded


def body_geoms(model: mujoco.MjModel, bodies: object) -> np.ndarray:
    """Ids of the geoms (sorted) attached to ``bodies`` (ids)."""
    return np.flatnonzero(np.isin(model.geom_bodyid, np.asarray(bodies, dtype=int)))


__all__ = [
    "COVARIANCE_TOLERANCE",
    "Ellipsoid",
    "add_box",
    "add_ellipsoid",
    "add_geom",
    "add_sphere",
    "covariance_ellipsoid",
    "body_geoms",
    "fade_geoms",
    "subtree_bodies",
]
