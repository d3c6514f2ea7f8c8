"""Task priorities learned from demonstrations (thesis ch. 6, §6.3): G1 reaches with both
hands for targets that move apart until both cannot be reached, and the learned priority
decides which hand does; the models learned on G1 then drive Talos.

``run(out_dir, experiment="all")`` (``docs/priorities.md``):

1. ``demonstrate``: on a kinematic G1 (fixed base), the stack ``tasks/g1_priorities.yaml``
   with one candidate made dominant by hand (covariance 1e-6 against 1: the strict hierarchy),
   once left first and once right first, both hands tracking references moving apart
   outwards and up from the hands' home over :data:`DEMO_RAMP` s, then held for
   :data:`DEMO_HOLD` s; recorded: the hands' Jacobians and tracking
   errors (:class:`tpgmm_wbc.skills.priorities.PriorityData`) at 50 Hz;
2. learning: one model per demonstration, each with both candidates (projection (6.9),
   K = 1), saved as model files;
3. ``reproduce``: each model on G1 in MuJoCo physics, from the stack file with its priorities
   skill, for fixed target pairs (reachable together, and not), on a fixed base and standing
   on its feet (``tasks/g1_priorities_floating.yaml``);
4. ``transfer``: the same models and stack on Talos (no new demonstration), targets placed
   the same way relative to its hands;
5. ``switch`` (beyond the thesis): a teacher switching from left first to right first, a
   K > 1 model over time, reproduced on the unreachable pair;
6. ``ablation`` (on demand, not part of ``all``): the thesis's reading against the shipped
   stacks' two additions, saturation in the null space (teacher and reproduction) and the
   per-task covariance blocks, on every case of 3 and 4 (:data:`ABLATION`).

Targets are placed relative to each robot's hands at home: a lateral offset of
:data:`REACHABLE` m outwards (both reachable) or :data:`UNREACHABLE` m (not both).
"""

from __future__ import annotations

import time as clock
from pathlib import Path

import numpy as np

from ..control.stack import read_stack
from ..errors import InputError
from ..runtime.loop import ControlLoop, KinematicPlant
from ..runtime.stack_file import load_stack
from ..simulation import Simulator
from ..skills.priorities import PriorityData, PriorityModel, PrioritySkill, learn
from .outputs import RunOutputs, json_value
from .plotting import pyplot, save
from .progress import Progress
from .run_files import QUATERNION, SAMPLES, TIME, key, write_runs

#: The experiments of ``all``; ``ablation`` runs only when named.
ALL = ("demonstrate", "reproduce", "transfer", "switch")
EXPERIMENTS = (*ALL, "ablation")
STACK = "g1_priorities"
#: The floating-base stack: the same candidates, both feet and the horizontal CoM as hard
#: constraints (the candidates are built in their null space).
FLOATING_STACK = "g1_priorities_floating"
FEET = ("left_foot", "right_foot")
HANDS = {"left": "left_tool", "right": "right_tool"}
TASKS = ("left_hand", "right_hand")  # the order of the demonstrations' data
CANDIDATES = ("left_first", "right_first")
ORDERS = ((0, 1), (1, 0))
DOMINANT, OTHER = 1e-6, 1.0  # the teacher's hand-set covariances (m^2): a strict hierarchy
DEMO_RAMP, DEMO_HOLD = 10.0, 1.0  # s: the references move out, then stay at their end
RECORD_EVERY = 10  # ticks (2 ms): 50 Hz
#: Lateral offsets (m) of each hand's target outwards from its home position: reachable by
#: both, and too far for both at once (each hand alone reaches it; the shared waist can serve
#: one of them). G1's waist pitch and roll stop at 0.52 rad: further out the hand that has
#: priority itself runs into them (docs/priorities.md).
REACHABLE, UNREACHABLE = 0.30, 0.40
FORWARD, UP = 0.0, 0.35  # m, the targets also this far forward and up from home
DEMO_END = 0.46  # m, the references' lateral offset at the end of a demonstration
#: The switch (beyond the thesis): one demonstration, left first then right first, learned
#: with time as input (SWITCH_K components) and reproduced on the unreachable pair.
SWITCH_DURATION, SWITCH_TIME, SWITCH_RAMP = 16.0, 8.0, 3.0  # s
SWITCH_SWING_HZ = 0.25  # the references' in-and-out motion after the ramp
SWITCH_K = 6
FIRST_REACH = 2.5  # s: the switch run's hands have reached from home (its speeds count after)
#: s of each reproduction, and s after which its errors are measured (the hands have
#: converged; a standing robot's legs follow at 0.75 Hz, simulation.controller)
RUN_DURATION, SETTLED = 8.0, 5.0
#: s over which a standing robot's hand targets move from home to the fixed points (a jump
#: makes its feet slip a few mm, which the feet's hard tasks then ask back, and it stalls)
APPROACH = 1.5


