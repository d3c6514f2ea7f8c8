"""Controller tick against mink's, side by side in one interleaved run (issues 4 and 17).

Talos, fixed base and floating base; two hand pose tasks (mink cost 1 -> weight 1), posture
on all joints (mink cost 1e-3 -> weight 1e-6), configuration limit only, dt = 2 ms, hand
targets on 5 cm circles at 0.5 Hz; warm-up + timed ticks per base. A tick is kinematics
update + QP build + solve + integration (target updates happen outside the timed region).
Only two variants run, interleaved tick by tick in a random order drawn every tick (a fixed
order would always run ours right after mink, with mink's data in the caches, and more
variants of ours would push mink's data out of them):

* ``mink``: ``mink.solve_ik(..., "daqp")`` + ``Configuration.integrate_inplace``;
* ``ours``: :class:`tpgmm_wbc.control.Controller` (DAQP with the unconstrained fast path;
  the compiled tick, ``fused=True``).

Per base: the median tick of each, ours / mink, the largest final joint difference to mink
(rad), our failed solves and the share of ticks answered by the unconstrained fast path.
``--profile`` adds a separate sequential run per base with the per-stage medians of both;
``--plot PNG`` (implies ``--profile``) draws them as stacked bars (docs/performance.md).
``--reference`` adds a separate interleaved run of ours against our reference path
(``Controller(fused=False)``: numpy objective and bounds, Pinocchio's frame Jacobians,
LAPACK's dposv) on the same ticks: compiled / reference medians and the largest velocity
difference (both solved at the reference's configuration).

    MUJOCO_GL=egl .venv/bin/python benchmarks/bench_controller.py [--ticks 2000] [--warmup 200] \\
        [--profile] [--plot PNG] [--reference]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import mink
import numpy as np

from tpgmm_wbc.control import ConfigurationLimit, Controller, FramePoseTask, PostureTask
from tpgmm_wbc.robots import load_robot

DT = 0.002
HANDS = ("left_hand", "right_hand")
RADIUS, FREQUENCY = 0.05, 0.5
BASES = ("fixed", "floating")


def circle_offset(t: float, side: float) -> np.ndarray:
    """5 cm circle at 0.5 Hz in the y-z plane, starting at the initial pose (m)."""
    phase = 2.0 * np.pi * FREQUENCY * t
    return RADIUS * np.array([0.0, side * (np.cos(phase) - 1.0), np.sin(phase)])


def start_configuration(robot) -> np.ndarray:
    """Home (nq,), joints moved 0.05 rad inside any limit they touch (the grippers sit on their
    upper limit at home), so that no bound is active at the start for either variant."""
    limits = robot.kinematics("pinocchio").joint_limits()
    q = robot.home.copy()
    base = robot.joint_map.n_base_q
    q[base:] = np.clip(q[base:], limits.lower + 0.05, limits.upper - 0.05)
    return q


class Ours:
    """Our controller on the benchmark problem."""

    def __init__(self, robot, profile: bool = False, fused: bool = True):
        self.hands = [FramePoseTask(h, weight=1.0) for h in HANDS]
        posture = PostureTask(weight=1e-6)
        self.controller = Controller(
            robot, self.hands + [posture], [ConfigurationLimit()], dt=DT, profile=profile, fused=fused
        )
        self.q = start_configuration(robot)
        self.controller.model.update(self.q)
        for task in self.hands + [posture]:
            task.set_target_from_configuration(self.controller.model)
        self.start = [task.target.copy() for task in self.hands]
        self.failures = 0
        self.result = None

    def set_targets(self, t: float) -> None:
        for task, start, side in zip(self.hands, self.start, (1.0, -1.0)):
            pose = start.copy()
            pose[4:] += circle_offset(t, side)
            task.set_target_pose(pose)

    def tick(self) -> None:
        result = self.controller.solve(self.q)
        self.failures += not result.ok
        self.q = self.controller.integrate(self.q, result.velocity)
        self.result = result

    @property
    def answer_rate(self) -> float:
        """Share of solves answered by the unconstrained fast path."""
        solver = self.controller._ctx.solvers[0]
        return solver.fast_solves / max(solver.calls, 1)


class Mink:
    """mink on the same problem (its site frames are the same frames)."""

    def __init__(self, robot):
        model = robot.mj_model
        self.robot = robot
        self.configuration = mink.Configuration(model)
        qpos = model.qpos0.copy()
        robot.joint_map.to_mujoco_qpos(start_configuration(robot), qpos)
        self.configuration.update(qpos)
        self.hands = [mink.FrameTask(h, "site", position_cost=1.0, orientation_cost=1.0) for h in HANDS]
        self.tasks = self.hands + [mink.PostureTask(model, cost=1e-3)]
        for task in self.tasks:
            task.set_target_from_configuration(self.configuration)
        self.start = [task.transform_target_to_world.wxyz_xyz.copy() for task in self.hands]
        self.limits = [mink.ConfigurationLimit(model)]

    def set_targets(self, t: float) -> None:
        for task, start, side in zip(self.hands, self.start, (1.0, -1.0)):
            pose = start.copy()
            pose[4:] += circle_offset(t, side)
            task.set_target(mink.SE3(pose))

    def tick(self) -> None:
        velocity = mink.solve_ik(self.configuration, self.tasks, DT, "daqp", limits=self.limits)
        self.configuration.integrate_inplace(velocity, DT)

    @property
    def q(self) -> np.ndarray:
        return self.configuration.q[self.robot.joint_map.mj_qpos_index]


def compare(robot, ticks: int, warmup: int, seed: int) -> dict:
    """Interleaved run of mink and ours on one robot: medians (us), ratio, joint difference."""
    variants = {"mink": Mink(robot), "ours": Ours(robot)}
    names = list(variants)
    times = {name: [] for name in names}
    clock = time.perf_counter
    rng = np.random.default_rng(seed)
    for k in range(warmup + ticks):
        t = k * DT
        for index in rng.permutation(len(names)):
            variant = variants[names[index]]
            variant.set_targets(t)
            start = clock()
            variant.tick()
            elapsed = clock() - start
            if k >= warmup:
                times[names[index]].append(elapsed)
    medians = {name: 1e6 * float(np.median(times[name])) for name in names}
    ours, reference = variants["ours"], variants["mink"]
    base = robot.joint_map.n_base_q
    return {
        "median_us": medians,
        "ratio": medians["ours"] / medians["mink"],
        "joint_difference": float(np.abs(ours.q[base:] - reference.q[base:]).max()),
        "base_difference": float(np.abs(ours.q[:base] - reference.q[:base]).max()) if base else 0.0,
        "travel": float(np.abs(reference.q[base:] - start_configuration(robot)[base:]).max()),
        "failures": ours.failures,
        "answer_rate": ours.answer_rate,
    }


def compare_reference(robot, ticks: int, warmup: int, seed: int) -> dict:
    """Interleaved run of ours (compiled) and our reference path, both solving at the
    reference's configuration: medians (us), ratio, largest velocity difference (rad/s)."""
    variants = {"compiled": Ours(robot), "reference": Ours(robot, fused=False)}
    names = list(variants)
    times = {name: [] for name in names}
    clock = time.perf_counter
    rng = np.random.default_rng(seed)
    largest = 0.0
    for k in range(warmup + ticks):
        q = variants["reference"].q
        velocities = {}
        for index in rng.permutation(len(names)):
            variant = variants[names[index]]
            variant.set_targets(k * DT)
            variant.q = q
            start = clock()
            variant.tick()
            elapsed = clock() - start
            velocities[names[index]] = variant.result.velocity
            if k >= warmup:
                times[names[index]].append(elapsed)
        largest = max(largest, float(np.abs(velocities["compiled"] - velocities["reference"]).max()))
    medians = {name: 1e6 * float(np.median(times[name])) for name in names}
    return {"median_us": medians, "ratio": medians["compiled"] / medians["reference"], "velocity_difference": largest}


