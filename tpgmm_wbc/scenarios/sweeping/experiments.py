"""The three experiments of thesis §4.3 on Talos in MuJoCo, and their metrics.

* ``reproduce``: a demonstrated area pose; time-aligned RMSE of both hands against that
  demonstration (position, orientation angle), joint limits, QP statuses (Figs. 4.5, 4.6).
* ``perturb``: the same push on the right hand (along -y of the base, twist about z) for
  P = 1 and P = 2; the error of the relative pose between the hands against the unpushed
  run of the same model, during the push, and the recovery time (Figs. 4.7, 4.8).
* ``extrapolate``: the area turned by -45 deg about the robot's vertical (torso) axis, a
  pose outside the demonstrations; the hands' yaw offset in the base frame, the match with
  the demonstrations in the area frame, the broom head's distance to the new sweep point
  (Figs. 4.9, 4.10).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial

import mujoco
import numpy as np

from ...checks import as_array
from ...geometry import quaternion as quat
from ...simulation.cartesian_impedance import apparent_inertia
from ...skills.bimanual.coupling import mean_coupling
from ...skills.bimanual.layout import Gains
from ...skills.bimanual.recording import BimanualRecording
from ...skills.bimanual.skill import SIDES, BimanualSkill
from ..smoothness import RINGING_CUTOFF, high_frequency_share
from . import reproduction as rp
from .learning import LearnedSkill
from .motion import AreaPose
from .scene import HAND_FRAMES, TORSO_AXIS, SweepScene, place

EXTRAPOLATION_TURN = float(np.deg2rad(-45.0))  # rad about the torso axis (clockwise, as the thesis)
POSES = ("left_position", "left_orientation", "right_position", "right_orientation")  # log and recording keys
RECOVERED = 0.01  # m: a hand within this of the unpushed run counts as recovered
IDEAL_SHIFT = (0.0, -0.08, 0.0)  # m, base frame: the ideal-tracking push's displacement of the right hand
IDEAL_TWIST = 5.0  # deg about the base's z: and its turn (about what the physical push does)


def area_of(recording: BimanualRecording) -> AreaPose:
    area = recording.metadata["area"]
    return AreaPose(tuple(area["center"]), float(area["yaw"]))


def _aligned(log: dict[str, np.ndarray], times: np.ndarray, dt: float) -> np.ndarray:
    """Indices of the log's ticks at ``times`` (s)."""
    idx = np.round((times - log["time"][0]) / dt).astype(int)
    return idx[(idx >= 0) & (idx < len(log["time"]))]


def tracking_errors(log: dict[str, np.ndarray], recording: BimanualRecording, dt: float) -> dict:
    """Time-aligned RMSE and maximum of both hands' positions (m) and orientation angles
    (deg) against ``recording``."""
    idx = _aligned(log, recording.time, dt)
    n = idx.size
    out = {}
    for side in ("left", "right"):
        e = np.linalg.norm(log[f"{side}_position"][idx] - getattr(recording, f"{side}_position")[:n], axis=1)
        a = np.rad2deg(
            quat.angle_between(log[f"{side}_orientation"][idx], getattr(recording, f"{side}_orientation")[:n])
        )
        out[side] = {
            "position_rmse_m": float(np.sqrt(np.mean(e**2))),
            "position_max_m": float(e.max()),
            "orientation_rmse_deg": float(np.sqrt(np.mean(a**2))),
            "orientation_max_deg": float(a.max()),
        }
    return out


def limit_report(log: dict[str, np.ndarray], stack) -> dict:
    """Measured joints' smallest margin (rad) and the ticks with a measured joint more than
    1 mrad, or a commanded target at all, beyond a limit."""
    limits = stack.controller.model.limits
    q, qt = log["q"], log["q_target"]
    margin = np.minimum(q - limits.lower, limits.upper - q)
    commanded = np.minimum(qt - limits.lower, limits.upper - qt)
    return {
        "measured_margin_min_rad": float(margin.min()),
        "measured_beyond_limit_ticks": int((margin.min(axis=1) < -1e-3).sum()),
        "commanded_beyond_limit_ticks": int((commanded.min(axis=1) < -1e-9).sum()),
    }


