"""The shaking scenario's figures, after the thesis's Figs. 5.4–5.7, plus the ablation and the
null-space experiment. Demonstrations grey, Gaussians (1 standard deviation) as ellipses, a
reproduction for a bottle pose seen in no demonstration in red; the reach-and-grasp and the
shaking phases (the reference demonstration's, on the aligned timeline) shaded green."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...geometry import quaternion as quat
from ..plotting import gaussian_ellipse, pyplot, save
from .learning import AlignedDemonstrations
from .metrics import PHASES
from .scene import BottlePose

GREY, RED, BLUE, GREEN = "0.55", "tab:red", "tab:blue", "tab:green"
FRAME_COLOURS = ("tab:red", "tab:green", "tab:purple")


def _phases(ax, aligned: AlignedDemonstrations) -> None:
    for start, end in PHASES.values():
        ax.axvspan(aligned.phases[start], aligned.phases[end], color=GREEN, alpha=0.08, lw=0)


def _components(ax, model, frame: int, dim: int) -> None:
    """Frame ``frame``'s components in the plane (t, local dimension ``dim``)."""
    means, covariances = model.tpgmm.means[frame], model.tpgmm.covariances[frame]
    index = [0, 1 + dim]
    for mean, cov in zip(means, covariances):
        gaussian_ellipse(ax, mean[index], cov[np.ix_(index, index)], fc="tab:orange", ec="tab:orange", alpha=0.3)


def fig_5_4_5_5(
    out: Path, model, local_demos, log: dict, pose: BottlePose, aligned: AlignedDemonstrations
) -> list[Path]:
    """The left palm's position (Fig. 5.4) and quaternion (Fig. 5.5) in the bottle frame."""
    plt = pyplot()
    frame = model.frames[0]
    p, e = pose.to_bottle(log["left_position"], log["left_orientation"])
    e = quat.nearest_sign(e, frame.references[0])
    paths = []
    for name, dims, labels, run, unit in (
        ("fig_5_4_bottle_frame_position.png", range(0, 3), ("x", "y", "z"), p, "m"),
        ("fig_5_5_bottle_frame_quaternion.png", range(3, 7), ("w", "x", "y", "z"), e, ""),
    ):
        fig, axes = plt.subplots(len(dims), 1, figsize=(8, 1.9 * len(dims)), sharex=True)
        for ax, d, label, column in zip(axes, dims, labels, run.T):
            for demo in local_demos:
                ax.plot(demo[0][:, 0], demo[0][:, 1 + d], color=GREY, lw=0.7)
            _components(ax, model, 0, d)
            ax.plot(log["time"], column, color=RED, lw=1.3)
            ax.set_ylabel(f"{label} {unit}".strip())
            ax.autoscale_view()
        for ax in axes:
            _phases(ax, aligned)
        axes[0].set_title("left palm in the bottle frame: demonstrations (grey), Gaussians, a new bottle (red)")
        axes[-1].set_xlabel("t, s (aligned)")
        paths.append(save(fig, out / name))
    return paths


def fig_5_6(out: Path, model, local_demos, log: dict, joints: list[str], aligned: AlignedDemonstrations) -> Path:
    """Waist pitch and yaw and the left shoulder pitch in the joint frame (Fig. 5.6)."""
    plt = pyplot()
    shown = ["waist_pitch_joint", "waist_yaw_joint", "left_shoulder_pitch_joint"]
    fig, axes = plt.subplots(len(shown), 1, figsize=(8, 6), sharex=True)
    frame = 1 if len(model.frames) > 1 else 0
    for ax, name in zip(axes, shown):
        d = joints.index(name)
        for demo in local_demos:
            ax.plot(demo[frame][:, 0], demo[frame][:, 1 + d], color=GREY, lw=0.7)
        _components(ax, model, frame, d)
        ax.plot(log["time"], log["q"][:, d], color=RED, lw=1.3)
        ax.set_ylabel(f"{name.replace('_joint', '')}, rad", fontsize=8)
        ax.autoscale_view()
    for ax in axes:
        _phases(ax, aligned)
    axes[0].set_title("joint frame: demonstrations (grey), Gaussians, reproduction (red)")
    axes[-1].set_xlabel("t, s (aligned)")
    return save(fig, out / "fig_5_6_joints.png")


