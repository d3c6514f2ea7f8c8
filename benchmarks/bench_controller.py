"""Controller speed, side by side with mink in one interleaved run (issue 4).

Talos, fixed base; two hand pose tasks (mink cost 1 -> weight 1), posture on all joints
(mink cost 1e-3 -> weight 1e-6), configuration limit only, dt = 2 ms, hand targets on 5 cm
circles at 0.5 Hz; 200 warm-up + 2000 timed ticks. A tick is kinematics update + QP build +
solve + integration (target updates happen outside the timed region for every variant).
Variants, interleaved tick by tick in a random order drawn every tick (a fixed rotation
would always run the same variant right after mink, with mink's data in the caches):

* ``mink``: ``mink.solve_ik(..., "daqp")`` + ``Configuration.integrate_inplace``;
* ``ours``: :class:`tpgmm_wbc.control.Controller` (DAQP with the unconstrained fast path);
* ``ours-full``: the same with full (non-diagonal) 6x6 hand weights and 32x32 posture weight;
* ``ours-daqp``: the fast path off (every tick goes to DAQP);
* ``ours-osqp`` / ``ours-proxqp``: the other direct backends (fast path off).

Reports the median tick of each variant, the ratios to mink and the largest difference of
final joint angles between ours and mink (same diagonal-weight problem).

    MUJOCO_GL=egl .venv/bin/python benchmarks/bench_controller.py [--ticks 2000] [--warmup 200]
"""

from __future__ import annotations

import argparse
import time

import mink
import numpy as np

from tpgmm_wbc.control import ConfigurationLimit, Controller, FramePoseTask, PostureTask, make_solver
from tpgmm_wbc.robots import load_robot

DT = 0.002
HANDS = ("left_hand", "right_hand")
RADIUS, FREQUENCY = 0.05, 0.5


def circle_offset(t: float, side: float) -> np.ndarray:
    """5 cm circle at 0.5 Hz in the y-z plane, starting at the initial pose (m)."""
    phase = 2.0 * np.pi * FREQUENCY * t
    return RADIUS * np.array([0.0, side * (np.cos(phase) - 1.0), np.sin(phase)])


def start_configuration(robot) -> np.ndarray:
    """Home, moved 0.05 rad inside any joint limit it touches (the grippers sit on their upper
    limit at home), so that no bound is active at the start for any variant."""
    limits = robot.kinematics("pinocchio").joint_limits()
    return np.clip(robot.home, limits.lower + 0.05, limits.upper - 0.05)


def random_spd(rng: np.random.Generator, n: int, scale: float) -> np.ndarray:
    """A full symmetric positive definite matrix with eigenvalues in [0.5, 1.5] * scale."""
    basis, _ = np.linalg.qr(rng.normal(size=(n, n)))
    return scale * (basis * rng.uniform(0.5, 1.5, n)) @ basis.T


class Ours:
    """Our controller on the benchmark problem."""

    def __init__(self, robot, full: bool = False, solver: str = "daqp", fast_path: bool = True):
        rng = np.random.default_rng(0)
        self.hands = [FramePoseTask(h, weight=random_spd(rng, 6, 1.0) if full else 1.0) for h in HANDS]
        n = len(robot.joint_names)
        posture = PostureTask(weight=random_spd(rng, n, 1e-6) if full else 1e-6)
        self.controller = Controller(
            robot,
            self.hands + [posture],
            [ConfigurationLimit()],
            dt=DT,
            solver=make_solver(solver, unconstrained_first=fast_path),
        )
        self.q = start_configuration(robot)
        self.controller.model.update(self.q)
        for task in self.hands + [posture]:
            task.set_target_from_configuration(self.controller.model)
        self.start = [task.target.copy() for task in self.hands]
        self.failures = 0

    def set_targets(self, t: float) -> None:
        for task, start, side in zip(self.hands, self.start, (1.0, -1.0)):
            pose = start.copy()
            pose[4:] += circle_offset(t, side)
            task.set_target_pose(pose)

    def tick(self) -> None:
        result = self.controller.solve(self.q)
        self.failures += not result.ok
        self.q = self.controller.integrate(self.q, result.velocity)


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


