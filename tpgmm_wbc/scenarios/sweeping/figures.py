"""Figures of the sweeping experiments, after thesis Figs. 4.5–4.10 (PNG)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...geometry import quaternion as quat
from ..plotting import pyplot as _plt
from ..plotting import save as _save
from . import reproduction as rp
from .experiments import area_of, euler_zyx, relative_errors
from .motion import AreaPose

GREY, RED, BLUE = "0.6", "tab:red", "tab:blue"


def _in_area(area: AreaPose, positions: np.ndarray, quaternions: np.ndarray, reference: np.ndarray | None = None):
    p, q = area.to_area(positions, quaternions)
    if reference is not None:
        q = quat.nearest_sign(q, reference)
    return p, quat.make_continuous(q)


def fig_4_5_4_6(out: Path, recordings, log: dict, area: AreaPose) -> list[Path]:
    """Positions (4.5) and quaternions (4.6) of both hands in the area frame."""
    plt = _plt()
    paths = []
    for kind, dims, name in (("position", 3, "fig_4_5_positions.png"), ("orientation", 4, "fig_4_6_quaternions.png")):
        fig, axes = plt.subplots(dims, 2, figsize=(10, 2.1 * dims), sharex=True)
        for col, side in enumerate(("left", "right")):
            run_p, run_q = _in_area(area, log[f"{side}_position"], log[f"{side}_orientation"])
            att_p, att_q = _in_area(area, log[f"{side}_attractor"], log[f"{side}_attractor_orientation"], run_q)
            run = run_p if kind == "position" else run_q
            att = att_p if kind == "position" else att_q
            for rec in recordings:
                p, q = _in_area(
                    area_of(rec), getattr(rec, f"{side}_position"), getattr(rec, f"{side}_orientation"), run_q[:1]
                )
                demo = p if kind == "position" else q
                for d in range(dims):
                    axes[d, col].plot(rec.time, demo[:, d], color=GREY, lw=1)
            for d in range(dims):
                axes[d, col].plot(
                    log["time"], att[:, d], color=RED, lw=0.8, label="attractor (GMR)" if d == 0 else None
                )
                axes[d, col].plot(log["time"], run[:, d], color=BLUE, lw=1.2, label="executed" if d == 0 else None)
                label = ("x1", "x2", "x3")[d] if kind == "position" else ("w", "x", "y", "z")[d]
                axes[d, col].set_ylabel(f"{side[0].upper()} {label}")
            axes[0, col].set_title(f"{side} hand ({'m' if kind == 'position' else 'quaternion'}, sweep-area frame)")
            axes[-1, col].set_xlabel("t, s")
        axes[0, 0].legend(fontsize=7, loc="upper right")
        paths.append(_save(fig, out / name))
    return paths


def fig_4_7_4_8(out: Path, recordings, logs: dict, suffix: str = "") -> list[Path]:
    """Response to the push: y of both hands (4.7) and the relative orientation as Euler
    angles (4.8), P = 1 dashed and P = 2 solid; ``suffix`` ends the file names (an execution)."""
    plt = _plt()
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    p2 = logs["P2"]
    axes[0].plot(p2["time"], p2["force"][:, 1], "k")
    axes[0].set_ylabel("force y, N")
    for row, side in ((1, "right"), (2, "left")):
        for name, style in (("P1", "--"), ("P2", "-")):
            log = logs[name]
            axes[row].plot(
                log["time"], log[f"{side}_attractor"][:, 1], style, color=RED, lw=0.8, label=f"attractor {name}"
            )
            axes[row].plot(
                log["time"], log[f"{side}_position"][:, 1], style, color=BLUE, lw=1.2, label=f"executed {name}"
            )
        axes[row].set_ylabel(f"{side} x2 (y), m")
    axes[1].legend(fontsize=7, ncol=2)
    axes[-1].set_xlabel("t, s")
    fig.suptitle("Push on the right hand (along -y of the base): P = 1 dashed, P = 2 solid")
    paths = [_save(fig, out / f"fig_4_7_push_position{suffix}.png")]

    fig, axes = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
    axes[0].plot(p2["time"], p2["torque"][:, 2], "k")
    axes[0].set_ylabel("torque z, N m")
    for rec in recordings:
        _, rel = rp.relative_pose(rec.left_position, rec.left_orientation, rec.right_position, rec.right_orientation)
        ang = euler_zyx(quat.make_continuous(rel))
        for d in range(3):
            axes[d + 1].plot(rec.time, ang[:, d], color=GREY, lw=1)
    for name, style in (("P1", "--"), ("P2", "-")):
        log = logs[name]
        _, rel = rp.relative_pose(
            log["left_position"], log["left_orientation"], log["right_position"], log["right_orientation"]
        )
        ang = euler_zyx(quat.make_continuous(rel))
        for d in range(3):
            axes[d + 1].plot(log["time"], ang[:, d], style, color=BLUE, lw=1.2, label=name if d == 0 else None)
    for d, name in enumerate(("alpha (z)", "beta (y)", "gamma (x)")):
        axes[d + 1].set_ylabel(f"{name}, rad")
    axes[1].legend(fontsize=7)
    axes[-1].set_xlabel("t, s")
    fig.suptitle("Orientation of the right hand seen from the left (conj(eL) * eR), under the twist")
    paths.append(_save(fig, out / f"fig_4_8_push_orientation{suffix}.png"))
    return paths


def fig_relative_error(out: Path, logs: dict, predicted: dict | None = None, suffix: str = "") -> Path:
    """The error of the relative pose between the hands against the unpushed run, over
    time: angle and base-frame position, P = 1 dashed, P = 2 solid; with ``predicted``
    (``perturb.coupling.predicted_steady_state_P2_over_P1``), P = 1's error times the
    ratios the learned coupling predicts at steady state (dotted), the level P = 2 could
    reach with ideal tracking once settled."""
    plt = _plt()
    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    errors = {}
    for name, style in (("P1", "--"), ("P2", "-")):
        _, angle, position = relative_errors(logs[name], logs[f"{name}_unpushed"])
        t = logs[name]["time"][: angle.size]
        errors[name] = (t, angle, position)
        axes[0].plot(t, np.rad2deg(angle), style, color=BLUE, lw=1.2, label=name)
        axes[1].plot(t, 100 * position, style, color=BLUE, lw=1.2, label=name)
    if predicted:
        t, angle, position = errors["P1"]
        pushed = np.any(logs["P1"]["force"][: t.size] != 0, axis=1) | np.any(
            logs["P1"]["torque"][: t.size] != 0, axis=1
        )
        for ax, values, key in (
            (axes[0], np.rad2deg(angle), "relative_angle_error"),
            (axes[1], 100 * position, "relative_position_error"),
        ):
            ax.plot(
                t[pushed],
                predicted[key] * values[pushed],
                ":",
                color=RED,
                lw=1.5,
                label=f"P1 x predicted steady-state ratio {predicted[key]:.2f}",
            )
    axes[0].set_ylabel("relative angle error, deg")
    axes[1].set_ylabel("relative position error\n(base frame), cm")
    for ax in axes:
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t, s")
    fig.suptitle("Relative pose between the hands under the push, against the unpushed run")
    return _save(fig, out / f"fig_perturb_relative_error{suffix}.png")


def fig_4_9_4_10(out: Path, recordings, log: dict, area: AreaPose) -> list[Path]:
    """Euler angles of both hands for the turned area: base frame (4.9), area frame (4.10)."""
    plt = _plt()
    paths = []
    for name, in_area in (("fig_4_9_extrapolation_base.png", False), ("fig_4_10_extrapolation_area.png", True)):
        fig, axes = plt.subplots(3, 2, figsize=(10, 7), sharex=True)
        for col, side in enumerate(("left", "right")):
            for rec in recordings:
                q = getattr(rec, f"{side}_orientation")
                if in_area:
                    _, q = area_of(rec).to_area(getattr(rec, f"{side}_position"), q)
                ang = np.unwrap(euler_zyx(quat.make_continuous(q)), axis=0)
                for d in range(3):
                    axes[d, col].plot(rec.time, ang[:, d], color=GREY, lw=1)
            q = log[f"{side}_orientation"]
            if in_area:
                _, q = area.to_area(log[f"{side}_position"], q)
            q = quat.nearest_sign(q, quat.make_continuous(q)[:1])
            ang = np.unwrap(euler_zyx(quat.make_continuous(q)), axis=0)
            for d in range(3):
                axes[d, col].plot(log["time"], ang[:, d], color=BLUE, lw=1.2)
                axes[d, col].set_ylabel(f"{side[0].upper()} {('alpha (z)', 'beta (y)', 'gamma (x)')[d]}, rad")
            axes[0, col].set_title(f"{side} hand, {'sweep-area' if in_area else 'base'} frame")
            axes[-1, col].set_xlabel("t, s")
        fig.suptitle("Extrapolation: area turned -45 deg (blue) vs the demonstrations (grey)")
        paths.append(_save(fig, out / name))
    return paths


def save_all(out: Path, recordings, logs: dict, metrics: dict | None = None) -> list[Path]:
    """The figures of the experiments in ``logs`` (experiment -> run logs), into ``out``;
    ``metrics`` (experiment -> metrics) adds what the figures quote from them."""
    paths = []
    if "reproduce" in logs:
        paths += fig_4_5_4_6(out, recordings, logs["reproduce"]["P2"], area_of(recordings[0]))
    for experiment, suffix in (("perturb", ""), ("perturb_impedance", "_impedance")):
        if experiment not in logs:
            continue
        paths += fig_4_7_4_8(out, recordings, logs[experiment], suffix)
        if {"P1", "P2"} <= set(logs[experiment]):
            coupling = (metrics or {}).get(experiment, {}).get("coupling", {})
            predicted = coupling.get("predicted_steady_state_P2_over_P1")
            paths.append(fig_relative_error(out, logs[experiment], predicted, suffix))
    if "extrapolate" in logs:
        info = logs["extrapolate"]["area"]
        area = AreaPose(tuple(map(float, info["center"])), float(info["yaw"]))
        paths += fig_4_9_4_10(out, recordings, logs["extrapolate"]["P2"], area)
    return [Path(p) for p in paths]