def stages(robot, ticks: int) -> dict:
    """Median time (us) of each stage of a tick, mink's then ours (sequential, not timed
    against each other): where each spends the tick."""
    import qpsolvers

    clock = time.perf_counter
    reference = Mink(robot)
    parts = {"update": [], "build": [], "solve": [], "integrate": []}
    for k in range(ticks):
        reference.set_targets(k * DT)
        configuration = reference.configuration
        t0 = clock()
        configuration.update()
        t1 = clock()
        problem = mink.build_ik(configuration, reference.tasks, DT, limits=reference.limits)
        t2 = clock()
        solution = qpsolvers.solve_problem(problem, solver="daqp")
        t3 = clock()
        configuration.integrate_inplace(solution.x / DT, DT)  # (it runs the kinematics again)
        t4 = clock()
        for name, value in zip(parts, (t1 - t0, t2 - t1, t3 - t2, t4 - t3)):
            parts[name].append(value)
    out = {f"mink.{name}": 1e6 * float(np.median(v)) for name, v in parts.items()}
    ours = Ours(robot, profile=True)
    names = ("kinematics", "limits", "build", "qp_solver", "bookkeeping", "integrate")
    parts = {name: [] for name in names}
    for k in range(ticks):
        ours.set_targets(k * DT)
        start = clock()
        result = ours.controller.solve(ours.q)
        t_solve = clock()
        ours.q = ours.controller.integrate(ours.q, result.velocity)
        parts["integrate"].append(clock() - t_solve)
        timings = result.timings
        for name in names[:4]:
            parts[name].append(timings[name])
        # the call itself and the result (outside the profiled region)
        parts["bookkeeping"].append(t_solve - start - timings["kinematics"] - timings["limits"] - timings["solve"])
    out.update({f"ours.{name}": 1e6 * float(np.median(v)) for name, v in parts.items()})
    return out


