"""How the per-tick costs grow, and the physical floor of a tick (issue 17, docs/performance.md).

1. IK tick against the number of pose tasks: Talos, fixed base, n = 1, 2, 4, 6 frame pose
   tasks (hands, tools, feet; weight 1) + posture (1e-6) + configuration limit, DAQP, 2 ms
   ticks, targets on 5 cm circles; ours and mink interleaved tick by tick.
2. One arm's online skill step (``OnlineTPGMR.step_moving``: the moving frames' share of the
   product (3.56) and GMR at a time input (3.41-3.46)) against the number of components K
   (P = 2) and of frames P (K = 10), on random models of one pose block (d = 8).
3. Product + GMR over T steps of moving frames (``TPGMM.regress``), T = 100 ... 800.
4. The floor of a tick, against mink's and our tick interleaved in the same run: one
   Pinocchio kinematics pass, the two hands' errors (log6) and frame Jacobians, the QP's
   Hessian and gradient as products, the joint bounds, one stand-alone DAQP solve of that QP
   and the integration: the sum of these stages' medians.

Medians of one run; ratios are what to compare across machines.

    MUJOCO_GL=egl OPENBLAS_NUM_THREADS=1 python benchmarks/bench_scaling.py [--ticks 1000] [--plot PNG]
"""

from __future__ import annotations

import argparse
import time

import daqp
import mink
import numpy as np
import pinocchio as pin

# The sibling scripts' helpers (this folder is on the path when a script runs).
from bench_controller import start_configuration
from bench_core import median_time

from tpgmm_wbc.control import ConfigurationLimit, Controller, FramePoseTask, PostureTask
from tpgmm_wbc.geometry import quaternion as Q
from tpgmm_wbc.learning.online import OnlineTPGMR
from tpgmm_wbc.learning.pose_frames import PoseFrameBuilder, pose_task_parameters
from tpgmm_wbc.learning.tpgmm import TPGMM
from tpgmm_wbc.robots import load_robot

DT = 0.002
FRAMES = ("left_hand", "right_hand", "left_tool", "right_tool", "left_foot", "right_foot")
TASK_COUNTS = (1, 2, 4, 6)
COMPONENTS = (2, 5, 10, 20, 40)
FRAME_COUNTS = (1, 2, 3, 4)
STEPS = (100, 200, 400, 800)


def circle(t: float, index: int) -> np.ndarray:
    phase = 2.0 * np.pi * 0.5 * t + index
    return 0.05 * np.array([0.0, np.cos(phase) - np.cos(index), np.sin(phase) - np.sin(index)])


# ------------------------------------------------------------------ 1. tasks
def ik_scaling(robot, ticks: int) -> list[dict]:
    rows = []
    for n in TASK_COUNTS:
        frames = FRAMES[:n]
        # ours
        tasks = [FramePoseTask(f, weight=1.0) for f in frames]
        posture = PostureTask(weight=1e-6)
        controller = Controller(robot, tasks + [posture], [ConfigurationLimit()], dt=DT)
        q = start_configuration(robot)
        controller.model.update(q)
        for task in tasks + [posture]:
            task.set_target_from_configuration(controller.model)
        ours_start = [task.target.copy() for task in tasks]
        # mink
        configuration = mink.Configuration(robot.mj_model)
        qpos = robot.mj_model.qpos0.copy()
        robot.joint_map.to_mujoco_qpos(start_configuration(robot), qpos)
        configuration.update(qpos)
        mink_tasks = [mink.FrameTask(f, "site", position_cost=1.0, orientation_cost=1.0) for f in frames]
        all_mink = mink_tasks + [mink.PostureTask(robot.mj_model, cost=1e-3)]
        for task in all_mink:
            task.set_target_from_configuration(configuration)
        mink_start = [task.transform_target_to_world.wxyz_xyz.copy() for task in mink_tasks]
        limits = [mink.ConfigurationLimit(robot.mj_model)]

        times = {"ours": [], "mink": []}
        rng = np.random.default_rng(n)
        state = {"q": q}

        def tick_ours():
            result = controller.solve(state["q"])
            state["q"] = controller.integrate(state["q"], result.velocity)

        def tick_mink():
            velocity = mink.solve_ik(configuration, all_mink, DT, "daqp", limits=limits)
            configuration.integrate_inplace(velocity, DT)

        for k in range(200 + ticks):
            t = k * DT
            for i, (task, start) in enumerate(zip(tasks, ours_start)):
                pose = start.copy()
                pose[4:] += circle(t, i)
                task.set_target_pose(pose)
            for i, (task, start) in enumerate(zip(mink_tasks, mink_start)):
                pose = start.copy()
                pose[4:] += circle(t, i)
                task.set_target(mink.SE3(pose))
            for name in ("ours", "mink") if rng.random() < 0.5 else ("mink", "ours"):
                begin = time.perf_counter()
                tick_ours() if name == "ours" else tick_mink()
                if k >= 200:
                    times[name].append(time.perf_counter() - begin)
        medians = {name: 1e6 * float(np.median(v)) for name, v in times.items()}
        rows.append({"tasks": n, **medians, "ratio": medians["ours"] / medians["mink"]})
    return rows


