"""Bimanual sweeping on Talos (thesis ch. 4): ``python scenarios/sweeping.py [EXPERIMENT] [--video]``.

The same as ``tpgmm-wbc run sweeping``; see ``docs/sweeping.md``.
"""

import sys

from tpgmm_wbc.cli import main

if __name__ == "__main__":
    sys.exit(main(["run", "sweeping", *sys.argv[1:]]))
