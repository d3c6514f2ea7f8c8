"""Speed of the probabilistic core on the bimanual case of the thesis (ch. 4).

D = 15 (time + two poses of 3 + 4), P = 2 frames (the other hand, per step; the object,
per demonstration), K = 10, 4 demonstrations x 800 steps. Reports medians from one run:

- one EM iteration (E-step + M-step over the 3200 datapoints);
- product + GMR over 800 steps, with frames fixed for the reproduction (one product) and
  with frames that move every step (800 products): the compiled kernel
  (``learning/product_kernel.py``) on one and two threads against the numpy path, measured
  alternately;
- one online step: both frames from measured poses, their product for all K, GMR at one
  time input.

First, the skill numbers of issue 17: ``BimanualSkill.attractors`` (both arms), one arm's
online step, product + GMR over 800 moving frames, and EM's fixed cost against its cost per
iteration. The first two are timed for the compiled tick and its numpy reference
(``compiled=False``), alternately in one loop, with their ratio.

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_core.py`` (``--quick``: only the first
two rows, in seconds; ``--product``: only product + GMR over 800 moving frames, 200 calls of
the kernel on one thread and 200 on two, alternating, with 20 of the numpy path, about 40 s).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from tpgmm_wbc.compiled import free_cores
from tpgmm_wbc.geometry import quaternion as Q
from tpgmm_wbc.learning import product_kernel
from tpgmm_wbc.learning.em import EMData, check_regulariser, expectation, fit_em
from tpgmm_wbc.learning.initialization import time_bins
from tpgmm_wbc.learning.online import OnlineTPGMR
from tpgmm_wbc.learning.pose_frames import PoseFrameBuilder, pose_task_parameters
from tpgmm_wbc.learning.task_parameters import TaskParameters
from tpgmm_wbc.learning.tpgmm import TPGMM, local_data
from tpgmm_wbc.skills.bimanual.skill import BimanualSkill, arm_model, without_pose_coupling

K, N_DEMOS, N_STEPS = 10, 4, 800


def synthetic_bimanual(rng: np.random.Generator):
    """Smooth two-hand poses around a moving object, with the two frames per step."""
    demos = []
    for _ in range(N_DEMOS):
        t = np.linspace(0.0, 8.0, N_STEPS)
        phase = rng.uniform(0, 0.5)
        left = np.column_stack([0.4 + 0.1 * np.sin(t + phase), 0.2 + 0.05 * np.cos(2 * t), 0.9 + 0.02 * t])
        right = left + np.column_stack([0.0 * t, -0.4 + 0.05 * np.sin(t), -0.2 + 0.0 * t])
        rot_l = Q.exp(np.column_stack([0.2 * np.sin(t), 0.1 * np.cos(t), 0.3 + 0.0 * t]))
        rot_r = Q.exp(np.column_stack([0.1 * np.cos(t), 0.2 * np.sin(t + phase), -0.3 + 0.0 * t]))
        data = np.column_stack([t, left, rot_l, right, rot_r])
        obj_p = np.tile(rng.normal([0.5, 0.0, 0.0], 0.05, 3), (N_STEPS, 2, 1))
        obj_q = np.tile(Q.exp(np.array([0.0, 0.0, rng.uniform(-0.3, 0.3)])), (N_STEPS, 2, 1))
        other_p = np.stack([right, left], axis=1)
        other_q = np.stack([rot_r, rot_l], axis=1)
        frames = [
            pose_task_parameters(other_p, other_q, name="other hand"),
            pose_task_parameters(obj_p, obj_q, name="object"),
        ]
        demos.append((data, frames))
    return demos


def median_time(fn, repeat: int) -> float:
    fn()  # warm-up
    samples = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - start)
    return float(np.median(samples))


def alternating_medians(fns, repeat: int) -> list[float]:
    """Medians of ``fns`` called in turn ``repeat`` times (one warm-up each): the same load
    and cache state for all."""
    for fn in fns:
        fn()
    samples = [[] for _ in fns]
    for _ in range(repeat):
        for fn, out in zip(fns, samples):
            start = time.perf_counter()
            fn()
            out.append(time.perf_counter() - start)
    return [float(np.median(s)) for s in samples]


def with_threads(threads: int, fn, *args):
    """``fn(*args)`` with the compiled product kernel on ``threads`` threads."""
    previous = product_kernel.THREADS
    product_kernel.THREADS = threads
    try:
        return fn(*args)
    finally:
        product_kernel.THREADS = previous


POSES_P = np.array([[0.5, -0.2, 1.0], [0.5, 0.2, 1.0]])
OBJECT_P, OBJECT_Q = np.array([[0.5, 0.0, 0.0]] * 2), np.array([[1.0, 0.0, 0.0, 0.0]] * 2)


def skill_tick_rows(model: TPGMM, poses_q: np.ndarray, repeat: int = 5000) -> list[tuple]:
    """``(name, reference s, compiled s)`` of ``BimanualSkill.attractors`` (both arms) and one
    arm's online step (frame from a measured pose, product + GMR, the object frame fixed)."""
    t_now = np.array([3.2])
    attractors, steps = [], []
    for compiled in (False, True):
        skill = BimanualSkill(model, OBJECT_P[0], OBJECT_Q[0], compiled=compiled)
        attractors.append(lambda skill=skill: skill.attractors(3.2, POSES_P[1], poses_q[1], POSES_P[0], poses_q[0]))
        # One arm's online step: its 8-D marginal, the object frame fixed, the other hand's
        # frame from a measured pose (the skill's per-tick product + GMR, OnlineTPGMR.step_moving).
        arm = OnlineTPGMR(without_pose_coupling(arm_model(model, "left")), compiled=compiled)
        arm_builder = PoseFrameBuilder(n_blocks=1, compiled=compiled)
        A_obj, b_obj = arm_builder.build(OBJECT_P[:1, None], OBJECT_Q[:1, None])
        arm.fix_frames(np.swapaxes(A_obj, -1, -2), b_obj)

        def arm_step(arm=arm, arm_builder=arm_builder):
            A, b = arm_builder.build(POSES_P[:1, None], poses_q[:1, None])  # the right hand
            return arm.step_moving(np.swapaxes(A, -1, -2), b, t_now)

        steps.append(arm_step)
    return [
        ("BimanualSkill.attractors (both arms)", *alternating_medians(attractors, repeat)),
        ("one arm's online step (frame + product + GMR)", *alternating_medians(steps, repeat)),
    ]


