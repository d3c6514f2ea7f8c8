"""Simulation: robots in MuJoCo at 1 kHz under joint-level control, scene objects, recording, rendering.

>>> from tpgmm_wbc.robots import load_robot
>>> from tpgmm_wbc.simulation import Simulator, Recorder
>>> sim = Simulator(load_robot("g1", base="floating"))
>>> rec = Recorder(sim, frames=["left_hand"], every=10)
>>> sim.push("left_hand", force=[0, 0, 20], duration=0.5)
>>> sim.run(2.0)
"""

from .controller import JointController
from .disturbance import ExternalWrench
from .overlays import Ellipsoid, covariance_ellipsoid
from .recorder import Recorder
from .rendering import SceneRenderer, VideoEncoderUnavailableError, VideoWriter, find_ffmpeg
from .scene import Bottle, Broom, FloorArea, TargetSphere, Tray, scene_from_config
from .simulator import Simulator

__all__ = [
    "Bottle",
    "Ellipsoid",
    "Broom",
    "ExternalWrench",
    "FloorArea",
    "JointController",
    "Recorder",
    "SceneRenderer",
    "Simulator",
    "TargetSphere",
    "Tray",
    "VideoEncoderUnavailableError",
    "VideoWriter",
    "covariance_ellipsoid",
    "find_ffmpeg",
    "scene_from_config",
]