#: The waist joints' name prefix on each robot (Fig. 6.7).
WAIST_JOINTS = {"g1": "waist_", "talos": "torso_"}

RUN_KEYS = {
    "time": {**TIME, "description": "time since the loop's start, s"},
    **{
        f"{side}_{what}": key((SAMPLES, *shape), unit, "world", f"measured {side} hand {what}")
        for side in ("left", "right")
        for what, shape, unit in (("position", (3,), "m"), ("error", (), "m"))
    },
    "joint_speed": key((SAMPLES,), "rad/s", "joints", "largest measured joint speed"),
    # the robot's state, for a replay (tpgmm-wbc view, docs/viewer.md)
    "q": key((SAMPLES, "n"), "rad", "", "measured joint positions (the robot's joint order)"),
    "base_position": key((SAMPLES, 3), "m", "world", "the base's position (fixed: where it is mounted)"),
    "base_orientation": key((SAMPLES, 4), QUATERNION, "world", "the base's orientation"),
    "base_height": key((SAMPLES,), "m", "world", "floating base height (0 on a fixed base)"),
    "foot_drift": key((SAMPLES,), "m", "world", "the feet's largest distance from their start"),
    "log_det": key((SAMPLES, 2), "", "candidates", "log det of each candidate's covariance (left first, right first)"),
    **{
        f"waist_{what}_{j}": key(
            (SAMPLES, "waist joints"), "rad/s", "waist joints", f"{CANDIDATES[j]}'s strict solution ({what})"
        )
        for j in range(2)
        for what in ("velocity", "std")
    },
}


def stack_content(
    robot: str = "g1",
    model: str | Path | None = None,
    base: str = "fixed",
    saturation: bool | None = None,
    covariance: str | None = None,
) -> dict:
    """``tasks/g1_priorities.yaml`` (``base="fixed"``) or ``tasks/g1_priorities_floating.yaml``
    (``"floating"``) as a mapping, for ``robot`` and with ``model`` as the priorities skill's
    model file (None: no skill, the candidates' covariances set by hand); ``saturation`` and
    ``covariance`` override the candidates' ``saturation`` and the skill's ``covariance``
    (None: the file's)."""
    if base not in ("fixed", "floating"):
        raise InputError("base", "fixed or floating", repr(base))
    content = read_stack(STACK if base == "fixed" else FLOATING_STACK)[2]  # the shipped file, as a mapping
    content["robot"] = robot
    if saturation is not None:
        for task in content["tasks"]:
            if task["type"] == "hierarchy":
                task["saturation"] = bool(saturation)
    if model is None:
        content.pop("skills")
    else:
        content["skills"][0]["model"] = str(Path(model).resolve())
        if covariance is not None:
            content["skills"][0]["covariance"] = covariance
    return content


def _targets(
    home: dict[str, np.ndarray], lateral: float, share: float = 1.0, forward: float = FORWARD, up: float = UP
) -> dict[str, np.ndarray]:
    """Each hand's target ``lateral`` m outwards, ``forward`` and ``up`` m from its home
    position; ``share`` in [0, 1] of the way there from home."""
    return {
        side: home[side] + share * np.array([forward, lateral if side == "left" else -lateral, up])
        for side in ("left", "right")
    }


def _smoothstep(s: float) -> float:
    s = min(max(s, 0.0), 1.0)
    return s * s * (3.0 - 2.0 * s)


def _home_hands(stack) -> dict[str, np.ndarray]:
    model = stack.controller.model
    model.update(stack.robot.home)
    return {side: model.frame_position(model.frame(frame)).copy() for side, frame in HANDS.items()}