def print_skill_ticks(rows: list[tuple]) -> None:
    print(f"{'case':55s} {'reference':>12s} {'compiled':>12s} {'ratio':>6s} {'target':>9s}")
    for (name, reference, compiled), target in zip(rows, (60.0, 30.0)):
        print(
            f"{name:55s} {reference * 1e6:9.1f} us {compiled * 1e6:9.1f} us "
            f"{compiled / reference:6.3f} {target:6.0f} us"
        )


def moving_product_times(model: TPGMM, demos: list, calls: int = 200, every: int = 10) -> tuple[list, ...]:
    """Product + GMR over 800 moving frames: ``calls`` compiled calls on one thread and as
    many on two, alternately, with a numpy-path call after every ``every`` of them (the same
    load for all; a numpy call's large temporaries after every kernel call would measure a
    kernel with cold caches). Returns the three lists of seconds."""
    _, frames = demos[0]
    t = demos[0][0][:, :1]
    one, two, reference = [], [], []
    for threads in (1, 2):
        with_threads(threads, model.regress, frames, t)  # compiles or loads the kernels
    for i in range(calls):
        for threads, samples in ((1, one), (2, two)):
            start = time.perf_counter()
            with_threads(threads, model.regress, frames, t)
            samples.append(time.perf_counter() - start)
        if i % every == 0:
            start = time.perf_counter()
            model.regress_reference(frames, t)
            reference.append(time.perf_counter() - start)
    return one, two, reference


