"""tpgmm-wbc: whole-body control from task-parameterized Gaussian mixture models.

The names most programs need, importable from the package itself::

    from tpgmm_wbc import TPGMM, TaskParameters, OnlineTPGMR, load_robot, load_stack, ControlLoop, Simulator

The rooms behind them (one concept per module; docs/method.md for the equations):

* ``geometry``: unit quaternions, SE(3) log/exp;
* ``learning``: Gaussians, EM, GMM, GMR, task parameters, TP-GMM, online reproduction,
  DS-GMR attractors and spring–dampers, demonstrations and files;
* ``skills``: the bridge from a learned model to the QP's tasks, and the skills (bimanual);
* ``control``: the differential-IK QP (tasks, limits, priorities, solvers, stack files);
* ``runtime``: the per-tick control loop joining a stack, its skills and a plant;
* ``robots``, ``simulation``: robot models (Pinocchio, MuJoCo) and the MuJoCo plant;
* ``scenarios``: end-to-end experiments (``tpgmm-wbc run NAME``).

The names are loaded on first use, so ``import tpgmm_wbc`` stays light.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

# public name -> module that defines it
_EXPORTS = {
    # learning
    "GMM": "learning.gmm",
    "TPGMM": "learning.tpgmm",
    "TaskParameters": "learning.task_parameters",
    "pose_task_parameters": "learning.pose_frames",
    "OnlineTPGMR": "learning.online",
    "Demonstration": "learning.demonstration",
    "Dataset": "learning.demonstration",
    "save_model": "learning.storage",
    "load_model": "learning.storage",
    "save_dataset": "learning.storage",
    "load_dataset": "learning.storage",
    # skills
    "Skill": "skills.skill",
    "TaskCommand": "skills.skill",
    "BimanualSkill": "skills.bimanual.skill",
    # control
    "Controller": "control.controller",
    "TaskStack": "control.stack.builder",
    "StackFileError": "control.stack.schema",
    # runtime
    "ControlLoop": "runtime.loop",
    "TickStatus": "runtime.loop",
    "load_stack": "runtime.stack_file",
    # robots and simulation
    "load_robot": "robots.loading",
    "Robot": "robots.robot",
    "Simulator": "simulation.simulator",
    # errors
    "TpgmmWbcError": "errors",
    "InputError": "errors",
    "FileFormatError": "errors",
}

__all__ = ["__version__", *sorted(_EXPORTS)]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'tpgmm_wbc' has no attribute {name!r}")
    value = getattr(import_module(f".{module}", __name__), name)
    globals()[name] = value  # the next lookup is a plain attribute
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


if TYPE_CHECKING:  # for type checkers and IDEs: the same names, eagerly
    from .control.controller import Controller
    from .control.stack.builder import TaskStack
    from .control.stack.schema import StackFileError
    from .errors import FileFormatError, InputError, TpgmmWbcError
    from .learning.demonstration import Dataset, Demonstration
    from .learning.gmm import GMM
    from .learning.online import OnlineTPGMR
    from .learning.pose_frames import pose_task_parameters
    from .learning.storage import load_dataset, load_model, save_dataset, save_model
    from .learning.task_parameters import TaskParameters
    from .learning.tpgmm import TPGMM
    from .robots.loading import load_robot
    from .robots.robot import Robot
    from .runtime.loop import ControlLoop, TickStatus
    from .runtime.stack_file import load_stack
    from .simulation.simulator import Simulator
    from .skills.bimanual.skill import BimanualSkill
    from .skills.skill import Skill, TaskCommand
