"""Learn a planar motion between two frames and reproduce it for new frames.

    python scenarios/two_frames.py [--out out/two_frames] [--components 4] [--json]

The same as ``tpgmm-wbc run two_frames``; see :mod:`tpgmm_wbc.scenarios.two_frames`.
"""

import sys

from tpgmm_wbc.cli import main

if __name__ == "__main__":
    sys.exit(main(["run", "two_frames", *sys.argv[1:]]))