def run(ticks: int = 2000, warmup: int = 200) -> dict:
    robot = load_robot("talos", base="fixed")
    variants = {
        "mink": Mink(robot),
        "ours": Ours(robot),
        "ours-full": Ours(robot, full=True),
        "ours-daqp": Ours(robot, fast_path=False),
        "ours-proxqp": Ours(robot, solver="proxqp", fast_path=False),
        "ours-osqp": Ours(robot, solver="osqp", fast_path=False),
    }
    names = list(variants)
    times = {name: [] for name in names}
    clock = time.perf_counter
    rng = np.random.default_rng(1)
    for k in range(warmup + ticks):
        t = k * DT
        for index in rng.permutation(len(names)):
            name = names[index]
            variant = variants[name]
            variant.set_targets(t)
            start = clock()
            variant.tick()
            elapsed = clock() - start
            if k >= warmup:
                times[name].append(elapsed)
    medians = {name: float(np.median(times[name])) for name in names}
    mink_q = variants["mink"].q
    report = {
        "median_us": {name: 1e6 * m for name, m in medians.items()},
        "ratio_to_mink": {name: medians[name] / medians["mink"] for name in names},
        "full_over_diagonal": medians["ours-full"] / medians["ours"],
        "final_joint_difference_vs_mink": float(np.abs(variants["ours"].q - mink_q).max()),
        "final_joint_difference_daqp_vs_mink": float(np.abs(variants["ours-daqp"].q - mink_q).max()),
        "hand_travel": float(np.abs(mink_q - start_configuration(robot)).max()),
        "failures": {name: variants[name].failures for name in names if name != "mink"},
        "fast_path_share": {
            name: variants[name].controller._ctx.solvers[0].fast_solves
            / max(variants[name].controller._ctx.solvers[0].calls, 1)
            for name in names
            if name != "mink"
        },
        "ticks": ticks,
        "warmup": warmup,
    }
    report["breakdown_us"] = breakdown(robot, ticks)
    return report


def breakdown(robot, ticks: int) -> dict:
    """Median time of each stage of a tick (a separate, sequential run after the comparison):
    where mink's abstractions spend the tick, and where ours does."""
    import qpsolvers

    clock = time.perf_counter
    reference = Mink(robot)
    stages = {"update": [], "build": [], "solve": [], "integrate": []}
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
        for name, value in zip(stages, (t1 - t0, t2 - t1, t3 - t2, t4 - t3)):
            stages[name].append(value)
    out = {f"mink.{name}": 1e6 * float(np.median(v)) for name, v in stages.items()}
    ours = Ours(robot)
    ours.controller.profile = True
    parts = {"kinematics": [], "limits": [], "solve": [], "integrate": []}
    for k in range(ticks):
        ours.set_targets(k * DT)
        result = ours.controller.solve(ours.q)
        t0 = clock()
        ours.q = ours.controller.integrate(ours.q, result.velocity)
        parts["integrate"].append(clock() - t0)
        for name in ("kinematics", "limits", "solve"):
            parts[name].append(result.timings[name])
    out.update({f"ours.{name}": 1e6 * float(np.median(v)) for name, v in parts.items()})
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--ticks", type=int, default=2000)
    parser.add_argument("--warmup", type=int, default=200)
    args = parser.parse_args()
    report = run(args.ticks, args.warmup)
    print(
        f"Talos fixed base, 2 hand pose tasks + posture, configuration limit, dt {DT * 1e3:.0f} ms, "
        f"{report['warmup']} warm-up + {report['ticks']} timed ticks, interleaved"
    )
    print(f"{'variant':14s} {'median us/tick':>15s} {'ratio to mink':>14s}")
    for name, value in report["median_us"].items():
        print(f"{name:14s} {value:15.1f} {report['ratio_to_mink'][name]:14.3f}")
    print(f"full-weight / diagonal-weight tick: {report['full_over_diagonal']:.3f}")
    print(
        f"final joint angles, ours vs mink: max |dq| = {report['final_joint_difference_vs_mink']:.2e} rad "
        f"(fast path off: {report['final_joint_difference_daqp_vs_mink']:.2e}); "
        f"largest joint travel {report['hand_travel']:.3f} rad"
    )
    print(f"solver failures: {report['failures']}")
    print(
        "share of ticks answered by the unconstrained fast path: "
        + ", ".join(f"{k} {v:.2f}" for k, v in report["fast_path_share"].items())
    )
    print(
        "stage medians (us, separate sequential run): "
        + ", ".join(f"{k} {v:.1f}" for k, v in report["breakdown_us"].items())
    )


if __name__ == "__main__":
    main()
