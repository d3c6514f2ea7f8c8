"""Per-tick reproduction of a configuration-space skill (thesis ch. 5): the product of the
frames' candidate configurations as one joint-space task of the QP.

Every tick (:meth:`ConfigurationSkill.update`, top to bottom):

1. the skill's clock ``t`` (s since the loop started, minus ``delay``, clamped to the
   demonstrations' duration);
2. GMR over time in every frame's local coordinates, at ``t`` and ``t + dt``
   (:meth:`ConfigurationModel.local_gmr`);
3. each frame's operator ``(A_j, b_j)`` at the measured configuration (Table 5.1,
   :mod:`.frames`), its candidate ``N(A_j mu_j + b_j, A_j Sigma_j A_j^T)`` and the product of
   the candidates (3.56), at both instants with the same operators;
4. the command of the joint task (a :class:`~tpgmm_wbc.control.PostureTask` over the skill's
   joints): the product's mean at ``t`` as target, the difference to ``t + dt`` over ``dt`` as
   feed-forward velocity, and the product's covariance, whose inverse — the summed
   pseudo-inverse precisions of the candidates — is the task's weight. With the task's gain
   at ``1/dt`` one QP step lands on the product (no limit active); with the joint limits it is
   the product bounded by them (``docs/method.md`` §5).

:attr:`ConfigurationSkill.last` keeps the tick's :class:`~.model.Candidates` (each frame's
candidate and the product) for plots.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

from ...checks import as_array
from ...geometry import quaternion as quat
from ..skill import Skill, TaskCommand
from .frames import ObjectPose
from .model import Candidates, ConfigurationModel

if TYPE_CHECKING:
    from ...control.model import ControlModel


class ConfigurationSkill(Skill):
    """A :class:`ConfigurationModel` driving one joint-space task.

    Args:
        model: the learned model.
        object_position, object_orientation: the object's pose (3,) m, (4,) (world frame);
            frames that do not use it ignore it.
        task: name of the posture task over ``model.joints`` in the stack.
        delay: s before the skill's clock starts.
        scale: positive factor on the learned precision (the task's weight).
    """

    name = "configuration"

    def __init__(
        self,
        model: ConfigurationModel,
        object_position: object = (0.0, 0.0, 0.0),
        object_orientation: object = (1.0, 0.0, 0.0, 0.0),
        task: str = "configuration",
        delay: float = 0.0,
        scale: float = 1.0,
    ):
        self.model = model
        self.task = task
        self.task_names = (task,)
        self.delay = float(delay)
        self.scale = float(scale)
        self.set_object(object_position, object_orientation)
        self.last: Candidates | None = None

    def set_object(self, position: object, orientation: object) -> None:
        """The object's pose (world frame); takes effect at the next tick."""
        self.object_pose: ObjectPose = (
            as_array(position, "object_position", (3,)).copy(),
            quat.check_unit(orientation, "object_orientation").copy(),
        )

    def start(self, model: ControlModel) -> None:
        self.model.bind(model)

    def clock(self, time: float) -> float:
        """The skill's time (s) at loop time ``time``, clamped to the demonstrations'."""
        return float(np.clip(time - self.delay, 0.0, self.model.duration))

    def update(self, time: float, dt: float, model: ControlModel) -> Mapping[str, TaskCommand]:
        t = self.clock(time)
        local = self.model.local_gmr([t, t + dt])
        now, ahead = self.model.candidates(model, self.object_pose, local)  # one operator per frame
        now.time = t
        self.last = now
        velocity = (ahead.mean - now.mean) / dt
        return {
            self.task: TaskCommand(target=now.mean, feedforward=velocity, covariance=now.covariance, scale=self.scale)
        }