# ------------------------------------------------------------------ 2. and 3. the skill
def random_model(rng: np.random.Generator, k: int, frames: int) -> TPGMM:
    """A TP-GMM of one pose block per frame (d = 8: time, position, quaternion components)."""
    means, covariances = [], []
    for _ in range(frames):
        mean = np.column_stack(
            [np.linspace(0.0, 8.0, k), rng.normal(0.0, 0.2, (k, 3)), Q.normalize(rng.normal(size=(k, 4)))]
        )
        a = rng.normal(size=(k, 8, 8)) * 0.05
        covariance = a @ np.swapaxes(a, -1, -2) + 1e-3 * np.eye(8)
        # Time independent of the pose within a component, spread over the component's bin:
        # the product's input marginal stays where the component is, so that the compiled path
        # serves every step (a random coupling moves it, at random frames, beyond the kernel's
        # NEAR bound into the reference path, and the timings would mix the two).
        covariance[:, 0, 1:] = covariance[:, 1:, 0] = 0.0
        covariance[:, 0, 0] = 0.5
        means.append(mean)
        covariances.append(covariance)
    return TPGMM(np.full(k, 1.0 / k), means, covariances)


def random_poses(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    return rng.normal(0.0, 0.3, (n, 1, 3)), Q.normalize(rng.normal(size=(n, 1, 4)))


def online_step_time(model: TPGMM, rng: np.random.Generator, repeat: int) -> float:
    online = OnlineTPGMR(model)
    builder = PoseFrameBuilder(1)
    p, e = random_poses(rng, model.n_frames)
    A, b = builder.build(p, e)
    W = np.swapaxes(A, -1, -2)
    online.fix_frames(W[-1:], b[-1:])
    moving_W, moving_b = W[:-1], b[:-1]
    return median_time(lambda: online.step_moving(moving_W, moving_b, np.array([3.2])), repeat)


def skill_scaling(repeat: int) -> tuple[list[dict], list[dict], list[dict]]:
    rng = np.random.default_rng(0)
    by_k = [{"K": k, "us": 1e6 * online_step_time(random_model(rng, k, 2), rng, repeat)} for k in COMPONENTS]
    by_p = [{"P": p, "us": 1e6 * online_step_time(random_model(rng, 10, p), rng, repeat)} for p in FRAME_COUNTS]
    model = random_model(rng, 10, 2)
    by_t = []
    for n in STEPS:
        frames = [pose_task_parameters(*random_poses(rng, n), name=f"frame {j}") for j in range(2)]
        t = np.linspace(0.0, 8.0, n)[:, None]
        by_t.append({"T": n, "ms": 1e3 * median_time(lambda: model.regress(frames, t), 7)})
    return by_k, by_p, by_t


# ------------------------------------------------------------------ 4. the floor
class Floor:
    """The least a tick of the benchmark problem must do (see the module docstring): the
    hands' errors as Pinocchio's log6 of the target against the placement, H = J^T J +
    posture weight, c = -J^T e / dt, DAQP with the configuration limit's joint bounds."""

    def __init__(self, robot):
        self.model = robot.pin_model  # its definition frames are OP_FRAMEs
        self.data = self.model.createData()
        self.frames = [self.model.getFrameId(f) for f in FRAMES[:2]]
        self.q = robot.joint_map.to_pinocchio_q(start_configuration(robot))  # the benchmark's start
        pin.framesForwardKinematics(self.model, self.data, self.q)
        self.start = [self.data.oMf[f].copy() for f in self.frames]
        self.nv = self.model.nv
        self.posture = 1e-6 * np.eye(self.nv)
        self.lower_q = self.model.lowerPositionLimit
        self.upper_q = self.model.upperPositionLimit
        self.sense = np.zeros(self.nv, dtype=np.int32)
        self.no_rows = np.zeros((0, self.nv))
        self.floating = robot.floating
        self.set_targets(0.0)

    def set_targets(self, t: float) -> None:
        """The hands' targets at ``t`` s (outside the timed tick, as for ours and mink)."""
        self.targets = [pin.SE3(s.rotation, s.translation + circle(t, i)) for i, s in enumerate(self.start)]

    def tick(self) -> None:
        """One tick, each stage timed (``self.stages``: name -> list of s)."""
        clock = time.perf_counter
        model, data = self.model, self.data
        t0 = clock()
        pin.computeJointJacobians(model, data, self.q)
        pin.updateFramePlacements(model, data)
        t1 = clock()
        errors, jacobians = [], []
        for frame, target in zip(self.frames, self.targets):
            errors.append(pin.log6(data.oMf[frame].actInv(target)).vector)  # local frame
            jacobians.append(pin.getFrameJacobian(model, data, frame, pin.LOCAL))
        t2 = clock()
        H = self.posture.copy()
        c = np.zeros(self.nv)
        for error, J in zip(errors, jacobians):
            H += J.T @ J
            c -= J.T @ error / DT
        t3 = clock()
        lower = np.full(self.nv, -1e20)
        upper = np.full(self.nv, 1e20)
        base = 6 if self.floating else 0
        lower[base:] = (self.lower_q[-(self.nv - base) :] - self.q[-(self.nv - base) :]) / DT
        upper[base:] = (self.upper_q[-(self.nv - base) :] - self.q[-(self.nv - base) :]) / DT
        t4 = clock()
        x, *_ = daqp.solve(H, c, self.no_rows, upper, lower, self.sense)
        t5 = clock()
        self.q = pin.integrate(model, self.q, x * DT)
        t6 = clock()
        for name, value in zip(STAGES, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4, t6 - t5)):
            self.stages[name].append(value)