def _demo_lateral(t: float) -> tuple[float, float]:
    """The demonstrations' references: (lateral offset, m; share of the way out) at ``t`` s."""
    return DEMO_END, _smoothstep(t / DEMO_RAMP)


def _switch_lateral(t: float) -> tuple[float, float]:
    """The switch demonstration's references: out to the middle of the band where both cannot
    be reached together, then moving in and out across it (the secondary's error varies, so
    the priority shows in the data's spread) for the rest of the demonstration."""
    middle, swing = 0.5 * (UNREACHABLE + DEMO_END), 0.5 * (DEMO_END - UNREACHABLE)
    if t < SWITCH_RAMP:
        return middle, _smoothstep(t / SWITCH_RAMP)
    return middle + swing * np.sin(2.0 * np.pi * SWITCH_SWING_HZ * (t - SWITCH_RAMP)), 1.0


def demonstrate(
    order: int, duration: float | None = None, priority=None, references=None, saturation: bool | None = None
) -> PriorityData:
    """A strict hierarchy on a kinematic G1 tracking references that move apart; the hands'
    stacked Jacobians and tracking errors at 50 Hz.

    Args:
        order: the dominant candidate (0: left first, 1: right first), or the first one when
            ``priority`` is given.
        duration: s (default: the ramp and the hold, :data:`DEMO_RAMP` + :data:`DEMO_HOLD`).
        priority: optional function of time (s) giving the dominant candidate's index (the
            teacher switching priorities, :func:`demonstrate_switch`).
        references: optional function of time giving ``(lateral offset m, share)`` (default
            :func:`_demo_lateral`).
        saturation: the teacher's candidates saturate at the joint limits (None: as the stack
            file says, yes; False: the thesis's strict hierarchies, which ignore them).
    """
    stack = load_stack(stack_content("g1", saturation=saturation))
    home = _home_hands(stack)
    plant = KinematicPlant(stack)
    loop = ControlLoop(stack, plant)
    loop.start()
    model = loop.model
    frames = [model.frame(HANDS[s]) for s in ("left", "right")]
    times, jacobians, rates = [], [], []
    priority = priority or (lambda t: order)
    references = references or _demo_lateral
    dominant = None
    ticks = int(round((DEMO_RAMP + DEMO_HOLD if duration is None else duration) / stack.dt))
    for k in range(ticks):
        t = k * stack.dt
        if priority(t) != dominant:  # the teacher's hand-set covariances: a strict hierarchy
            dominant = priority(t)
            for j, name in enumerate(CANDIDATES):
                stack.task(name).set_covariance((DOMINANT if j == dominant else OTHER) * np.eye(6))
        # from the hands' home (no initial jump, whose transient would dominate the data)
        targets = _targets(home, *references(t))
        for side, task in zip(("left", "right"), TASKS):
            stack.task(task).set_target(targets[side])
        if k % RECORD_EVERY == 0:
            model.update(plant.q)
            times.append(t)
            jacobians.append(np.vstack([model.frame_jacobian(f)[:3] for f in frames]))
            rates.append(
                np.concatenate([targets[side] - model.frame_position(f) for side, f in zip(("left", "right"), frames)])
            )
        loop.tick()
    return PriorityData(np.array(times), np.array(jacobians), np.array(rates), (3, 3))


def demonstrate_switch() -> PriorityData:
    """Beyond the thesis: one demonstration whose teacher has the left hand first until
    :data:`SWITCH_TIME` s and the right hand first after it."""
    return demonstrate(0, SWITCH_DURATION, priority=lambda t: 0 if t < SWITCH_TIME else 1, references=_switch_lateral)


