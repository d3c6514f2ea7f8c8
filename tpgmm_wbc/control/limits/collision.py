"""Collision avoidance between chosen bodies, through mink's ``CollisionAvoidanceLimit``."""

from __future__ import annotations

import copy
from collections.abc import Sequence
from typing import TYPE_CHECKING

import mink
import numpy as np

from ..errors import LimitDefinitionError
from .limit import InequalityLimit

if TYPE_CHECKING:
    from ..model import ControlModel


# Collision bit given to the chosen geoms in the limit's private model copy.
_BIT = 1 << 30


class CollisionAvoidanceLimit(InequalityLimit):
    """Keep the collision geoms of body groups apart (rows ``G v <= h``).

    For each pair of geoms closer than ``detection_distance`` (m), the separation rate along
    the closest-point normal is bounded: ``d_dot >= -gain (d - minimum_distance) / dt``, so
    the distance never drops below ``minimum_distance`` within a tick. Built on mink's
    ``CollisionAvoidanceLimit`` (geom filtering, narrow phase ``mj_geomDistance``) evaluated
    on a mink ``Configuration``; columns are mapped to the canonical velocity. Its rows are
    already velocity bounds (mink divides by dt). The robot models disable self-contacts
    (contype/conaffinity), and mink skips pairs that cannot collide, so the limit runs on a
    copy of the MuJoCo model whose chosen collision geoms (``contype != 0``) may collide with
    each other: the choice of bodies is the filter. Pairs on the same or on parent-child
    bodies are still skipped (mink's rule).

    Args:
        body_pairs: pairs of body (URDF link) groups, e.g.
            ``[(["arm_left_7_link", "gripper_left_base_link"], ["torso_2_link"])]``.
        gain: in (0, 1]; minimum_distance, detection_distance: m.
    """

    name = "collision"

    def __init__(
        self,
        body_pairs: Sequence[tuple[Sequence[str], Sequence[str]]],
        gain: float = 0.85,
        minimum_distance: float = 0.005,
        detection_distance: float = 0.05,
    ):
        if not body_pairs:
            raise LimitDefinitionError("body_pairs", "at least one pair of body groups", repr(body_pairs))
        if not 0.0 < gain <= 1.0:
            raise LimitDefinitionError("gain", "a value in (0, 1]", repr(gain))
        if not detection_distance > minimum_distance:
            raise LimitDefinitionError(
                "detection_distance", f"> minimum_distance ({minimum_distance})", repr(detection_distance)
            )
        self.body_pairs = [(list(a), list(b)) for a, b in body_pairs]
        self.gain = float(gain)
        self.minimum_distance = float(minimum_distance)
        self.detection_distance = float(detection_distance)

    def _geoms(self, model: ControlModel, bodies: list[str]) -> list[int]:
        mj = model.robot.mj_model
        out: list[int] = []
        for body in bodies:
            try:
                body_id = mj.body(body).id
            except KeyError:
                raise LimitDefinitionError(
                    "body_pairs", f"bodies of the robot ({', '.join(model.robot.link_names)})", repr(body)
                ) from None
            out += [g for g in range(mj.ngeom) if mj.geom_bodyid[g] == body_id and mj.geom_contype[g] != 0]
        return out

    def bind(self, model: ControlModel) -> None:
        super().bind(model)
        pairs = [(self._geoms(model, a), self._geoms(model, b)) for a, b in self.body_pairs]
        mj = copy.deepcopy(model.robot.mj_model)
        chosen = sorted({g for a, b in pairs for g in a + b})
        mj.geom_contype[chosen] |= _BIT
        mj.geom_conaffinity[chosen] |= _BIT
        self._limit = mink.CollisionAvoidanceLimit(
            mj,
            pairs,
            gain=self.gain,
            minimum_distance_from_collisions=self.minimum_distance,
            collision_detection_distance=self.detection_distance,
        )
        if self._limit.max_num_contacts == 0:
            raise LimitDefinitionError(
                "body_pairs", "bodies with collision geoms that can touch", repr(self.body_pairs)
            )
        self._configuration = mink.Configuration(mj)
        self._qpos = mj.qpos0.copy()
        self._dofs = np.asarray(model.joint_map.mj_dof_index)

    def inequalities(self, model: ControlModel, dt: float) -> tuple[np.ndarray, np.ndarray] | None:
        jm = model.joint_map
        self._qpos[jm.mj_qpos_index] = model.q
        self._configuration.update(self._qpos)
        constraint = self._limit.compute_qp_inequalities(self._configuration, dt)
        active = np.isfinite(constraint.h)
        if not active.any():
            return None
        return constraint.G[active][:, self._dofs], constraint.h[active]
