"""Soft weighting of strict hierarchies on the planar 3-link arm (thesis Figs. 6.9, 6.10).

    MUJOCO_GL=egl python scenarios/planar_priorities.py [--out docs/controller] [--pairs 41] [--json]

The same as ``tpgmm-wbc run planar_priorities``, but the figures (and ``metrics.json``) go to
``docs/controller`` unless ``--out`` says otherwise. See :mod:`tpgmm_wbc.scenarios.planar_priorities`.
"""

import sys

from tpgmm_wbc.cli import main

if __name__ == "__main__":
    sys.exit(main(["run", "planar_priorities", "--out", "docs/controller", *sys.argv[1:]]))
