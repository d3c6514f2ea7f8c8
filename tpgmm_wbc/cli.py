"""Command line: ``tpgmm-wbc run SCENARIO [EXPERIMENT] [--out DIR] [--video] [--viewer]``."""

from __future__ import annotations

import argparse
import inspect
import json
import sys
from types import ModuleType


def _scenarios() -> dict[str, ModuleType]:
    # Imported lazily so `tpgmm-wbc --help` stays fast. Each module has run(out_dir, ...)
    # and may have summary(metrics) -> str.
    from .scenarios import planar_priorities, sweeping, talos_standing, two_frames

    return {
        "sweeping": sweeping,  # bimanual sweeping on Talos, ch. 4 (the main job)
        "two_frames": two_frames,  # TP-GMM between two moving frames (ch. 3)
        "planar_priorities": planar_priorities,  # hierarchy blends, Figs. 6.9 and 6.10
        "talos_standing": talos_standing,  # floating-base QP control in MuJoCo physics
    }


def main(argv: list[str] | None = None) -> int:
    scenarios = _scenarios()
    parser = argparse.ArgumentParser(prog="tpgmm-wbc", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a scenario end to end")
    run.add_argument("scenario", choices=sorted(scenarios), help="which scenario")
    run.add_argument(
        "experiment", nargs="?", default=None, help="sweeping: reproduce, perturb, extrapolate or all (default)"
    )
    run.add_argument("--out", default=None, help="output folder (default: out/SCENARIO)")
    run.add_argument("--video", action="store_true", help="also save an MP4 (scenarios in MuJoCo)")
    run.add_argument(
        "--viewer", action="store_true", help="interactive MuJoCo viewer where a display exists (sweeping)"
    )
    run.add_argument("--json", action="store_true", help="print all metrics as JSON instead of the summary")
    args = parser.parse_args(argv)
    out = args.out or f"out/{args.scenario}"
    module = scenarios[args.scenario]
    scenario = module.run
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
    summary = getattr(module, "summary", None)
    if args.json or summary is None:
        json.dump(metrics, sys.stdout, indent=2)
        print()
    else:
        print(summary(metrics))
    print(f"wrote {out}/ (metrics.json, figures)")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
