"""Command line: ``tpgmm-wbc run SCENARIO [EXPERIMENT] [--out DIR] [--video] [--viewer]``."""

from __future__ import annotations

import argparse
import inspect
import json
import sys
from typing import Callable


def _scenarios() -> dict[str, Callable[..., dict]]:
    # Imported lazily so `tpgmm-wbc --help` stays fast.
    from .scenarios import planar_priorities, sweeping, talos_standing, two_frames

    return {
        "sweeping": sweeping.run,  # bimanual sweeping on Talos, ch. 4 (the main job)
        "two_frames": two_frames.run,  # TP-GMM between two moving frames (ch. 3)
        "planar_priorities": planar_priorities.run,  # hierarchy blends, Figs. 6.9 and 6.10
        "talos_standing": talos_standing.run,  # floating-base QP control in MuJoCo physics
    }


def main(argv: list[str] | None = None) -> int:
    scenarios = _scenarios()
    parser = argparse.ArgumentParser(prog="tpgmm-wbc", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a scenario end to end")
    run.add_argument("scenario", choices=sorted(scenarios), help="which scenario")
    run.add_argument("experiment", nargs="?", default=None,
                     help="sweeping: reproduce, perturb, extrapolate or all (default)")
    run.add_argument("--out", default=None, help="output folder (default: out/SCENARIO)")
    run.add_argument("--video", action="store_true", help="also save an MP4 (scenarios in MuJoCo)")
    run.add_argument("--viewer", action="store_true", help="interactive MuJoCo viewer where a display exists (sweeping)")
    args = parser.parse_args(argv)
    out = args.out or f"out/{args.scenario}"
    scenario = scenarios[args.scenario]
    options = {}
    if args.video:
        if "video" not in inspect.signature(scenario).parameters:
            parser.error(f"scenario {args.scenario!r} makes no video")
        options["video"] = True
    for name, value in (("experiment", args.experiment), ("viewer", args.viewer or None)):
        if value is None:
            continue
        if name not in inspect.signature(scenario).parameters:
            parser.error(f"scenario {args.scenario!r} takes no {name}")
        options[name] = value
    metrics = scenario(out_dir=out, **options)
    json.dump(metrics, sys.stdout, indent=2)
    print(f"\nwrote {out}/")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