STAGES = ("kinematics", "errors and frame Jacobians", "H and c", "bounds", "DAQP", "integration")


def floor(robot, ticks: int) -> dict:
    """Medians (µs) of the floor's stages and of mink's and our tick, interleaved in one run:
    the floor is the sum of its stages' medians (the Python between them not counted)."""
    floor_tick = Floor(robot)
    floor_tick.stages = {name: [] for name in STAGES}
    configuration = mink.Configuration(robot.mj_model)
    tasks = [mink.FrameTask(f, "site", position_cost=1.0, orientation_cost=1.0) for f in FRAMES[:2]]
    tasks.append(mink.PostureTask(robot.mj_model, cost=1e-3))
    for task in tasks:
        task.set_target_from_configuration(configuration)
    limits = [mink.ConfigurationLimit(robot.mj_model)]
    mink_start = [task.transform_target_to_world.wxyz_xyz.copy() for task in tasks[:2]]
    hands = [FramePoseTask(f, weight=1.0) for f in FRAMES[:2]]
    posture = PostureTask(weight=1e-6)
    controller = Controller(robot, hands + [posture], [ConfigurationLimit()], dt=DT)
    state = {"q": start_configuration(robot)}
    controller.model.update(state["q"])
    for task in hands + [posture]:
        task.set_target_from_configuration(controller.model)
    ours_start = [task.target.copy() for task in hands]

    def tick_mink():
        velocity = mink.solve_ik(configuration, tasks, DT, "daqp", limits=limits)
        configuration.integrate_inplace(velocity, DT)

    def tick_ours():
        result = controller.solve(state["q"])
        state["q"] = controller.integrate(state["q"], result.velocity)

    ticks_of = {"floor": floor_tick.tick, "mink": tick_mink, "ours": tick_ours}
    times = {name: [] for name in ticks_of}
    rng = np.random.default_rng(1)
    for k in range(200 + ticks):
        if k == 200:
            floor_tick.stages = {name: [] for name in STAGES}
        floor_tick.set_targets(k * DT)
        for i, (task, start) in enumerate(zip(tasks, mink_start)):
            pose = start.copy()
            pose[4:] += circle(k * DT, i)
            task.set_target(mink.SE3(pose))
        for i, (task, start) in enumerate(zip(hands, ours_start)):
            pose = start.copy()
            pose[4:] += circle(k * DT, i)
            task.set_target_pose(pose)
        for index in rng.permutation(3):
            name = list(ticks_of)[index]
            begin = time.perf_counter()
            ticks_of[name]()
            if k >= 200:
                times[name].append(time.perf_counter() - begin)
    out = {name: 1e6 * float(np.median(v)) for name, v in times.items()}
    out["stages"] = {name: 1e6 * float(np.median(v)) for name, v in floor_tick.stages.items()}
    out["floor"] = sum(out["stages"].values())
    return out


