"""Wall time of one 8-cell sweep serial, with local worker processes and with Ray (issue 18).

The sweep: the sweeping scenario's extrapolation, 8 area turns from -90 to +45 deg, full
8 s reproductions (``--duration``), one shared learning (the scenario's: 4 demonstrations,
K = 10). The learning is done once first (a one-cell sweep of the same learning key into a
base folder); each executor then runs the same 8 cells in its own copy of that folder, so the
times compare the cells' execution, not the learning. Each executor is timed end to end as the
command a user types, ``tpgmm-wbc sweep FILE --executor X --workers N`` (its imports, its
workers' start, the cells, the table and the figures), in a fresh process.

Run: ``MUJOCO_GL=egl python benchmarks/bench_sweeps.py [--workers 2] [--duration 8]
[--executors serial,local,ray] [--repeat 1] [--out out/bench_sweeps] [--learned DIR]``; it
prints each wall time (and the CPU time of the command and the processes it waited for) and
the speed-ups over serial (issue 18's aim: at least 1.7 on 2 cores). ``--repeat N`` runs the
executors N times in turn (serial, local, ray, serial, ...: on a shared machine the load
drifts alike for all) and compares the medians. ``--learned`` reuses the learning of an
earlier sweep folder (the scenario's defaults, e.g. the generalisation map's).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

import yaml

AIM = 1.7


def sweep_file(duration: float, n: int, quick: bool) -> dict:
    turns = [round(-90.0 + i * 135.0 / (n - 1), 6) for i in range(n)]
    # --quick: a check of the benchmark itself (2 demonstrations of 2 s), not a measurement
    learning = {"n_demonstrations": 2, "demonstration_s": 2.0} if quick else {}
    return {
        "scenario": "sweeping",
        "experiment": "extrapolate",
        "parameters": {"turn_deg": turns},
        "fixed": {"duration_s": duration, **learning},
        "metrics": ["area_position_rmse_m", "head_to_sweep_point_m"],
        "figures": [{"kind": "curve", "x": "turn_deg", "metric": "area_position_rmse_m"}],
    }


def command(*args: str) -> list[str]:
    return [sys.executable, "-m", "tpgmm_wbc.cli", *args]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--duration", type=float, default=8.0, help="s of each reproduction (default 8)")
    parser.add_argument("--cells", type=int, default=8)
    parser.add_argument("--executors", default="serial,local,ray")
    parser.add_argument("--repeat", type=int, default=1, help="runs of each executor, in turn (medians compared)")
    parser.add_argument("--out", type=Path, default=Path("out/bench_sweeps"))
    parser.add_argument("--quick", action="store_true", help="a short learning: checks the script, measures nothing")
    parser.add_argument(
        "--learned",
        type=Path,
        default=None,
        metavar="DIR",
        help="a sweep folder that holds this learning already (e.g. out/sweeps/sweeping_extrapolation): "
        "its models/ are reused instead of learning",
    )
    args = parser.parse_args()
    executors = args.executors.split(",")

    shutil.rmtree(args.out, ignore_errors=True)
    args.out.mkdir(parents=True)
    spec = sweep_file(args.duration, args.cells, args.quick)
    spec_path = args.out / "bench.yaml"
    spec_path.write_text(yaml.safe_dump(spec, sort_keys=False))
    learning = dict(spec, parameters={"turn_deg": [0.0]}, fixed={**spec["fixed"], "duration_s": 0.1}, figures=[])
    learning_path = args.out / "learning.yaml"
    learning_path.write_text(yaml.safe_dump(learning, sort_keys=False))
    base = args.out / "base"
    start = time.perf_counter()
    if args.learned is not None:
        base.mkdir()
        shutil.copytree(args.learned / "models", base / "models")
        shutil.copy(args.learned / "sweep.json", base / "sweep.json")
    subprocess.run(command("sweep", str(learning_path), "--out", str(base), "--executor", "serial"), check=True)
    print(f"learning (once, shared by every executor's cells): {time.perf_counter() - start:.1f} s", flush=True)

    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    times: dict[str, list[float]] = {name: [] for name in executors}
    for run in range(args.repeat):
        for name in executors:
            out = args.out / f"{name}_{run}"
            shutil.copytree(base, out)
            seconds, cpu = timed(
                command("sweep", str(spec_path), "--out", str(out), "--executor", name, "--workers", str(args.workers)),
                env,
            )
            times[name].append(seconds)
            load = os.getloadavg()[0]
            print(
                f"{name:>6}: {seconds:6.1f} s for {args.cells} cells of {args.duration:g} s "
                f"(cpu {cpu:5.1f} s, a cell's median wall time {median_cell(out):.2f} s, load {load:.1f})",
                flush=True,
            )
    median = {name: statistics.median(values) for name, values in times.items()}
    if args.repeat > 1:
        print("medians: " + ", ".join(f"{name} {value:.1f} s" for name, value in median.items()))
    if "serial" in median:
        for name, seconds in median.items():
            if name != "serial":
                ratio = median["serial"] / seconds
                verdict = "meets" if ratio >= AIM else "below"
                print(f"speed-up {name} / serial: {ratio:.2f}x ({verdict} the aim of {AIM}x, {args.workers} workers)")


def median_cell(out: Path) -> float:
    """The median wall time of the sweep's cells in ``out`` (its records), s: with two cells
    side by side on two cores, how much each slows the other (memory, a shared core)."""
    from tpgmm_wbc.sweeps.results import read_record

    ids = json.loads((out / "sweep.json").read_text())["cells"]
    return statistics.median(read_record(out, cell_id)["wall_time_s"] for cell_id in ids)


def timed(cmd: list[str], env: dict) -> tuple[float, float]:
    """The wall time of ``cmd`` and the CPU time (user + system) of it and the processes it
    waited for (a local Ray's workers are the children of its raylet: counted as far as each
    parent waited), s."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, stdout=subprocess.DEVNULL)
    seconds = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return seconds, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


if __name__ == "__main__":
    main()
