"""Talos standing in MuJoCo physics, feet fixed, CoM task, both hands on moving targets.

    python scenarios/talos_standing.py [--out out/talos_standing] [--duration 10] [--video] [--json]

The same as ``tpgmm-wbc run talos_standing`` (prints a summary of the metrics: pelvis height
change, CoM drift, hand tracking errors, joint-limit margins, tick time; saves them with a
plot); see :mod:`tpgmm_wbc.scenarios.talos_standing`.
"""

import os
import sys

os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen rendering for --video

from tpgmm_wbc.cli import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main(["run", "talos_standing", *sys.argv[1:]]))