def smoothness_report(log: dict[str, np.ndarray], dt: float) -> dict:
    """The share of each hand's position variance above :data:`RINGING_CUTOFF` Hz, executed
    and in the attractor (:func:`tpgmm_wbc.scenarios.smoothness.high_frequency_share`)."""
    return {
        "cutoff_hz": RINGING_CUTOFF,
        "high_frequency_share": {side: high_frequency_share(log[f"{side}_position"], dt) for side in SIDES},
        "attractor_high_frequency_share": {side: high_frequency_share(log[f"{side}_attractor"], dt) for side in SIDES},
    }


def timing_report(run: rp.RunLog) -> dict:
    if not run.timings:
        return {}
    median = np.median(np.array(run.timings), axis=0)
    return {name: float(1e3 * m) for name, m in zip(rp.TIMING_STAGES, median)}


@dataclass
class ExperimentResult:
    metrics: dict
    logs: dict[str, dict[str, np.ndarray]]


def reproduce(
    scene: SweepScene,
    skill: LearnedSkill,
    recordings: list[BimanualRecording],
    index: int = 0,
    duration: float | None = None,
    stack=None,
    sim=None,
    progress=None,
    observer=None,
) -> ExperimentResult:
    recording = recordings[index]
    duration = duration or float(recording.time[-1])
    stack = stack or scene.stack()
    run = rp.run(
        scene,
        skill.model,
        area_of(recording),
        duration,
        q0=recording.q[0],
        stack=stack,
        sim=sim,
        progress=progress,
        observer=observer,
    )
    log = run.arrays()
    metrics = {
        "demonstration": index,
        "area": recording.metadata["area"],
        "duration_s": duration,
        "tracking": tracking_errors(log, recording, stack.dt),
        "joint_limits": limit_report(log, stack),
        "smoothness": smoothness_report(log, stack.dt),
        "torque_saturated_steps": run.saturated_steps,
        "statuses": run.statuses,
        "unusual_ticks": run.reasons,
        "tick_time_ms": timing_report(run),
    }
    return ExperimentResult(metrics, {"P2": log})