def reproduce(
    robot: str,
    model_file: Path,
    lateral: float,
    duration: float = RUN_DURATION,
    base: str = "fixed",
    saturation: bool | None = None,
    covariance: str | None = None,
    forward: float = FORWARD,
    up: float = UP,
    live=None,
) -> dict[str, np.ndarray]:
    """The learned priorities on ``robot`` (``base`` fixed, or floating on its feet) in MuJoCo
    for fixed targets ``lateral`` m outwards (and ``forward``, ``up`` m) from the hands' home,
    for ``duration`` s (default :data:`RUN_DURATION`); a standing robot's targets move there
    from home over :data:`APPROACH` s. ``saturation`` and ``covariance`` override the stack
    file's (:func:`stack_content`). ``live``: an ``f(sim, None)`` called after every tick
    (``tpgmm-wbc run priorities --view``, :class:`tpgmm_wbc.viewer.live.LiveView`).

    Returns, at 50 Hz: ``time`` (N,) s; per hand ``*_position`` (N, 3) and ``*_error`` (N,) m;
    ``joint_speed`` (N,) the largest measured joint speed, rad/s; per candidate j
    ``waist_velocity_j`` (N, W) its strict solution ``A_j mu`` on the waist joints and
    ``waist_std_j`` (N, W) the standard deviation ``sqrt(diag(A_j Sigma_j A_j^T))`` there,
    rad/s (Fig. 6.7); ``log_det`` (N, P) of the candidates' covariances; ``base_height`` (N,)
    m and ``foot_drift`` (N,) m, the feet's largest distance from where they started (zero on
    a fixed base); and the tick ``statuses`` (counts, with ``fell``: whether the base dropped
    below half its home height) and the ``targets``."""
    stack = load_stack(stack_content(robot, model_file, base, saturation, covariance))
    sim = Simulator(stack.robot)
    sim.reset(stack.robot.home)
    home = _home_hands(stack)
    targets = _targets(home, lateral, forward=forward, up=up)
    loop = ControlLoop(stack, sim)
    loop.start()  # (sets the tasks' targets to the measured state: the fixed targets after it)
    floating = stack.robot.floating
    offset = stack.robot.joint_map.n_base_v  # velocity index of the first joint
    waist = [offset + i for i, n in enumerate(stack.robot.joint_names) if n.startswith(WAIST_JOINTS[robot])]
    feet = {f: sim.frame_pose(f).position.copy() for f in FEET} if floating else {}
    fell = False
    candidates = [stack.task(name) for name in CANDIDATES]
    rows: dict[str, list] = {k: [] for k in RUN_KEYS}
    statuses: dict[str, int] = {}
    approach_ticks = int(round(APPROACH / stack.dt)) if floating else 0
    for k in range(int(round(duration / stack.dt))):
        if k <= approach_ticks:  # (the first tick only on a fixed base)
            share = _smoothstep(k * stack.dt / APPROACH) if approach_ticks else 1.0
            goal = _targets(home, lateral, share, forward=forward, up=up)
            for side, task in zip(("left", "right"), TASKS):
                stack.task(task).set_target(goal[side])
        report = loop.tick()
        statuses[report.status.value] = statuses.get(report.status.value, 0) + 1
        if live is not None:
            live(sim, None)
        if k % RECORD_EVERY:
            continue
        rows["time"].append(loop.time)
        for side, frame in HANDS.items():
            position = sim.frame_pose(frame).position
            rows[f"{side}_position"].append(position)
            rows[f"{side}_error"].append(float(np.linalg.norm(position - targets[side])))
        q, v = sim.robot_state()
        rows["joint_speed"].append(float(np.abs(v[offset:]).max()))
        base_q = stack.robot.joint_map.n_base_q
        rows["q"].append(q[base_q:])
        rows["base_position"].append(q[:3] if floating else stack.robot.base_pose[:3])
        rows["base_orientation"].append(q[3:7] if floating else stack.robot.base_pose[3:])
        rows["base_height"].append(float(q[2]) if floating else 0.0)
        rows["foot_drift"].append(
            max((np.linalg.norm(sim.frame_pose(f).position - p) for f, p in feet.items()), default=0.0)
        )
        fell = fell or sim.is_fallen()
        rows["log_det"].append([np.linalg.slogdet(c.covariance)[1] for c in candidates])
        for j, c in enumerate(candidates):
            A = c.hierarchy[waist]
            rows[f"waist_velocity_{j}"].append(c.strict_velocity[waist])
            rows[f"waist_std_{j}"].append(np.sqrt(np.einsum("ij,jk,ik->i", A, c.covariance, A)))
    out = {k: np.array(v) for k, v in rows.items()}
    out["statuses"] = statuses
    out["targets"] = targets
    out["waist_joints"] = [stack.robot.joint_names[i - offset] for i in waist]
    out["fell"] = fell
    out["robot"], out["base"] = robot, base
    return out


