"""Learn a planar motion between two frames and reproduce it for new frames.

    python scenarios/two_frames.py [--out out/two_frames]

Same as ``tpgmm-wbc run two_frames``; see :mod:`tpgmm_wbc.scenarios.two_frames`.
"""

import argparse
import json

from tpgmm_wbc.scenarios.two_frames import run

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default="out/two_frames")
    parser.add_argument("--components", type=int, default=4)
    args = parser.parse_args()
    print(json.dumps(run(args.out, n_components=args.components), indent=2))
