"""The sweeping tick without physics (issue 17's aim: at most 0.3 ms), stage by stage.

Talos, fixed base, the sweeping skill of chapter 4 (two demonstrations, K = 10, the other
hand and the area as frames) reproduced in MuJoCo with the control loop's timing on. A
tick's time without physics is the loop's total minus its physics stage. Reported medians
over the reproduction's ticks after the settling delay:

- the loop's stages: kinematics, targets, models (the skill's update and its commands into
  the tasks: targets, weights from covariances, feed-forwards), qp (the controller's solve),
  command;
- inside models, the skill's own split: frames, product + GMR, spring–dampers, and the
  rest (the commands applied to the tasks, the hand poses read);
- inside qp, the controller's split (``SolveResult.timings``).

Run: ``MUJOCO_GL=egl OPENBLAS_NUM_THREADS=1 python benchmarks/bench_sweeping_tick.py
[--duration S] [--model model_P2.npz]`` (without ``--model``: two demonstrations are made
and learned first, about 15 s).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from tpgmm_wbc.learning.storage import load_model
from tpgmm_wbc.runtime.loop import ControlLoop
from tpgmm_wbc.scenarios import sweeping
from tpgmm_wbc.scenarios.sweeping import reproduction as rp
from tpgmm_wbc.scenarios.sweeping.scene import HAND_FRAMES, NOMINAL_AREA, build_scene, place
from tpgmm_wbc.skills.bimanual.skill import BimanualSkill

AIM_MS = 0.3  # issue 17: the sweeping tick without physics


def learned_model(path: str | None):
    if path is None:
        folder = Path(tempfile.mkdtemp()) / "sweeping"
        sweeping.run(folder, "reproduce", duration=0.1, n_demonstrations=2, progress=False, bic=False)
        path = folder / "model_P2.npz"
    loaded = load_model(path)
    return loaded[0] if isinstance(loaded, tuple) else loaded


def timed_run(model, duration: float):
    """A reproduction of ``duration`` s with per-tick timings; returns (loop rows, skill rows,
    solve rows), one row per tick after the settling delay."""
    scene = build_scene()
    sim, stack = scene.simulator(), scene.stack()
    q0 = rp.initial_posture(scene, model, NOMINAL_AREA, stack)
    place(sim, NOMINAL_AREA, q0)
    skill = BimanualSkill(
        model,
        NOMINAL_AREA.position,
        NOMINAL_AREA.quaternion,
        compliance=rp.compliance_of("tracking"),
        tasks=rp.HAND_TASKS,
        frames=HAND_FRAMES,
        delay=rp.SETTLE,
    )
    for name in skill.task_names:
        stack.task(name).gain = rp.TRACKING_GAIN
    loop = ControlLoop(stack, sim, skills=[skill], timing=True)
    loop.start()
    loops, skills, solves = [], [], []
    for _ in range(int(round((rp.SETTLE + duration) / stack.dt))):
        report = loop.tick()
        if loop.time < rp.SETTLE or report.timing is None or report.timing.solve is None:
            continue
        t = report.timing
        loops.append([t.kinematics, t.targets, t.models, t.qp, t.command, t.physics, t.total])
        st = skill.timing
        skills.append([st.frames, st.tpgmm, st.dynamics])
        solves.append(dict(t.solve))
    return np.array(loops), np.array(skills), solves


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=4.0, help="s of reproduction timed (default 4)")
    parser.add_argument("--model", default=None, help="a learned sweeping model (model_P2.npz)")
    args = parser.parse_args()
    model = learned_model(args.model)
    timed_run(model, 0.2)  # warm-up: compiled kernels, caches
    loops, skills, solves = timed_run(model, args.duration)
    median = np.median(loops, axis=0) * 1e3
    without_physics = np.median(loops[:, -1] - loops[:, -2]) * 1e3
    print(f"sweeping tick, Talos fixed base, {len(loops)} ticks: medians (ms)")
    print(f"  without physics (total - physics) {without_physics:8.3f}   aim <= {AIM_MS}")
    for name, value in zip(("kinematics", "targets", "models", "qp", "command", "physics", "total"), median):
        print(f"  {name:32s} {value:8.3f}")
    skill_median = np.median(skills, axis=0) * 1e3
    rest = np.median(loops[:, 2] - skills.sum(axis=1)) * 1e3
    print("  models, of which:")
    for name, value in zip(("frames", "product + GMR", "spring-dampers"), skill_median):
        print(f"    {name:30s} {value:8.3f}")
    print(f"    {'commands into tasks, rest':30s} {rest:8.3f}")
    print("  qp, of which:")
    for key in sorted(solves[0]):
        print(f"    {key:30s} {np.median([s.get(key, 0.0) for s in solves]) * 1e3:8.3f}")


if __name__ == "__main__":
    main()