def _errors(run: dict, primary: str) -> dict:
    secondary = "right" if primary == "left" else "left"
    settled = run["time"] >= SETTLED
    return {
        "primary": primary,
        "primary_error_max_m": float(run[f"{primary}_error"][settled].max()),
        "secondary_error_max_m": float(run[f"{secondary}_error"][settled].max()),
        "secondary_error_mean_m": float(run[f"{secondary}_error"][settled].mean()),
    }


def _robot_metrics(robot: str, files: dict[str, Path], base: str = "fixed", live=None) -> tuple[dict, dict]:
    metrics, runs = {}, {}
    label = robot if base == "fixed" else f"{robot}_{base}"
    for name, primary in (("left_priority", "left"), ("right_priority", "right")):
        reachable = reproduce(robot, files[name], REACHABLE, base=base, live=live)
        unreachable = reproduce(robot, files[name], UNREACHABLE, base=base, live=live)
        r, u = _errors(reachable, primary), _errors(unreachable, primary)
        metrics[name] = {
            "primary_error_max_m": max(r["primary_error_max_m"], u["primary_error_max_m"]),
            "secondary_error_reachable_max_m": r["secondary_error_max_m"],
            "secondary_error_unreachable_mean_m": u["secondary_error_mean_m"],
            "reachable": r,
            "unreachable": u,
            "statuses": {"reachable": reachable["statuses"], "unreachable": unreachable["statuses"]},
            "fell": bool(reachable["fell"] or unreachable["fell"]),
            "foot_drift_max_m": float(max(reachable["foot_drift"].max(), unreachable["foot_drift"].max())),
        }
        runs[f"{label}_{name}_reachable"] = reachable
        runs[f"{label}_{name}_unreachable"] = unreachable
    return metrics, runs


def _switch_metrics(run: dict) -> dict:
    """The switch's reproduction: the largest joint speed after the first reach, and when and
    how fast the priority passes from the left hand to the right: ``d = e_left - e_right``
    goes from its mean before the switch (negative: left first) to its mean after it; the
    switch takes from 10 % to 90 % of that way."""
    time, d = run["time"], run["left_error"] - run["right_error"]
    before = (time >= FIRST_REACH + 1.5) & (time < SWITCH_TIME - 3.0)
    after = time >= SWITCH_TIME + 4.0
    share = (d - d[before].mean()) / (d[after].mean() - d[before].mean())
    later = time >= time[before][-1]
    start = float(time[later][np.argmax(share[later] >= 0.1)])
    end = float(time[later][np.argmax(share[later] >= 0.9)])
    settled = time >= FIRST_REACH
    return {
        "joint_velocity_max_rad_s": float(run["joint_speed"][settled].max()),
        "switch_start_s": start,
        "switch_end_s": end,
        "switch_duration_s": end - start,
        "demonstrated_switch_s": SWITCH_TIME,
        "left_error_before_m": float(run["left_error"][before].mean()),
        "right_error_before_m": float(run["right_error"][before].mean()),
        "left_error_after_m": float(run["left_error"][after].mean()),
        "right_error_after_m": float(run["right_error"][after].mean()),
        "statuses": run["statuses"],
    }


def run(out_dir: str | Path = "out/priorities", experiment: str = "all", progress: bool = True, live=None) -> dict:
    """Run the scenario; returns the metrics (also ``metrics.json``). ``live``: an extra
    ``observer(sim, None)`` called after every tick of the reproduce, transfer and switch runs
    (``tpgmm-wbc run priorities --view``); None: nothing is called."""
    chosen = ALL if experiment == "all" else (experiment,)
    if any(e not in EXPERIMENTS for e in chosen):
        raise InputError("experiment", f"one of {', '.join(EXPERIMENTS)} or all", repr(experiment))
    if chosen == ("ablation",):
        stages = [f"{teacher} teacher" for teacher in ABLATION_TEACHERS]
    else:
        stages = ["demonstrations", "learning", *[e for e in chosen if e != "demonstrate"], "figures"]
    with RunOutputs(out_dir) as outputs, Progress(stages, enabled=progress) as bar:
        metrics = _ablation(outputs, bar) if chosen == ("ablation",) else _run(outputs, bar, chosen, live)
        outputs.commit(metrics, default=json_value)
    return metrics