def fig_5_7(out: Path, model, log: dict, joints: list[str], aligned: AlignedDemonstrations) -> Path:
    """The left shoulder pitch: each frame's candidate with its standard deviation, the
    product (the skill's reference) and the executed joint (Fig. 5.7)."""
    plt = pyplot()
    s = joints.index("left_shoulder_pitch_joint")
    fig, ax = plt.subplots(figsize=(8, 3.4))
    t = log["time"]
    for j, frame in enumerate(model.frames):
        mean, std = log["candidates"][:, j, s], np.sqrt(log["variances"][:, j, s])
        colour = FRAME_COLOURS[j % len(FRAME_COLOURS)]
        ax.fill_between(t, mean - std, mean + std, color=colour, alpha=0.2, lw=0)
        ax.plot(t, mean, color=colour, lw=1.0, label=f"{frame.name} frame candidate")
    ax.plot(t, log["reference"][:, s], color="k", lw=1.4, label="product (reference)")
    ax.plot(t, log["q"][:, s], color=BLUE, lw=0.9, ls="--", label="executed")
    _phases(ax, aligned)
    span = log["reference"][:, s]
    ax.set_ylim(span.min() - 0.4, span.max() + 0.4)
    ax.set_xlabel("t, s (aligned)")
    ax.set_ylabel("left shoulder pitch, rad")
    ax.legend(fontsize=7, loc="lower left")
    return save(fig, out / "fig_5_7_shoulder_candidates.png")


def fig_ablation(out: Path, logs: dict[str, dict], joints: list[str], aligned: AlignedDemonstrations) -> Path:
    """The left shoulder pitch executed by each model, over the demonstrations."""
    plt = pyplot()
    s = joints.index("left_shoulder_pitch_joint")
    column = aligned.joint_columns("left_shoulder_pitch_joint")
    fig, ax = plt.subplots(figsize=(8, 3.2))
    for demo in aligned.demos:
        ax.plot(demo.time, demo.q[:, column], color=GREY, lw=0.6)
    for (name, log), colour in zip(logs.items(), ("k", RED, BLUE)):
        ax.plot(log["time"], log["q"][:, s], color=colour, lw=1.2, label=name)
    _phases(ax, aligned)
    ax.set_xlabel("t, s (aligned)")
    ax.set_ylabel("left shoulder pitch, rad")
    ax.legend(fontsize=7)
    ax.set_title("ablation: P = 2 against one frame only (same new bottle)")
    return save(fig, out / "fig_ablation_shoulder.png")


def fig_null_space(out: Path, series: dict[str, dict[str, np.ndarray]], aligned: AlignedDemonstrations) -> Path:
    """The elbows' lateral positions and the palms' distance between the two runs of the
    null-space experiment."""
    plt = pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(8, 6.5), sharex=True)
    demo = series["demonstrations"]
    for k, side in enumerate(("left", "right")):
        for y in demo[f"{side}_elbow"]:
            axes[k].plot(demo["time"], y[:, 1], color=GREY, lw=0.6)
        for name, colour in (("null_space", RED), ("bottle_frame_only", BLUE)):
            run = series[name]
            axes[k].plot(run["time"], run[f"{side}_elbow"][:, 1], color=colour, lw=1.2, label=name)
        axes[k].set_ylabel(f"{side} elbow y, m")
        _phases(axes[k], aligned)
    axes[0].legend(fontsize=7)
    a, b = series["null_space"], series["bottle_frame_only"]
    for side, colour in (("left", "k"), ("right", "0.4")):
        gap = np.linalg.norm(a[f"{side}_palm"] - b[f"{side}_palm"], axis=1) * 1e3
        axes[2].plot(a["time"], gap, color=colour, lw=1.0, label=f"{side} palm")
    axes[2].set_ylabel("palms: run gap, mm")
    axes[2].legend(fontsize=7)
    _phases(axes[2], aligned)
    axes[-1].set_xlabel("t, s (aligned)")
    axes[0].set_title("(5.17): elbows in the palms' null space (red) against no elbow frame (blue)")
    return save(fig, out / "fig_null_space_elbows.png")
