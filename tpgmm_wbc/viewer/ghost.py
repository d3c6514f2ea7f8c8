"""A second run replayed beside the first as a ghost: its robot translucent, on the first run's clock.

The ghost's robot is the one its own metadata names (:func:`.scene.robot_of`): the same robot
as the first run's or another one, drawn either way as its own meshes. mjviser's scene keeps
one set of node names (``/bodies/...``), so the ghost is drawn here: one translucent mesh per
moving body (its visual geoms merged in the body frame, mjviser's own conversion), posed
every frame from the ghost's :class:`.replay.Replay` (``xpos``, ``xquat``, world frame).

Time: the ghost is shown at the first run's time ``t`` (its frame :meth:`Replay.index_at`
``t``): both runs' clocks start at their skill time 0, and past its end the ghost holds its
last frame.
"""

from __future__ import annotations

import mujoco
import numpy as np

from .layers import Layer
from .replay import Replay

GHOST_COLOR = (60, 180, 255)  # a light blue: apart from the grey robot
GHOST_OPACITY = 0.4
VISUAL_GROUPS = (0, 1, 2)  # the geom groups mjviser shows by default (the visual meshes)


def body_geoms(model: mujoco.MjModel, groups: tuple[int, ...] = VISUAL_GROUPS) -> dict[int, list[int]]:
    """The visible geoms of each moving body (not the world body, no planes), ``{body: geoms}``."""
    out: dict[int, list[int]] = {}
    for geom in range(model.ngeom):
        body = int(model.geom_bodyid[geom])
        if body == 0 or model.geom_group[geom] not in groups or model.geom_rgba[geom, 3] == 0:
            continue
        if model.geom_type[geom] == mujoco.mjtGeom.mjGEOM_PLANE:
            continue
        out.setdefault(body, []).append(geom)
    return out


class GhostRobot(Layer):
    """The ghost run's robot, translucent: one mesh per body, moved by :meth:`update`.

    Args:
        scene: the Viser server's scene API.
        replay: the ghost run's replay (its own robot's model).
    """

    def __init__(self, scene, replay: Replay, color=GHOST_COLOR, opacity: float = GHOST_OPACITY):
        super().__init__(scene, "ghost_robot", f"ghost robot ({replay.robot.name})")
        from mjviser.conversions import merge_geoms

        self.replay = replay
        model = replay.model
        self.bodies: dict[int, object] = {}
        for body, geoms in body_geoms(model).items():
            mesh = merge_geoms(model, geoms)
            self.bodies[body] = scene.add_mesh_simple(
                f"/layers/{self.key}/body{body}",
                np.asarray(mesh.vertices, dtype=np.float32),
                np.asarray(mesh.faces, dtype=np.uint32),
                color=color,
                opacity=opacity,
                cast_shadow=False,
                receive_shadow=False,
            )
        self.update(0)

    def update(self, i: int) -> None:
        """Pose the ghost's bodies at its frame ``i``."""
        data = self.replay.update(i)
        for body, handle in self.bodies.items():
            handle.position = data.xpos[body]
            handle.wxyz = data.xquat[body]


__all__ = ["GHOST_COLOR", "GHOST_OPACITY", "GhostRobot", "body_geoms"]
