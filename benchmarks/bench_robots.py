"""Speed of robot loading and of the physics loop (issue targets: cached load < 1 s, Talos
physics >= 5x real time).

- load: ``load_robot(name, base)`` with the compiled model already in the cache (median of
  5 loads after the first one, which compiles and fills a fresh cache folder; that first
  time is shown too, and benefits from MuJoCo's in-process mesh cache after the first robot);
- physics: real-time factor (simulated s per wall-clock s) of Talos, fixed and floating
  base, standing at home for 5 s of simulated time at 1 kHz; "mj_step" is MuJoCo alone,
  "loop" is ``Simulator.step`` (joint controller with gravity compensation, wrenches,
  observers). Median of 3 runs.

Run: ``MUJOCO_GL=egl python benchmarks/bench_robots.py``.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

import mujoco

from tpgmm_wbc.robots import ModelCache, load_robot
from tpgmm_wbc.simulation import Simulator

LOADS = [("planar_3link", "fixed"), ("g1", "fixed"), ("g1", "floating"), ("talos", "fixed"), ("talos", "floating")]
SIM_SECONDS = 5.0


def _timed(call) -> float:
    start = time.perf_counter()
    call()
    return time.perf_counter() - start


def bench_loads(cache_dir: Path) -> list[tuple[str, float, float]]:
    rows = []
    for name, base in LOADS:
        cache = ModelCache(cache_dir)
        cold = _timed(lambda: load_robot(name, base=base, cache=cache))
        warm = statistics.median(_timed(lambda: load_robot(name, base=base, cache=cache)) for _ in range(5))
        rows.append((f"{name} ({base})", cold, warm))
    return rows


def bench_physics(base: str) -> tuple[float, float]:
    robot = load_robot("talos", base=base)
    raw, loop = [], []
    steps = int(SIM_SECONDS / robot.mj_model.opt.timestep)
    for _ in range(3):
        sim = Simulator(robot)
        loop.append(SIM_SECONDS / _timed(lambda: sim.step(steps)))
        sim.reset()
        sim.controller.apply()  # hold the home targets; MuJoCo alone from here

        def raw_steps():
            for _ in range(steps):
                mujoco.mj_step(sim.model, sim.data)

        raw.append(SIM_SECONDS / _timed(raw_steps))
    return statistics.median(raw), statistics.median(loop)


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        loads = bench_loads(Path(tmp))
    print("model load                  compile (s)   cached (s, median of 5)   target")
    for label, cold, warm in loads:
        print(f"{label:<27} {cold:>10.3f}   {warm:>10.3f}                  < 1 s {'ok' if warm < 1 else 'MISSED'}")
    print()
    print("Talos physics, 1 kHz        mj_step (x real time)   loop (x real time)   target")
    for base in ("fixed", "floating"):
        raw, loop = bench_physics(base)
        print(
            f"talos ({base}){'':<{15 - len(base)}} {raw:>12.1f}            {loop:>12.1f}          "
            f">= 5x {'ok' if loop >= 5 else 'MISSED'}"
        )


if __name__ == "__main__":
    main()