def print_moving_product(model: TPGMM, demos: list) -> None:
    """:func:`moving_product_times`' medians and minima."""
    one, two, reference = moving_product_times(model, demos)
    slow = np.median(reference)
    print("product + GMR, 800 moving frames (TPGMM.regress):")
    for name, samples in (("one thread", one), ("two threads", two)):
        fast = np.median(samples)
        low = min(samples) * 1e3
        print(
            f"  {name}: median {fast * 1e3:.3f} ms, min {low:.3f} ms ({len(samples)} calls), {fast / slow:.3f} of numpy"
        )
    print(f"  numpy path: median {slow * 1e3:.1f} ms ({len(reference)} calls)")
    print(f"  the default (product_kernel.THREADS = None) takes {free_cores()} thread(s) now (free cores)")


def fitted_model() -> tuple[np.random.Generator, list, list, TPGMM]:
    rng = np.random.default_rng(0)
    demos = synthetic_bimanual(rng)
    per_demo = [local_data(d, f) for d, f in demos]
    data = [np.concatenate([x[j] for x in per_demo]) for j in range(2)]
    # A fixed 100 M-steps (what the default max_iter ran before EM warned on it): the timings
    # need this model, not a converged one.
    return rng, demos, data, TPGMM.fit(data, K, reg=1e-5, n_iter=100)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="only the two per-tick rows of the skill")
    parser.add_argument("--product", action="store_true", help="only product + GMR over 800 moving frames")
    args = parser.parse_args()
    quick = args.quick
    rng, demos, data, model = fitted_model()
    if args.product:
        print_moving_product(model, demos)
        return
    poses_q = Q.normalize(rng.normal(size=(2, 4)))  # the measured orientations
    ticks = skill_tick_rows(model, poses_q)
    if quick:
        print("skill per-tick numbers (issue 17), medians, reference and compiled alternating:")
        print_skill_ticks(ticks)
        return

    # One EM iteration = E-step + M-step, as fit_em runs it.
    centred = [x - x.mean(0) for x in data]
    prepared = EMData(centred)  # as fit_em prepares the data, once per fit
    regs = [check_regulariser(1e-5, 15)] * 2
    start = fit_em(prepared, time_bins(centred, K, regs), regs, n_iter=3).parameters

    def em_iteration():
        resp, _, _ = expectation(prepared, start, regs)
        prepared.moments(resp, regs)

    em = median_time(em_iteration, 30)

    _, frames = demos[0]
    t = demos[0][0][:, :1]
    static = [
        pose_task_parameters(
            f.b[0, [1, 2, 3, 8, 9, 10]].reshape(2, 3), Q.normalize(np.stack([f.A[0, 4:8, 4], f.A[0, 11:15, 11]]))
        )
        for f in frames
    ]
    fixed = median_time(lambda: model.regress(static, t), 30)
    # Over moving frames: the compiled kernel on one and two threads alternately, the numpy
    # path every tenth call (moving_product_times); and with the object frame moving too, since
    # the kernel enters a fixed frame once per call.
    drift = np.zeros_like(frames[1].b)
    drift[:, [1, 2, 3, 8, 9, 10]] = 0.01 * t
    both = [frames[0], TaskParameters(frames[1].A, frames[1].b + drift, frames[1].A_pinv)]
    (moving_both,) = alternating_medians([lambda: with_threads(1, model.regress, both, t)], 15)
    moving, moving_two, moving_ref = (float(np.median(s)) for s in moving_product_times(model, demos))

    poses_p, obj_p, obj_q = POSES_P, OBJECT_P, OBJECT_Q
    t_now = np.array([[3.2]])

    def online_step():
        other = pose_task_parameters(poses_p, poses_q, name="other hand")
        obj = pose_task_parameters(obj_p, obj_q, name="object")
        return model.regress([other, obj], t_now)

    online = median_time(online_step, 2000)

    regressor = OnlineTPGMR(model)

    builder = PoseFrameBuilder(n_blocks=2)
    frame_p, frame_q = np.stack([poses_p, obj_p]), np.stack([poses_q, obj_q])

    def online_tick():
        A, b = builder.build(frame_p, frame_q)
        return regressor.step(np.swapaxes(A, -1, -2), b, t_now[0])  # A^+ = A^T for poses

    tick = median_time(online_tick, 5000)
    frames_only = median_time(lambda: builder.build(frame_p, frame_q), 5000)
    A, bb = builder.build(frame_p, frame_q)
    W = np.swapaxes(A, -1, -2)
    step_only = median_time(lambda: regressor.step(W, bb, t_now[0]), 5000)

    arms = ticks[0][2]  # the compiled attractors

    # EM's cost as a function of the number of iterations: the fixed cost of a fit (checks,
    # centring, features, initialisation, the first E-step) is the intercept of a line fitted
    # to the medians of fits of n = 1, 5, 10, 20 iterations; the per-iteration cost its slope.
    counts = np.array([1, 5, 10, 20])
    fits = np.array([median_time(lambda n=n: TPGMM.fit(data, K, reg=1e-5, n_iter=int(n)), 7) for n in counts])
    per_iteration, fixed_cost = np.polyfit(counts, fits, 1)

    print("skill numbers (issue 17), medians; per-tick rows: reference and compiled alternating:")
    print_skill_ticks(ticks)
    skill_rows = [
        ("product + GMR, 800 steps, frames moving every step, 1 thread", moving * 1e3, "ms", 5.0),
        ("product + GMR, 800 steps, frames moving every step, 2 threads", moving_two * 1e3, "ms", 5.0),
        ("EM fixed cost of a fit (intercept)", fixed_cost * 1e3, "ms", 2 * per_iteration * 1e3),
        ("EM cost per iteration (slope)", per_iteration * 1e3, "ms", None),
    ]
    print(f"{'case':64s} {'median':>12s} {'target':>10s}")
    for name, value, unit, target in skill_rows:
        target_text = f"{target:7.2f} {unit}" if target is not None else "-"
        print(f"{name:64s} {value:9.3f} {unit} {target_text:>10s}")
    print(f"EM fixed cost / per-iteration cost: {fixed_cost / per_iteration:.2f} iterations (target <= 2)")
    print()

    rows = [
        ("EM iteration (N=3200, D=15, P=2, K=10)", em * 1e3, "ms", 3.0, 32.0),
        ("product + GMR, 800 steps, fixed frames", fixed * 1e3, "ms", 1.0, 9.0),
        ("product + GMR, 800 steps, frames moving every step, 1 thread", moving * 1e3, "ms", 1.0, 9.0),
        ("  the same, numpy path (regress_reference)", moving_ref * 1e3, "ms", None, None),
        ("  the same, compiled on 2 threads", moving_two * 1e3, "ms", None, None),
        ("  the same, the object frame moving too, 1 thread", moving_both * 1e3, "ms", None, None),
        ("online step, TPGMM.regress (general path)", online * 1e6, "us", 50.0, None),
        ("online step, OnlineTPGMR (frames + product + GMR)", tick * 1e6, "us", 50.0, None),
        ("  of which: both frames from poses", frames_only * 1e6, "us", None, None),
        ("  of which: product + GMR", step_only * 1e6, "us", None, None),
        ("BimanualSkill.attractors (arm marginals, one batch)", arms * 1e6, "us", 50.0, None),
    ]
    print(f"{'case':64s} {'median':>10s} {'target':>8s} {'reference':>10s}")
    for name, value, unit, target, ref in rows:
        ref_text = f"{ref:.0f} {unit}" if ref is not None else "-"
        target_text = f"{target:6.0f} {unit}" if target is not None else "-"
        print(f"{name:64s} {value:8.3f} {unit} {target_text:>9s} {ref_text:>10s}")
    print(f"ratio BimanualSkill.attractors (two arm marginals) / joint 15-D OnlineTPGMR tick: {arms / tick:.2f}")
    print("reference: the figures quoted in issue 2 for a widely used implementation on this machine class")
    ratios = f"{moving / moving_ref:.3f} (2 threads: {moving_two / moving_ref:.3f})"
    print(f"ratio compiled / numpy path over 800 moving frames: {ratios}")


if __name__ == "__main__":
    main()
