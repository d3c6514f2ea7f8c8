"""Robustness of the control loop over a long run with random reachable and unreachable targets.

    python scenarios/robustness.py [--ticks 100000] [--stack talos_hands] [--kinematic] [--out out/robustness]

Talos on a fixed base (``tasks/talos_hands.yaml``: both tool poses + posture, 2 ms tick) in
MuJoCo physics (or, with ``--kinematic``, on a kinematic plant). Every 0.5 s both hand
targets jump to a new random pose: half of them reachable (the tool poses of a random
configuration within the joint limits), half unreachable (1.5-3 m from the shoulder, or
100 m away, random orientation). Counted over the run: non-finite values (commanded
velocity, joint targets, measured state), exceptions escaping a tick, joint-limit violations
(commanded targets beyond the limits by more than 1e-9 rad; measured joints beyond them by
more than 1e-3 rad: the physics' soft limits), tick statuses, and memory (tracemalloc's
traced bytes and the process RSS after a warm-up and at the end). Prints a summary (``--json``:
all the metrics) and saves ``metrics.json`` and the executed time series, every 10th tick or
sparser (at most 5000 samples: ``runs/random_targets.npz``, :data:`RUN_KEYS`; the folder is
replaced once the run is complete,
:mod:`tpgmm_wbc.scenarios.outputs`); a progress bar on a terminal. The test suite runs a
2 000-tick version (tests/control/test_robustness.py).
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import sys
import time
import tracemalloc

import numpy as np

from tpgmm_wbc.errors import TpgmmWbcError
from tpgmm_wbc.runtime import load_stack
from tpgmm_wbc.runtime.loop import ControlLoop, KinematicPlant, TickStatus
from tpgmm_wbc.scenarios.outputs import RunOutputs
from tpgmm_wbc.scenarios.progress import Progress
from tpgmm_wbc.scenarios.run_files import QUATERNION, SAMPLES, TIME, key, write_runs
from tpgmm_wbc.simulation import Simulator

HANDS = {"left_hand": "left_tool", "right_hand": "right_tool"}
SHOULDERS = {"left_hand": "arm_left_1_link", "right_hand": "arm_right_1_link"}
TARGET_PERIOD = 250  # ticks between target jumps (0.5 s at 2 ms)
WARMUP = 1000  # ticks before the memory baseline
MEASURED_LIMIT_TOLERANCE = 1e-3  # rad: MuJoCo's joint limits are soft constraints
COMMANDED_LIMIT_TOLERANCE = 1e-9
RECORD_EVERY = 10  # ticks between the samples of the run file (at least)
MAX_RECORDS = 5000  # samples at most: a longer run is sampled more sparsely
RUN = "random_targets"  # runs/random_targets.npz
WORLD = "world (the fixed base's frame)"
#: The arrays of ``runs/random_targets.npz``: every ``stride``-th tick (metadata ``stride``),
#: after the tick (measured after the tick's physics on MuJoCo).
RUN_KEYS = {
    "time": {**TIME, "description": "time at the end of the tick, s from the start"},
    "tick": key((SAMPLES,), "index", "", "index of the tick"),
    "q": key((SAMPLES, "n"), "rad", "", "measured joint positions (the robot's joint order, base excluded)"),
    "q_target": key((SAMPLES, "n"), "rad", "", "commanded joint positions (joint targets, or the plant's joints)"),
    **{
        f"{hand}_{what}": key(
            (SAMPLES, 3 if kind == "position" else 4),
            "m" if kind == "position" else QUATERNION,
            WORLD,
            f"{text} {kind} of {frame} ({hand} task)",
        )
        for hand, frame in HANDS.items()
        for what, kind, text in (
            ("position", "position", "measured"),
            ("orientation", "orientation", "measured"),
            ("target_position", "position", "target"),
            ("target_orientation", "orientation", "target"),
        )
    },
}


def rss_bytes() -> int:
    """Resident set size of this process now (Linux /proc), bytes."""
    with open("/proc/self/statm") as stream:
        return int(stream.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


class RandomTargets:
    """Draws hand pose targets: reachable ones from random configurations, unreachable ones
    far from the shoulders."""

    def __init__(self, stack, rng: np.random.Generator):
        self.stack = stack
        self.rng = rng
        self.robot = stack.robot
        self.kinematics = self.robot.kinematics("pinocchio")
        self.kinematics.update(self.robot.home)
        self.shoulders = {h: self.kinematics.frame_pose(link).position for h, link in SHOULDERS.items()}
        self.reachable = 0
        self.unreachable = 0

    def draw(self) -> None:
        """Set new targets on both hand tasks."""
        rng = self.rng
        if rng.random() < 0.5:
            self.kinematics.update(self.robot.random_configuration(rng))
            for hand, frame in HANDS.items():
                pose = self.kinematics.frame_pose(frame)
                self.stack.task(hand).set_target(pose.position, pose.rotation)
            self.reachable += 1
        else:
            for hand in HANDS:
                direction = rng.normal(size=3)
                direction /= np.linalg.norm(direction)
                distance = 100.0 if rng.random() < 0.1 else rng.uniform(1.5, 3.0)
                quaternion = rng.normal(size=4)
                self.stack.task(hand).set_target(
                    self.shoulders[hand] + distance * direction, quaternion / np.linalg.norm(quaternion)
                )
            self.unreachable += 1


def run(
    ticks: int = 100_000,
    stack_name: str = "talos_hands",
    physics: bool = True,
    seed: int = 0,
    trace_memory: bool = True,
    progress: bool = True,
    outputs: RunOutputs | None = None,
) -> dict:
    """The long run; returns its metrics (see the module docstring). ``progress``: a bar on
    stderr if it is a terminal. ``outputs``: also save the run file ``runs/random_targets.npz``
    there (:data:`RUN_KEYS`, at most :data:`MAX_RECORDS` samples)."""
    stack = load_stack(stack_name)
    plant = Simulator(stack.robot) if physics else KinematicPlant(stack)
    loop = ControlLoop(stack, plant)
    loop.start()
    sim = loop.plant.sim if physics else None
    targets = RandomTargets(stack, np.random.default_rng(seed))
    limits = stack.controller.model.limits
    n_base_q = stack.controller.model.n_base_q
    counts = {"nonfinite": 0, "exceptions": 0, "commanded_violations": 0, "measured_violations": 0}
    statuses: dict[str, int] = {}
    reasons: dict[str, str] = {}
    worst_commanded = worst_measured = 0.0
    measured_excess = np.zeros(ticks)  # per tick, the largest excess of a measured joint (rad)
    memory: dict[str, float] = {}
    stride = max(RECORD_EVERY, -(-ticks // MAX_RECORDS))
    # Preallocated (before the memory baseline): recording does not look like a leak.
    n_joints = len(limits.lower)
    sizes = {k: [n_joints if s == "n" else s for s in spec["shape"][1:]] for k, spec in RUN_KEYS.items()}
    rows = {k: np.zeros((ticks // stride if outputs is not None else 0, *shape)) for k, shape in sizes.items()}
    measured = stack.robot.kinematics("pinocchio")  # the hands' poses at the measured joints
    bar = Progress([f"{ticks} ticks"], enabled=progress)
    start = time.perf_counter()
    for tick in range(ticks):
        if tick % 1000 == 0:
            bar(tick / ticks)
        if tick == WARMUP or (ticks <= WARMUP and tick == ticks // 4):
            gc.collect()
            if trace_memory:
                tracemalloc.start()
                memory["traced_start_bytes"] = tracemalloc.get_traced_memory()[0]
            memory["rss_start_bytes"] = rss_bytes()
            memory["start_tick"] = tick
        if tick == (ticks + memory.get("start_tick", 0)) // 2 and "start_tick" in memory:
            gc.collect()
            if trace_memory:
                memory["traced_mid_bytes"] = tracemalloc.get_traced_memory()[0]
            memory["rss_mid_bytes"] = rss_bytes()
        if tick % TARGET_PERIOD == 0:
            targets.draw()
        try:
            report = loop.tick()
        except Exception as exc:  # must never happen: the tick catches everything
            counts["exceptions"] += 1
            reasons.setdefault("exception", f"{type(exc).__name__}: {exc}")
            continue
        statuses[report.status.value] = statuses.get(report.status.value, 0) + 1
        if report.status is not TickStatus.OK:
            reasons.setdefault(report.status.value, report.reason)
        commanded = plant.controller.q_target if physics else loop.plant.q[n_base_q:]
        q, v = loop.plant.state()
        if not (
            np.isfinite(report.velocity).all()
            and np.isfinite(commanded).all()
            and np.isfinite(q).all()
            and np.isfinite(v).all()
        ):
            counts["nonfinite"] += 1
        excess = max(float((limits.lower - commanded).max()), float((commanded - limits.upper).max()))
        worst_commanded = max(worst_commanded, excess)
        counts["commanded_violations"] += excess > COMMANDED_LIMIT_TOLERANCE
        joints = q[n_base_q:]
        excess = max(float((limits.lower - joints).max()), float((joints - limits.upper).max()))
        worst_measured = max(worst_measured, excess)
        measured_excess[tick] = excess
        counts["measured_violations"] += excess > MEASURED_LIMIT_TOLERANCE
        if outputs is not None and tick % stride == stride - 1:
            _record(rows, tick // stride, measured, stack, tick, q, commanded)
    wall = time.perf_counter() - start
    bar(1.0)
    bar.close()
    gc.collect()
    if trace_memory and tracemalloc.is_tracing():
        memory["traced_end_bytes"] = tracemalloc.get_traced_memory()[0]
        memory["traced_peak_bytes"] = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    memory["rss_end_bytes"] = rss_bytes()
    metrics = {
        "ticks": ticks,
        "stack": stack_name,
        "plant": "mujoco physics (1 kHz)" if physics else "kinematic",
        "simulated_s": ticks * stack.dt,
        "wall_s": wall,
        "wall_per_tick_ms": 1e3 * wall / ticks,
        "target_draws": {"reachable": targets.reachable, "unreachable": targets.unreachable},
        **counts,
        "worst_commanded_excess_rad": worst_commanded,
        "worst_measured_excess_rad": worst_measured,
        "measured_excess_rad_p50_p99": [float(np.percentile(measured_excess, p)) for p in (50, 99)],
        "ticks_measured_excess_over_1e-2_rad": int((measured_excess > 1e-2).sum()),
        "statuses": statuses,
        "first_reasons": reasons,
        "memory": memory,
        "fallen": bool(sim.is_fallen()) if sim is not None else False,
        # physics steps with some joint torque at its motor's limit (target jumps ask for
        # velocity steps the stiff joint layer cannot deliver)
        "torque_saturated_steps": int(sim.controller.saturated_steps) if sim is not None else 0,
    }
    if outputs is not None:
        metadata = {
            "scenario": "robustness",
            "experiment": RUN,
            "robot": stack.robot.name,
            "base": "fixed" if n_base_q == 0 else "floating",
            "stack": stack_name,
            "plant": metrics["plant"],
            "dt_s": stack.dt,
            "stride": stride,
            "seed": seed,
            "push": None,
            "keys": RUN_KEYS,
        }
        metrics["runs"] = write_runs(outputs, {RUN: (rows, metadata)})
    return metrics


def _record(
    rows: dict[str, np.ndarray], i: int, kinematics, stack, tick: int, q: np.ndarray, commanded: np.ndarray
) -> None:
    """Sample ``i`` of the run file (:data:`RUN_KEYS`), after ``tick``: ``q`` the plant's
    measured configuration (nq,), ``commanded`` the joints' targets (n,)."""
    kinematics.update(q)
    rows["time"][i] = (tick + 1) * stack.dt
    rows["tick"][i] = tick
    rows["q"][i] = q[stack.controller.model.n_base_q :]
    rows["q_target"][i] = commanded
    for hand, frame in HANDS.items():
        pose = kinematics.frame_pose(frame)
        target = stack.task(hand).target
        rows[f"{hand}_position"][i] = pose.position
        rows[f"{hand}_orientation"][i] = pose.quaternion
        rows[f"{hand}_target_position"][i] = target[4:]
        rows[f"{hand}_target_orientation"][i] = target[:4] / np.linalg.norm(target[:4])