def _run(outputs: RunOutputs, bar: Progress, chosen: tuple[str, ...], live=None) -> dict:
    wall = clock.perf_counter()
    demos = {"left_priority": demonstrate(0), "right_priority": demonstrate(1)}
    bar.next()
    files = {}
    metrics: dict = {
        "scenario": "priorities",
        "robot": "g1 (fixed and floating base); transfer: talos (fixed base)",
        "learning": {},
    }
    for name, demo in demos.items():
        model, files[name] = _learn(outputs, name, demo)
        metrics["learning"][name] = {
            "log_det": dict(zip(CANDIDATES, model.log_determinants().tolist())),
            "ranking": [CANDIDATES[j] for j in model.ranking()],
        }
    bar.next()
    runs: dict = {}
    if "reproduce" in chosen:
        metrics["g1"], g1_runs = _robot_metrics("g1", files, live=live)
        metrics["g1_floating"], floating_runs = _robot_metrics("g1", files, "floating", live)
        runs |= g1_runs | floating_runs
        bar.next()
    if "transfer" in chosen:
        metrics["talos"], talos_runs = _robot_metrics("talos", files, live=live)
        runs |= talos_runs
        bar.next()
    if "switch" in chosen:
        _, files["switch"] = _learn(outputs, "switch", demonstrate_switch(), n_components=SWITCH_K, with_time=True)
        runs["g1_switch"] = reproduce("g1", files["switch"], UNREACHABLE, SWITCH_DURATION, live=live)
        metrics["switch"] = {**_switch_metrics(runs["g1_switch"]), "K": SWITCH_K}
        bar.next()
    metrics["runs"] = write_runs(
        outputs,
        {
            name: (
                {k: np.asarray(run[k], float) for k in RUN_KEYS},
                {
                    "scenario": "priorities",
                    "experiment": name,
                    "keys": RUN_KEYS,
                    "targets": {s: v.tolist() for s, v in run["targets"].items()},
                    "waist_joints": run["waist_joints"],
                    # what a replay needs (tpgmm-wbc view, docs/viewer.md)
                    "robot": run["robot"],
                    "base": run["base"],
                    "hands": {side: {"frame": frame, "position": f"{side}_position"} for side, frame in HANDS.items()},
                },
            )
            for name, run in runs.items()
        },
    )
    metrics["figures"] = [outputs.final(p) for p in _figures(outputs.folder, demos, runs)]
    bar.next()
    metrics["wall_time_s"] = clock.perf_counter() - wall
    return metrics


#: The ablation's teachers: the thesis's strict hierarchies, or saturating ones (the shipped).
ABLATION_TEACHERS = {"thesis": False, "saturating": True}
#: Its reproductions: (saturation, covariance); the first is the thesis's reading, the last
#: the shipped stacks'.
ABLATION_VARIANTS = {
    "thesis": (False, "full"),
    "saturation": (True, "full"),
    "per_task": (False, "per_task"),
    "saturation+per_task": (True, "per_task"),
}
#: Its cases: (robot, base, lateral offset m), with the left-priority model.
ABLATION = {
    "g1_reachable": ("g1", "fixed", REACHABLE),
    "g1_unreachable": ("g1", "fixed", UNREACHABLE),
    "g1_floating_reachable": ("g1", "floating", REACHABLE),
    "g1_floating_unreachable": ("g1", "floating", UNREACHABLE),
    "talos_unreachable": ("talos", "fixed", UNREACHABLE),
}


