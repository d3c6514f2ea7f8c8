"""The pictures of ``docs/robots/``: each robot standing in a scene, after 1 s of physics.

Run: ``MUJOCO_GL=egl python -m tpgmm_wbc.simulation.pictures [out_dir]`` (default ``docs/robots``).
"""

from __future__ import annotations

import sys
from pathlib import Path

from ..robots import load_robot
from .rendering import SceneRenderer
from .scene import scene_from_config
from .simulator import Simulator

# Left hand raised in front of the chest, right hand low by the hip: the broom slants down
# past the right leg to the marked area on the floor.
BROOM_POSTURE = {
    "arm_left_2_joint": 0.2,
    "arm_left_4_joint": -2.0,
    "arm_right_1_joint": 0.3,
    "arm_right_2_joint": -0.2,
    "arm_right_3_joint": 0.5,
    "arm_right_4_joint": -0.4,
}
BROOM_SCENE = [
    {"type": "broom", "name": "broom", "grip": "left_tool", "held_by": "right_tool", "length": 1.8},
    {"type": "floor_area", "name": "area", "center": [0.0, -0.95], "size": [0.6, 0.8]},
    {"type": "tray", "name": "tray", "position": [0.8, 0.55, 0.85]},
    {"type": "bottle", "name": "bottle", "tray": "tray"},
    {"type": "target", "name": "target", "position": [0.7, 0.1, 1.3]},
]
# Free cameras: (look-at point m, distance m, azimuth deg, elevation deg).
VIEWS = {
    "g1": ((0.25, 0.0, 0.55), 2.6, 150.0, -18.0),
    "talos": ((0.3, 0.0, 0.75), 3.4, 150.0, -18.0),
    "planar_3link": ((0.0, 0.0, 1.2), 3.2, 90.0, -5.0),
    "talos_broom": ((0.3, -0.2, 0.7), 3.6, 140.0, -20.0),
}


def _targets(robot_name: str) -> list[dict]:
    """Two target spheres in front of the hands and a marked floor area ahead."""
    height = {"g1": 0.95, "talos": 1.2}[robot_name]
    return [
        {"type": "target", "name": "target_left", "position": [0.6, 0.25, height]},
        {"type": "target", "name": "target_right", "position": [0.6, -0.25, height]},
        {"type": "floor_area", "name": "area", "center": [0.75, 0.0], "size": [0.4, 0.7]},
    ]


def render_pictures(out_dir: Path) -> list[Path]:
    """Render every picture of the documentation into ``out_dir``; returns the files."""
    jobs = [
        ("g1", load_robot("g1", base="floating", scene=scene_from_config(_targets("g1")))),
        ("talos", load_robot("talos", base="floating", scene=scene_from_config(_targets("talos")))),
        ("planar_3link", load_robot("planar_3link")),
        (
            "talos_broom",
            load_robot("talos", base="floating", scene=scene_from_config(BROOM_SCENE), posture=BROOM_POSTURE),
        ),
    ]
    written = []
    for name, robot in jobs:
        sim = Simulator(robot)
        sim.run(1.0)
        with SceneRenderer(sim, width=960, height=720, camera=None) as renderer:
            renderer.look_at(*VIEWS[name])
            written.append(renderer.save_png(out_dir / f"{name}.png"))
    return written


if __name__ == "__main__":
    for path in render_pictures(Path(sys.argv[1] if len(sys.argv) > 1 else "docs/robots")):
        print(path)