def run(ticks: int = 2000, warmup: int = 200, profile: bool = False, reference: bool = False) -> dict:
    report = {"ticks": ticks, "warmup": warmup}
    for seed, base in enumerate(BASES):
        robot = load_robot("talos", base=base)
        report[base] = compare(robot, ticks, warmup, seed)
        if profile:
            report[base]["stages_us"] = stages(robot, ticks)
        if reference:
            report[base]["reference"] = compare_reference(robot, ticks, warmup, seed)
    return report


def plot_stages(report: dict, path: str) -> None:
    """Stacked bars (us) of each stage's median tick time, mink and ours, per base."""
    from tpgmm_wbc.scenarios.plotting import pyplot, save

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 3.6))
    # one name per stage for both (mink's limits are inside its build)
    common = {"update": "kinematics", "solve": "qp", "qp_solver": "qp", "build": "task rows, H, c"}
    stages = ("kinematics", "limits", "task rows, H, c", "qp", "bookkeeping", "integrate")
    colours = dict(zip(stages, plt.cm.tab10.colors))
    bars = [(f"{who}\n{base}", who, report[base]["stages_us"]) for base in BASES for who in ("mink", "ours")]
    top = 0.0
    for x, (_label, who, st) in enumerate(bars):
        values = {
            common.get(k.split(".", 1)[1], k.split(".", 1)[1]): v for k, v in st.items() if k.startswith(who + ".")
        }
        bottom = 0.0
        for stage in stages:
            value = values.get(stage, 0.0)
            ax.bar(x, value, bottom=bottom, color=colours[stage], label=stage)
            bottom += value
        ax.text(x, bottom, f"{bottom:.0f}", ha="center", va="bottom", fontsize=8)
        top = max(top, bottom)
    ax.set_ylim(0.0, 1.15 * top)
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles))
    ax.legend(unique.values(), unique.keys(), fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    ax.set_xticks(range(len(bars)), [label for label, _, _ in bars], fontsize=8)
    ax.set_ylabel("median per tick, us")
    ax.set_title("Talos IK tick by stage (sequential runs; bars: sum of stage medians)", fontsize=9)
    fig.tight_layout()
    save(fig, Path(path))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--ticks", type=int, default=2000)
    parser.add_argument("--warmup", type=int, default=200)
    parser.add_argument("--profile", action="store_true", help="per-stage split (separate sequential run)")
    parser.add_argument("--plot", metavar="PNG", help="save the per-stage split as stacked bars (implies --profile)")
    parser.add_argument("--reference", action="store_true", help="also time ours against our reference path")
    args = parser.parse_args()
    report = run(args.ticks, args.warmup, args.profile or bool(args.plot), args.reference)
    print(
        f"Talos, 2 hand pose tasks + posture, configuration limit, DAQP, dt {DT * 1e3:.0f} ms, "
        f"{report['warmup']} warm-up + {report['ticks']} timed ticks per base, mink and ours interleaved"
    )
    print(
        f"{'base':9s} {'mink us':>8s} {'ours us':>8s} {'ours/mink':>10s} {'max|dq| rad':>12s} "
        f"{'failed':>7s} {'fast path':>10s}"
    )
    for base in BASES:
        r = report[base]
        print(
            f"{base:9s} {r['median_us']['mink']:8.1f} {r['median_us']['ours']:8.1f} {r['ratio']:10.3f} "
            f"{r['joint_difference']:12.2e} {r['failures']:7d} {r['answer_rate']:10.2f}"
        )
    for base in BASES:
        r = report[base]
        print(
            f"{base}: largest joint travel {r['travel']:.3f} rad"
            + (f", final base difference to mink {r['base_difference']:.2e}" if base == "floating" else "")
        )
        if "stages_us" in r:
            print("  stage medians (us): " + ", ".join(f"{k} {v:.1f}" for k, v in r["stages_us"].items()))
        if "reference" in r:
            ref = r["reference"]
            print(
                f"  ours compiled / reference path (interleaved): {ref['median_us']['compiled']:.1f} / "
                f"{ref['median_us']['reference']:.1f} us = {ref['ratio']:.3f}, "
                f"largest velocity difference {ref['velocity_difference']:.2e} rad/s"
            )
    if args.plot:
        plot_stages(report, args.plot)
        print(f"wrote {args.plot}")


if __name__ == "__main__":
    main()