def _ablation(outputs: RunOutputs, bar: Progress) -> dict:
    """Every teacher x reproduction x case of the ablation, left priority: per case the
    primary's and the secondary's largest error after :data:`SETTLED` s, the secondary's
    mean, the largest joint speed then (chatter shows there), whether it fell."""
    wall = clock.perf_counter()
    metrics: dict = {"scenario": "priorities", "experiment": "ablation", "primary": "left"}
    for teacher, saturating in ABLATION_TEACHERS.items():
        demo = demonstrate(0, saturation=saturating)
        model, path = _learn(outputs, f"{teacher}_teacher_left_priority", demo)
        table: dict = {"log_det": dict(zip(CANDIDATES, model.log_determinants().tolist()))}
        for variant, (saturation, covariance) in ABLATION_VARIANTS.items():
            table[variant] = {}
            for case, (robot, base, lateral) in ABLATION.items():
                run = reproduce(robot, path, lateral, base=base, saturation=saturation, covariance=covariance)
                settled = run["time"] >= SETTLED
                table[variant][case] = {
                    **{k: v for k, v in _errors(run, "left").items() if k != "primary"},
                    "joint_speed_settled_max_rad_s": float(run["joint_speed"][settled].max()),
                    "fell": bool(run["fell"]),
                    "failed_ticks": sum(n for status, n in run["statuses"].items() if status != "ok"),
                }
        metrics[f"{teacher}_teacher"] = table
        bar.next()
    metrics["wall_time_s"] = clock.perf_counter() - wall
    return metrics


def _learn(outputs: RunOutputs, name: str, demo: PriorityData, **options) -> tuple[PriorityModel, Path]:
    """The model of one demonstration (:func:`learn` with ``options``) and its file
    ``model/<name>.npz`` in the run's outputs."""
    model = learn([demo], ORDERS, **options)
    path = outputs.path(f"model/{name}.npz")
    model.save(path, demo.sizes, {"scenario": "priorities", "candidates": list(CANDIDATES)})
    return model, path


