"""Talos standing in MuJoCo physics, feet fixed, CoM task, both hands on moving targets.

    python scenarios/talos_standing.py [--out out/talos_standing] [--duration 10] [--video]

Prints the metrics (pelvis height change, CoM drift, hand tracking errors, joint-limit
margins, tick time) and saves them with a plot; see :mod:`tpgmm_wbc.scenarios.talos_standing`.
"""

import argparse
import json
import os

os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen rendering for --video

from tpgmm_wbc.scenarios.talos_standing import run  # noqa: E402

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default="out/talos_standing")
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds")
    parser.add_argument("--radius", type=float, default=0.05, help="hand target circles, m")
    parser.add_argument("--frequency", type=float, default=0.5, help="Hz")
    parser.add_argument("--video", action="store_true", help="also render an MP4 (needs ffmpeg)")
    args = parser.parse_args()
    print(json.dumps(run(args.out, args.duration, args.radius, args.frequency, args.video), indent=2))
