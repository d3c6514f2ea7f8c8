"""Command line: ``tpgmm-wbc run SCENARIO [--out DIR]``."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Callable


def _scenarios() -> dict[str, Callable[..., dict]]:
    # Imported lazily so `tpgmm-wbc --help` stays fast.
    from .scenarios import two_frames

    return {"two_frames": two_frames.run}


def main(argv: list[str] | None = None) -> int:
    scenarios = _scenarios()
    parser = argparse.ArgumentParser(prog="tpgmm-wbc", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a scenario end to end")
    run.add_argument("scenario", choices=sorted(scenarios), help="which scenario")
    run.add_argument("--out", default=None, help="output folder (default: out/SCENARIO)")
    args = parser.parse_args(argv)
    out = args.out or f"out/{args.scenario}"
    metrics = scenarios[args.scenario](out_dir=out)
    json.dump(metrics, sys.stdout, indent=2)
    print(f"\nwrote {out}/")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