def relative_errors(
    log: dict[str, np.ndarray], reference: dict[str, np.ndarray]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Error of the relative pose between the hands against a reference run, per sample of
    the shorter log: position in the left hand's frame (m), angle (rad), and position in
    the base frame (m, ``x_R - x_L``); each ``(n,)``."""
    n = min(len(log["time"]), len(reference["time"]))
    p, e = rp.relative_pose(*(log[k][:n] for k in POSES))
    p0, e0 = rp.relative_pose(*(reference[k][:n] for k in POSES))
    base = (log["right_position"][:n] - log["left_position"][:n]) - (
        reference["right_position"][:n] - reference["left_position"][:n]
    )
    return np.linalg.norm(p - p0, axis=1), quat.angle_between(e, e0), np.linalg.norm(base, axis=1)


def _p2_over_p1(metrics: dict, keys: tuple[str, ...]) -> dict[str, float]:
    """P = 2's figure over P = 1's for each metric key, named without its unit suffix."""
    return {
        key.removesuffix("_m").removesuffix("_deg"): metrics["P2"][key] / max(metrics["P1"][key], 1e-12) for key in keys
    }


def perturb(
    scene: SweepScene,
    skills: dict[str, LearnedSkill],
    recordings: list[BimanualRecording],
    push: rp.Push = rp.Push(),
    index: int = 0,
    duration: float | None = None,
    stack=None,
    sim=None,
    progress=None,
    baselines: dict[str, dict[str, np.ndarray]] | None = None,
    compliance: float = rp.COMPLIANCE,
    execution: str = "tracking",
    ideal: dict | None = None,
    observer=None,
) -> ExperimentResult:
    """Pushed and unpushed runs of each model on one demonstrated area. The push displaces
    the right hand; with P = 2 the left arm's frame 1 is the measured right hand, so its
    attractor follows (``compliance``: see :class:`~tpgmm_wbc.skills.bimanual.skill.BimanualSkill`;
    ``execution``: one of :data:`.reproduction.EXECUTIONS`). ``ideal``: the metrics
    ``ideal_tracking`` and ``ideal_impedance`` of an earlier call with the same models,
    recording, push and duration (they do not depend on the execution), to reuse.
    ``observer(sim, skill)``: called after every tick of every run (the live viewer's hook)."""
    recording = recordings[index]
    duration = duration or float(recording.time[-1])
    stack = stack or scene.stack()
    area = area_of(recording)
    logs, metrics = (
        {},
        {
            "execution": execution,
            "compliance": rp.compliance_of(execution, compliance),
            "area": recording.metadata["area"],
            "push": {
                "force_N": list(push.force),
                "torque_Nm": list(push.torque),
                "start_s": push.start,
                "duration_s": push.duration,
                "frame": push.frame,
            },
        },
    )
    for name, skill in skills.items():
        run = partial(
            rp.run,
            scene,
            skill.model,
            area,
            duration,
            q0=recording.q[0],
            stack=stack,
            sim=sim,
            compliance=compliance,
            execution=execution,
            observer=observer,
        )
        base = (baselines or {}).get(name)
        if base is None:
            base = run().arrays()
        pushed_run = run(push=push)
        pushed = pushed_run.arrays()
        logs[name], logs[f"{name}_unpushed"] = pushed, base
        position, angle, position_base = relative_errors(pushed, base)
        t = pushed["time"][: position.size]
        during = (t >= push.start) & (t < push.start + push.duration)
        after = t >= push.start + push.duration
        right = np.linalg.norm(pushed["right_position"][: t.size] - base["right_position"][: t.size], axis=1)
        left = np.linalg.norm(pushed["left_position"][: t.size] - base["left_position"][: t.size], axis=1)
        off = np.flatnonzero(after & ((right > RECOVERED) | (left > RECOVERED)))
        release = push.start + push.duration
        recovery = float(t[off[-1]] - release + stack.dt) if off.size else 0.0
        # The thesis's Fig. 4.8 reading: the relative pose against the demonstration's
        # (time-aligned samples of the recording, 100 Hz) during the push.
        idx = _aligned(pushed, recording.time, stack.dt)
        demo = {k: getattr(recording, k)[: idx.size] for k in ("time",) + POSES}
        demo_position, demo_angle, _ = relative_errors({k: pushed[k][idx] for k in demo}, demo)
        base_position, base_angle, _ = relative_errors({k: base[k][idx] for k in demo}, demo)
        demo_during = (demo["time"] >= push.start) & (demo["time"] < push.start + push.duration)
        metrics[name] = {
            "relative_position_error_vs_demonstration_mean_m": float(demo_position[demo_during].mean()),
            "relative_angle_error_vs_demonstration_mean_deg": float(np.rad2deg(demo_angle[demo_during].mean())),
            "unpushed_relative_position_error_vs_demonstration_mean_m": float(base_position[demo_during].mean()),
            "unpushed_relative_angle_error_vs_demonstration_mean_deg": float(
                np.rad2deg(base_angle[demo_during].mean())
            ),
            "relative_position_error_mean_m": float(position[during].mean()),
            "relative_position_error_max_m": float(position[during].max()),
            "relative_position_error_base_frame_mean_m": float(position_base[during].mean()),
            "relative_angle_error_mean_deg": float(np.rad2deg(angle[during].mean())),
            "relative_angle_error_max_deg": float(np.rad2deg(angle[during].max())),
            "right_hand_displacement_max_m": float(right[during].max()),
            "left_hand_displacement_max_m": float(left[during].max()),
            "recovery_time_s": recovery,
            "recovered": bool(off.size == 0 or off[-1] < t.size - 1),
            "smoothness": smoothness_report(pushed, stack.dt),
            "torque_saturated_steps": pushed_run.saturated_steps,
            "statuses": pushed_run.statuses,
        }
    if execution == "impedance":
        metrics["impedance"] = impedance_report(sim or scene.simulator(), area, recording.q[0])
    if "P2" in skills:
        metrics["coupling"] = coupling_report(skills["P2"].model, logs["P2_unpushed"], area, push)
    if ideal is None:  # the skill alone: the same for either execution
        models = {name: skill.model for name, skill in skills.items()}
        ideal = {
            "ideal_tracking": ideal_tracking_report(models, recording, push, duration),
            "ideal_impedance": ideal_tracking_report(models, recording, push, duration, as_force=True),
        }
    metrics.update(ideal)
    if "P1" in metrics and "P2" in metrics:
        metrics["P2_over_P1"] = _p2_over_p1(
            metrics,
            (
                "relative_position_error_mean_m",
                "relative_angle_error_mean_deg",
                "relative_position_error_base_frame_mean_m",
                "relative_position_error_vs_demonstration_mean_m",
                "relative_angle_error_vs_demonstration_mean_deg",
            ),
        )
    return ExperimentResult(metrics, logs)


def impedance_report(sim, area: AreaPose, q0: np.ndarray, gains: Gains = Gains()) -> dict:
    """Each hand's apparent (operational-space) mass at the start pose, along the principal
    axes, and the damping ratio the spring–dampers' gains (default: the thesis's, which the
    runs use) give on it, ``Kv / (2 sqrt(Kp m))`` (1.0 and 1.1 on the unit mass they were
    chosen for, §4.3.1)."""
    place(sim, area, q0)
    mujoco.mj_forward(sim.model, sim.data)
    jm = sim.robot.joint_map
    dofs = jm.mj_dof_index[jm.n_base_v :]
    out = {}
    for side, frame in HAND_FRAMES.items():
        kp, kv, _, _ = gains.of(side)
        masses = np.linalg.eigvalsh(apparent_inertia(sim.model, sim.data, frame, dofs)[:3, :3])
        out[side] = {
            "stiffness_N_per_m": kp,
            "damping_N_s_per_m": kv,
            "apparent_mass_kg": masses.tolist(),
            "damping_ratio": (kv / (2.0 * np.sqrt(kp * masses))).tolist(),
            "unit_mass_damping_ratio": kv / (2.0 * np.sqrt(kp)),
        }
    return out


def ideal_tracking(
    model,
    recording: BimanualRecording,
    push: rp.Push = rp.Push(),
    duration: float | None = None,
    shift: tuple[float, float, float] = IDEAL_SHIFT,
    twist: float = IDEAL_TWIST,
    dt: float = 0.002,
    pose_coupling: bool = False,
    as_force: bool = False,
) -> dict[str, np.ndarray]:
    """The skill alone in closed loop, without the robot: each hand's measured pose is its
    spring–damper's state (ideal tracking), and during ``push`` (its times only) the right
    hand's measured pose is moved by ``shift`` (3,) m and turned by ``twist`` deg about the
    base's z. What the learned coupling does with the arms' dynamics taken out; with
    ``shift = 0`` and ``twist = 0``, the unpushed reference. ``pose_coupling``: see
    :class:`~tpgmm_wbc.skills.bimanual.skill.BimanualSkill`.

    With ``as_force``, the push is instead ``push``'s own force and torque acting on the right
    hand's unit-mass spring–dampers (4.6, 4.8: ``F`` N adds ``F`` m/s^2, ``T`` N m adds ``T``
    rad/s^2), i.e. a robot whose hands *are* the spring–dampers: the thesis's impedance loop
    without the arms' inertia (``shift`` and ``twist`` are then not used).

    Returns:
        a log with ``time`` (T,) s and the hands' measured poses (:data:`POSES`).
    """
    duration = duration or float(recording.time[-1])
    area = area_of(recording)
    skill = BimanualSkill(model, area.position, area.quaternion, pose_coupling=pose_coupling)
    offset = as_array(shift, "shift", (3,))
    turn = quat.exp(np.array([0.0, 0.0, 0.5 * np.deg2rad(float(as_array(twist, "twist", ())))]))
    pose = [
        recording.left_position[0],
        recording.left_orientation[0],
        recording.right_position[0],
        recording.right_orientation[0],
    ]
    rows: dict[str, list] = {k: [] for k in ("time",) + POSES}
    for k in range(int(round(duration / dt))):
        t = k * dt
        xl, el, xr, er = pose
        if push.start <= t < push.start + push.duration:
            if as_force:  # the springs exist from the first step on; a push never starts at 0
                position, orientation = skill.springs["right"]
                position.velocity = position.velocity + np.asarray(push.force) * dt
                orientation.angular_velocity = orientation.angular_velocity + np.asarray(push.torque) * dt
            else:
                xr, er = xr + offset, quat.multiply(turn, er)
        left, right = skill.step(t, dt, xl, el, xr, er)
        pose = [left.position, left.orientation, right.position, right.orientation]
        for key, value in zip(("time",) + POSES, (t, xl, el, xr, er)):
            rows[key].append(value)
    return {k: np.array(v) for k, v in rows.items()}


def ideal_tracking_report(
    models: dict,
    recording: BimanualRecording,
    push: rp.Push,
    duration: float | None = None,
    pose_coupling: bool = False,
    as_force: bool = False,
) -> dict:
    """Relative pose errors during ``push`` and recovery of :func:`ideal_tracking`, per model,
    and their ratios P2 / P1 (``as_force``: the push as a force on the spring–dampers)."""
    out: dict = {"force_N": list(push.force), "torque_Nm": list(push.torque)} if as_force else {}
    if not as_force:
        out = {"shift_m": list(IDEAL_SHIFT), "twist_deg": IDEAL_TWIST}
    for name, model in models.items():
        pushed = ideal_tracking(model, recording, push, duration, pose_coupling=pose_coupling, as_force=as_force)
        base = ideal_tracking(
            model, recording, push, duration, shift=(0.0, 0.0, 0.0), twist=0.0, pose_coupling=pose_coupling
        )
        position, angle, position_base = relative_errors(pushed, base)
        t = pushed["time"]
        during = (t >= push.start) & (t < push.start + push.duration)
        release = push.start + push.duration
        left = np.linalg.norm(pushed["left_position"] - base["left_position"], axis=1)
        off = np.flatnonzero((t >= release) & ((position > RECOVERED) | (left > RECOVERED)))
        out[name] = {
            "relative_position_error_mean_m": float(position[during].mean()),
            "relative_position_error_base_frame_mean_m": float(position_base[during].mean()),
            "relative_angle_error_mean_deg": float(np.rad2deg(angle[during].mean())),
            "relative_angle_error_after_release_max_deg": float(np.rad2deg(angle[t >= release].max(initial=0.0))),
            "recovery_time_s": float(t[off[-1]] - release) if off.size else 0.0,
        }
    if "P1" in out and "P2" in out:
        out["P2_over_P1"] = _p2_over_p1(
            out,
            (
                "relative_position_error_mean_m",
                "relative_position_error_base_frame_mean_m",
                "relative_angle_error_mean_deg",
            ),
        )
    return out


def coupling_report(model, log: dict[str, np.ndarray], area: AreaPose, push: rp.Push, every: float = 0.1) -> dict:
    """How much each hand's attractor follows the other (P = 2 model), averaged over the
    push window at the measured poses of the unpushed run ``log``, every ``every`` s
    (:meth:`~tpgmm_wbc.skills.bimanual.skill.BimanualSkill.coupling`): the diagonals of ``J_LR``
    and ``J_RL`` (base axes x, y, z), and the steady-state P2/P1 ratios of the relative
    pose's error that they predict for the ideal-tracking push (:data:`IDEAL_SHIFT`,
    :data:`IDEAL_TWIST`, each alone; :class:`~tpgmm_wbc.skills.bimanual.coupling.HandCoupling`)."""
    skill = BimanualSkill(model, area.position, area.quaternion)
    times = np.arange(push.start, push.start + push.duration, every)
    idx = _aligned(log, times, float(log["time"][1] - log["time"][0]))
    c = mean_coupling([skill.coupling(float(log["time"][i]), *(log[k][i] for k in POSES)) for i in idx])
    shift = np.r_[IDEAL_SHIFT, np.zeros(3)]
    twist = np.r_[np.zeros(5), np.deg2rad(IDEAL_TWIST)]
    return {
        "times_s": [float(log["time"][i]) for i in idx],
        "left_follows_right": {
            "position": np.diag(c.left_from_right)[:3].tolist(),
            "rotation": np.diag(c.left_from_right)[3:].tolist(),
        },
        "right_follows_left": {
            "position": np.diag(c.right_from_left)[:3].tolist(),
            "rotation": np.diag(c.right_from_left)[3:].tolist(),
        },
        "predicted_steady_state_P2_over_P1": {
            "relative_position_error": c.relative_error_ratio(shift),
            "relative_angle_error": c.relative_error_ratio(twist),
        },
    }


def euler_zyx(q: np.ndarray) -> np.ndarray:
    """(T, 3) Euler angles ``(alpha, beta, gamma)`` about z, y, x (rad), as the thesis's figures."""
    w, x, y, z = np.moveaxis(np.asarray(q), -1, 0)
    alpha = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    beta = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    gamma = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    return np.stack([alpha, beta, gamma], axis=-1)


def _yaw(q: np.ndarray) -> np.ndarray:
    """The rotation about z (rad, ZYX Euler ``alpha``) along a sequence, unwrapped."""
    return np.unwrap(euler_zyx(q)[:, 0])


def extrapolate(
    scene: SweepScene,
    skill: LearnedSkill,
    recordings: list[BimanualRecording],
    base_area: AreaPose,
    turn: float = EXTRAPOLATION_TURN,
    duration: float | None = None,
    stack=None,
    sim=None,
    progress=None,
    observer=None,
) -> ExperimentResult:
    """The area turned by ``turn`` rad about the torso axis; compare with the demonstrations."""
    duration = duration or float(recordings[0].time[-1])
    stack = stack or scene.stack()
    area = base_area.rotated_about(TORSO_AXIS, turn)
    run = rp.run(scene, skill.model, area, duration, stack=stack, sim=sim, progress=progress, observer=observer)
    log = run.arrays()
    metrics = {
        "area": {"center": list(area.center), "yaw": area.yaw},
        "turn_about_torso_axis_deg": float(np.rad2deg(turn)),
        "shift_of_area_m": [float(area.center[0] - base_area.center[0]), float(area.center[1] - base_area.center[1])],
        "statuses": run.statuses,
        "joint_limits": limit_report(log, stack),
    }
    # Yaw offset in the base frame against the demonstrations (time-aligned, mean over time).
    yaw_offsets, area_frame = {}, {}
    for side in ("left", "right"):
        offsets, pos_err, ang_err = [], [], []
        for rec in recordings:
            idx = _aligned(log, rec.time, stack.dt)
            n = idx.size
            demo_q = quat.nearest_sign(getattr(rec, f"{side}_orientation")[:n], log[f"{side}_orientation"][idx])
            offsets.append(np.mean(np.unwrap(_yaw(log[f"{side}_orientation"][idx]) - _yaw(demo_q))))
            demo_area = area_of(rec)
            p_demo, q_demo = demo_area.to_area(
                getattr(rec, f"{side}_position")[:n], getattr(rec, f"{side}_orientation")[:n]
            )
            p_run, q_run = area.to_area(log[f"{side}_position"][idx], log[f"{side}_orientation"][idx])
            pos_err.append(np.sqrt(np.mean(np.sum((p_run - p_demo) ** 2, axis=1))))
            ang_err.append(np.rad2deg(np.sqrt(np.mean(quat.angle_between(q_run, q_demo) ** 2))))
        offset = float(np.mean(offsets))
        offset = float((offset + np.pi) % (2 * np.pi) - np.pi)
        yaw_offsets[side] = offset
        area_frame[side] = {
            "position_rmse_m_mean_over_demos": float(np.mean(pos_err)),
            "orientation_rmse_deg_mean_over_demos": float(np.mean(ang_err)),
        }
    metrics["yaw_offset_rad"] = yaw_offsets
    metrics["demonstrated_area_yaw_offsets_rad"] = [float(area_of(r).yaw - base_area.yaw) for r in recordings]
    metrics["area_frame_match"] = area_frame
    head = log["head"]
    metrics["head_to_sweep_point_min_m"] = float(np.linalg.norm(head[:, :2] - area.position[:2], axis=1).min())
    metrics["head_height_range_m"] = [float(head[:, 2].min()), float(head[:, 2].max())]
    metrics["tick_time_ms"] = timing_report(run)
    return ExperimentResult(metrics, {"P2": log, "area": {"center": np.array(area.center), "yaw": np.array(area.yaw)}})
