"""The runtime: the per-tick control loop that joins a task stack, its skills and a plant
(the MuJoCo simulation or a kinematic integrator), and the loader of stack files."""

from .loop import ControlLoop, KinematicPlant, SimulatedPlant, TickReport, TickStatus, TickTiming
from .stack_file import load_stack

__all__ = ["ControlLoop", "KinematicPlant", "SimulatedPlant", "TickReport", "TickStatus", "TickTiming", "load_stack"]