def plot(path: str, ik: list[dict], by_k: list[dict], by_p: list[dict], by_t: list[dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 4, figsize=(15, 3.4))
    n = [r["tasks"] for r in ik]
    axes[0].plot(n, [r["ours"] for r in ik], "o-", label="ours")
    axes[0].plot(n, [r["mink"] for r in ik], "s--", label="mink")
    axes[0].set(xlabel="pose tasks", ylabel="median tick (µs)", title="IK tick, Talos fixed base")
    axes[0].legend()
    axes[1].plot([r["K"] for r in by_k], [r["us"] for r in by_k], "o-")
    axes[1].set(xlabel="components K (P = 2)", ylabel="µs", title="one arm's online step")
    axes[2].plot([r["P"] for r in by_p], [r["us"] for r in by_p], "o-")
    axes[2].set_xticks(FRAME_COUNTS)
    axes[0].set_xticks(TASK_COUNTS)
    axes[2].set(xlabel="frames P (K = 10)", ylabel="µs", title="one arm's online step")
    axes[3].plot([r["T"] for r in by_t], [r["ms"] for r in by_t], "o-")
    axes[3].set(xlabel="steps T (moving frames)", ylabel="ms", title="product + GMR, d = 8, K = 10")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.set_ylim(bottom=0)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=1000)
    parser.add_argument("--plot", default=None, help="write the curves to this PNG")
    args = parser.parse_args()
    fixed = load_robot("talos", base="fixed")
    ik = ik_scaling(fixed, args.ticks)
    print("IK tick against pose tasks (Talos fixed base), medians (µs):")
    for r in ik:
        print(f"  {r['tasks']} tasks: ours {r['ours']:7.1f}  mink {r['mink']:7.1f}  ratio {r['ratio']:.3f}")
    slope_ours = np.polyfit([r["tasks"] for r in ik], [r["ours"] for r in ik], 1)[0]
    slope_mink = np.polyfit([r["tasks"] for r in ik], [r["mink"] for r in ik], 1)[0]
    print(f"  per added pose task: ours {slope_ours:.1f} µs, mink {slope_mink:.1f} µs")
    by_k, by_p, by_t = skill_scaling(3000)
    print("one arm's online step (d = 8), medians (µs):")
    print("  " + "  ".join(f"K={r['K']}: {r['us']:.1f}" for r in by_k) + "   (P = 2)")
    print("  " + "  ".join(f"P={r['P']}: {r['us']:.1f}" for r in by_p) + "   (K = 10)")
    print("product + GMR over moving frames (d = 8, K = 10, P = 2), medians (ms):")
    print("  " + "  ".join(f"T={r['T']}: {r['ms']:.2f}" for r in by_t))
    for base in ("fixed", "floating"):
        robot = fixed if base == "fixed" else load_robot("talos", base="floating")
        f = floor(robot, args.ticks)
        print(
            f"floor of a tick, {base} base (floor, mink, ours interleaved): floor {f['floor']:.1f} µs, "
            f"mink {f['mink']:.1f} µs, ours {f['ours']:.1f} µs; floor / mink {f['floor'] / f['mink']:.3f}, "
            f"ours / floor {f['ours'] / f['floor']:.2f}, ours / mink {f['ours'] / f['mink']:.3f}"
        )
        print("  floor stages (µs): " + ", ".join(f"{name} {value:.1f}" for name, value in f["stages"].items()))
        library = f["stages"]["kinematics"] + f["stages"]["DAQP"]
        print(
            f"  the libraries' share (Pinocchio's kinematics + DAQP): {library:.1f} µs, / mink "
            f"{library / f['mink']:.3f}; ours / it {f['ours'] / library:.2f}"
        )
    if args.plot:
        plot(args.plot, ik, by_k, by_p, by_t)
        print(f"wrote {args.plot}")


if __name__ == "__main__":
    main()
