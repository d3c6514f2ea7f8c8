"""Soft weighting of strict hierarchies on the planar 3-link arm (thesis Figs. 6.9, 6.10).

    MUJOCO_GL=egl python scenarios/planar_priorities.py [--out docs/controller]

See :mod:`tpgmm_wbc.scenarios.planar_priorities`.
"""

import argparse
import json

from tpgmm_wbc.scenarios.planar_priorities import run

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default="docs/controller")
    parser.add_argument("--pairs", type=int, default=41)
    args = parser.parse_args()
    metrics = run(args.out, pairs=args.pairs)
    for key in ("weights_w_pos", "conflict_height", "conflict_angle"):
        metrics.pop(key)
    print(json.dumps(metrics, indent=2))