def summary(metrics: dict) -> str:
    """The run's main numbers in a few lines; ``metrics.json`` has them all."""
    memory = metrics["memory"]
    growth = ""
    if "rss_mid_bytes" in memory:
        growth = f"; RSS {(memory['rss_end_bytes'] - memory['rss_mid_bytes']) / 2**20:+.1f} MiB over the second half"
    if "traced_mid_bytes" in memory:
        growth += f", traced {(memory['traced_end_bytes'] - memory['traced_mid_bytes']) / 2**10:+.0f} KiB"
    draws = metrics["target_draws"]
    return "\n".join(
        [
            f"robustness: {metrics['ticks']} ticks ({metrics['simulated_s']:g} s) of {metrics['stack']} on "
            f"{metrics['plant']}, {draws['reachable']} reachable and {draws['unreachable']} unreachable targets",
            f"failures     {metrics['nonfinite']} non-finite, {metrics['exceptions']} exceptions, "
            f"{metrics['commanded_violations']} commanded and {metrics['measured_violations']} measured "
            f"joint-limit violations (worst measured {1e3 * metrics['worst_measured_excess_rad']:.1f} mrad); "
            f"fallen: {'yes' if metrics['fallen'] else 'no'}; torque at a motor limit in "
            f"{metrics.get('torque_saturated_steps', 0)} physics steps",
            "statuses     " + ", ".join(f"{k} {v}" for k, v in sorted(metrics["statuses"].items())),
            f"time         {metrics['wall_per_tick_ms']:.3f} ms per tick{growth}",
        ]
    )


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--ticks", type=int, default=100_000)
    parser.add_argument("--stack", default="talos_hands")
    parser.add_argument("--kinematic", action="store_true", help="kinematic plant instead of MuJoCo physics")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-tracemalloc", action="store_true", help="RSS only (tracing slows the run)")
    parser.add_argument("--out", default="out/robustness")
    parser.add_argument("--json", action="store_true", help="print all the metrics as JSON instead of the summary")
    parser.add_argument("--debug", action="store_true", help="show the traceback of an error")
    args = parser.parse_args()
    if not args.out.strip():
        parser.error("argument --out: expected a folder, got an empty path")
    try:
        with RunOutputs(args.out) as outputs:
            metrics = run(
                args.ticks, args.stack, not args.kinematic, args.seed, not args.no_tracemalloc, outputs=outputs
            )
            outputs.commit(metrics)
    except (TpgmmWbcError, OSError) as error:
        if args.debug:
            raise
        sys.exit(f"robustness: error: {error}")
    print(json.dumps(metrics, indent=2) if args.json else summary(metrics))
    print(f"wrote {args.out}/metrics.json", file=sys.stderr if args.json else sys.stdout)