def _figures(out: Path, demos: dict[str, PriorityData], runs: dict) -> list[Path]:
    from ..skills.priorities import project

    plt = pyplot()
    paths = []
    fig, axes = plt.subplots(2, 2, figsize=(10, 6), sharex=True)
    for row, (name, demo) in enumerate(demos.items()):
        for col, projected in enumerate(project(demo, ORDERS)):
            ax = axes[row, col]
            first, second = (TASKS[k].replace("_hand", "") for k in ORDERS[col])
            ax.plot(demo.time, 100 * np.linalg.norm(projected[:, :3], axis=1), label=f"{first} (primary)")
            ax.plot(demo.time, 100 * np.linalg.norm(projected[:, 3:], axis=1), label=f"{second} (secondary)")
            ax.set_title(f"{name} demonstration seen from {CANDIDATES[col]}", fontsize=9)
            ax.set_ylabel("|projected error|, cm")
            ax.legend(fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("t, s")
    paths.append(save(fig, out / "fig_6_5_projected_errors.png"))
    for robot, figure in (
        ("g1", "fig_6_6_reaching.png"),
        ("g1_floating", "fig_6_6_reaching_floating.png"),
        ("talos", "fig_6_8_transfer_talos.png"),
    ):
        names = [
            f"{robot}_{n}_{pair}" for n in ("left_priority", "right_priority") for pair in ("reachable", "unreachable")
        ]
        if not all(n in runs for n in names):
            continue
        fig, axes = plt.subplots(1, 4, figsize=(15, 3.2), sharey=True)
        for ax, name in zip(axes, names):
            run = runs[name]
            ax.plot(run["time"], run["left_error"] * 100, label="left hand")
            ax.plot(run["time"], run["right_error"] * 100, label="right hand")
            ax.set_title(name.replace(f"{robot}_", f"{robot.replace('_', ', ')}: ").replace("_", " "), fontsize=9)
            ax.set_xlabel("t, s")
            ax.set_yscale("log")
        axes[0].set_ylabel("distance to target, cm")
        axes[0].legend(fontsize=7)
        paths.append(save(fig, out / figure))
    run = runs.get("g1_left_priority_unreachable")
    if run is not None:
        joints = run["waist_joints"]
        fig, axes = plt.subplots(1, len(joints), figsize=(4 * len(joints), 3.2), squeeze=False)
        # the scale of the settled solutions (the first 0.5 s, the jump to the targets, is off it)
        settled = run["time"] >= 0.5
        top = max(np.abs(run[f"waist_velocity_{j}"][settled]).max() for j in range(len(CANDIDATES)))
        top = 1.2 * max(top + max(run[f"waist_std_{j}"][settled].max() for j in range(len(CANDIDATES))), 0.1)
        for i, (ax, joint) in enumerate(zip(axes[0], joints)):
            for j, name in enumerate(CANDIDATES):
                mean, std = run[f"waist_velocity_{j}"][:, i], run[f"waist_std_{j}"][:, i]
                ax.plot(run["time"], mean, label=name)
                ax.fill_between(run["time"], mean - std, mean + std, alpha=0.25)
            ax.set_title(joint, fontsize=9)
            ax.set_xlabel("t, s")
            ax.set_ylim(-top, top)
        axes[0][0].set_ylabel("candidate solution, rad/s")
        axes[0][0].legend(fontsize=7)
        fig.suptitle("left priority model, unreachable pair: each candidate's waist velocity and its std", fontsize=9)
        paths.append(save(fig, out / "fig_6_7_waist_candidates.png"))
    run = runs.get("g1_switch")
    if run is not None:
        fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
        axes[0].plot(run["time"], run["left_error"] * 100, label="left hand")
        axes[0].plot(run["time"], run["right_error"] * 100, label="right hand")
        axes[0].set_ylabel("distance to target, cm")
        axes[0].set_yscale("log")
        axes[0].legend(fontsize=7)
        for j, name in enumerate(CANDIDATES):
            axes[1].plot(run["time"], run["log_det"][:, j], label=name)
        axes[1].set_ylabel("log det Sigma_j(t)")
        axes[1].legend(fontsize=7)
        axes[2].plot(run["time"], run["joint_speed"])
        axes[2].set_ylabel("largest joint speed, rad/s")
        axes[2].set_xlabel("t, s")
        for ax in axes:
            ax.axvline(SWITCH_TIME, color="k", lw=0.8, ls="--")
        axes[0].set_title("K > 1 over time: left first, then right first (dashed: the demonstrated switch)", fontsize=9)
        paths.append(save(fig, out / "fig_switch.png"))
    return paths


def summary(metrics: dict) -> str:
    if metrics.get("experiment") == "ablation":
        return _ablation_summary(metrics)
    lines = [f"priorities, {metrics['robot']}: two demonstrations (left first, right first), K = 1"]
    for name, m in metrics["learning"].items():
        lines.append(f"  {name}: log det " + ", ".join(f"{k} {v:.1f}" for k, v in m["log_det"].items()))
    for robot in ("g1", "g1_floating", "talos"):
        for name, m in metrics.get(robot, {}).items():
            lines.append(
                f"{robot} {name}: primary {100 * m['primary_error_max_m']:.2f} cm (aim < 1), secondary reachable "
                f"{100 * m['secondary_error_reachable_max_m']:.2f} cm (aim < 1), unreachable mean "
                f"{100 * m['secondary_error_unreachable_mean_m']:.1f} cm"
                + (
                    f"; fell: {m['fell']}, feet drift {1000 * m['foot_drift_max_m']:.1f} mm"
                    if "floating" in robot
                    else ""
                )
            )
    if "switch" in metrics:
        m = metrics["switch"]
        lines.append(
            f"switch (K = {m['K']}): from {m['switch_start_s']:.2f} s to {m['switch_end_s']:.2f} s (demonstrated at "
            f"{m['demonstrated_switch_s']:.1f} s), largest joint speed {m['joint_velocity_max_rad_s']:.1f} rad/s"
        )
    lines.append(f"wall time {metrics['wall_time_s']:.0f} s")
    return "\n".join(lines)


def _ablation_summary(metrics: dict) -> str:
    lines = ["priorities ablation, left priority: primary / secondary error after 5 s (cm), largest joint speed then"]
    for teacher in ABLATION_TEACHERS:
        table = metrics[f"{teacher}_teacher"]
        lines.append(
            f"{teacher} teacher (log det " + ", ".join(f"{k} {v:.1f}" for k, v in table["log_det"].items()) + ")"
        )
        for variant in ABLATION_VARIANTS:
            cells = [
                f"{case} {100 * m['primary_error_max_m']:.2f}/{100 * m['secondary_error_mean_m']:.1f}"
                f" {m['joint_speed_settled_max_rad_s']:.2f} rad/s" + (" FELL" if m["fell"] else "")
                for case, m in table[variant].items()
            ]
            lines.append(f"  {variant}: " + "; ".join(cells))
    lines.append(f"wall time {metrics['wall_time_s']:.0f} s")
    return "\n".join(lines)


__all__ = ["EXPERIMENTS", "PrioritySkill", "PriorityModel", "run", "summary"]
