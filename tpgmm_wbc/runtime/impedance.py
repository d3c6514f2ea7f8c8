"""The thesis's impedance loop: a skill's attractors executed as Cartesian impedances.

On the thesis's torque-controlled arms the spring–dampers (4.6) and (4.8) are the robot's
physical impedance: each hand is pulled toward the GMR attractor ``(x_hat, e_hat)`` with the
learned gains and a push is resisted by them. :class:`ImpedanceExecution` does this on the
simulated robot: evaluated by the control loop after the skill it serves, it writes each
hand's attractor into a :class:`~tpgmm_wbc.simulation.cartesian_impedance.CartesianImpedance`
of the joint controller, which turns it into ``J^T W`` every physics step from the measured
state, with the QP's joint motion in the frames' null space
(:mod:`tpgmm_wbc.simulation.controller`). The skill itself should then step its
spring–dampers from the measured pose (``compliance = 1``), so that the QP's reference
agrees with where the hands are.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Protocol

import numpy as np

from ..control.model import ControlModel
from ..errors import InputError
from ..simulation import Simulator
from ..simulation.cartesian_impedance import CartesianImpedance
from ..skills.skill import Skill, TaskCommand


class ImpedanceSource(Protocol):
    """What :class:`ImpedanceExecution` reads from a skill."""

    def impedance_targets(self) -> Mapping[str, tuple[np.ndarray, np.ndarray]]:
        """Frame name -> (position (3,) m, unit quaternion (4,)), world frame, of this tick."""
        ...

    def impedance_gains(self) -> Mapping[str, tuple[object, object, object, object]]:
        """Frame name -> (K N/m, D N s/m, K_o N m/rad, D_o N m s/rad)."""
        ...


class ImpedanceExecution(Skill):
    """Sends a skill's attractors to the simulated robot's Cartesian impedances.

    Args:
        source: the skill (e.g. :class:`~tpgmm_wbc.skills.bimanual.skill.BimanualSkill`);
            give it to the loop before this one, so that its targets are this tick's.
        sim: the simulator whose joint controller executes the impedances.

    The impedances are installed by :meth:`start` and removed by :meth:`stop` (call it when
    the run ends: the simulator may serve other runs).
    """

    name = "impedance"
    task_names: tuple[str, ...] = ()

    def __init__(self, source: ImpedanceSource, sim: Simulator):
        self.source = source
        self.sim = sim
        self.impedances: dict[str, CartesianImpedance] = {}

    def start(self, model: ControlModel) -> None:
        if self.sim.controller.impedances:
            raise InputError("simulator", "a joint controller without Cartesian impedances", "impedances already set")
        self.impedances = {
            frame: CartesianImpedance(frame, *gains) for frame, gains in self.source.impedance_gains().items()
        }
        self.sim.controller.impedances = list(self.impedances.values())

    def update(self, time: float, dt: float, model: ControlModel) -> dict[str, TaskCommand]:
        for frame, (position, orientation) in self.source.impedance_targets().items():
            self.impedances[frame].set_target(position, orientation)
        return {}

    def stop(self) -> None:
        """Remove the impedances from the joint controller (joint impedance only again)."""
        self.sim.controller.impedances = []
        self.impedances = {}
