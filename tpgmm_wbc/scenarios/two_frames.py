"""A planar TP-GMM example: motions between two moving frames (thesis §3.4).

A scripted teacher draws a smooth path that leaves frame 1 along its x axis and reaches
frame 2 along its x axis (a cubic Hermite curve, so the path moves rigidly with its
frames). The TP-GMM learns it from a few demonstrations with ``xi = [t, x, y]``,
``A_j = blkdiag(1, R_j)``, ``b_j = [0, p_j]`` (3.57), and reproduces it for frame poses
it has not seen. Used by ``tpgmm-wbc run two_frames`` (the README's first example),
the tests and the benchmark.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..learning.demonstration import Dataset, Demonstration
from ..learning.task_parameters import TaskParameters
from ..learning.tpgmm import TPGMM
from .outputs import RunOutputs
from .run_files import SAMPLES, TIME, key, write_runs

PLANE = "world plane (x, y)"
#: The arrays of the run files ``runs/own_frames_<i>.npz`` (reproduction with demonstration
#: i's frames) and ``runs/new_frames_<i>.npz`` (new frame pair i); the frames' poses are in
#: the metadata (``frames``: position m, angle rad).
RUN_KEYS = {
    "time": {**TIME, "description": "the model's time input, s"},
    "position": key((SAMPLES, 2), "m", PLANE, "reproduced path: GMR mean of the frames' product"),
    "covariance": key((SAMPLES, 2, 2), "m^2", PLANE, "covariance of the reproduced path"),
    "demonstration": key((SAMPLES, 2), "m", PLANE, "own frames: the demonstrated path"),
    "teacher": key((SAMPLES, 2), "m", PLANE, "new frames: the teacher's path for these frames"),
    "per_frame_position": key((SAMPLES, 2), "m", PLANE, "new frames: GMR per frame, then their product"),
}


def _run_file(name: str, frames: dict[str, FramePose], arrays: dict[str, np.ndarray], n_components: int) -> tuple:
    """``(arrays, metadata)`` of one reproduction's run file (:data:`RUN_KEYS`)."""
    metadata = {
        "scenario": "two_frames",
        "experiment": name,
        "robot": None,
        "base": None,
        "n_components": n_components,
        "frames": {k: {"position": list(f.position), "angle": f.angle} for k, f in frames.items()},
        "push": None,
        "keys": {k: RUN_KEYS[k] for k in arrays},
    }
    return arrays, metadata


@dataclass(frozen=True)
class FramePose:
    """A planar frame: origin ``(2,)`` in metres and heading in radians."""

    position: tuple[float, float]
    angle: float

    def rotation(self) -> np.ndarray:
        c, s = np.cos(self.angle), np.sin(self.angle)
        return np.array([[c, -s], [s, c]])


def task_parameters(pose: FramePose, n_steps: int | None = None, name: str = "frame") -> TaskParameters:
    """``A = blkdiag(1, R)``, ``b = [0, p]`` (3.57), static or repeated over ``n_steps``."""
    A = np.eye(3)
    A[1:, 1:] = pose.rotation()
    b = np.array([0.0, *pose.position])
    pinv = A.T  # orthogonal
    if n_steps is not None:
        A, b, pinv = (np.repeat(x[None], n_steps, axis=0) for x in (A, b, pinv))
    return TaskParameters(A, b, pinv, name=name)


def teacher_path(start: FramePose, end: FramePose, t: np.ndarray, reach: float = 0.6, bulge: float = 0.0) -> np.ndarray:
    """The teacher's path ``(T, 2)`` at normalised times ``t in [0, 1]``.

    A cubic Hermite curve from ``start`` to ``end`` with tangents ``reach`` along each
    frame's x axis; ``bulge`` (metres, along start's y axis) adds demonstration-to-
    demonstration variability in the middle of the motion.
    """
    s = t[:, None]
    h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
    v_start = start.rotation() @ [reach, 0.0]
    v_end = end.rotation() @ [reach, 0.0]
    path = h00 * np.asarray(start.position) + h10 * v_start + h01 * np.asarray(end.position) + h11 * v_end
    return path + (16 * s**2 * (1 - s) ** 2) * (start.rotation() @ [0.0, bulge])


def random_pose(rng: np.random.Generator, around: tuple[float, float]) -> FramePose:
    position = np.asarray(around) + rng.uniform(-0.2, 0.2, 2)
    return FramePose((float(position[0]), float(position[1])), float(rng.uniform(-np.pi / 6, np.pi / 6)))


def make_demonstrations(n_demos: int = 8, n_steps: int = 200, duration: float = 2.0, seed: int = 0) -> Dataset:
    """``n_demos`` demonstrations of ``n_steps`` with random frame poses (seeded)."""
    rng = np.random.default_rng(seed)
    demos = []
    for _ in range(n_demos):
        start, end = random_pose(rng, (0.0, 0.0)), random_pose(rng, (1.0, 0.3))
        time = np.linspace(0.0, duration, n_steps)
        path = teacher_path(start, end, time / duration, bulge=rng.normal(0.0, 0.03))
        frames = [task_parameters(start, n_steps, "start"), task_parameters(end, n_steps, "end")]
        demos.append(
            Demonstration(
                time, np.column_stack([time, path]), frames, metadata={"start": start.__dict__, "end": end.__dict__}
            )
        )
    return Dataset(demos, {"teacher": "cubic Hermite between two frames", "units": "s, m"})


def run(out_dir: str | Path = "out/two_frames", n_components: int = 4, seed: int = 0) -> dict:
    """Learn from 8 demonstrations, reproduce for 3 new frame pairs, save a figure.

    Returns the metrics written to ``metrics.json``: the RMSE of the reproduction
    against each demonstration (own frames) and against the teacher (new frames); each
    reproduction's path is saved as ``runs/own_frames_<i>.npz`` or ``runs/new_frames_<i>.npz``
    (:data:`RUN_KEYS`). The
    files replace the output folder once complete (:mod:`tpgmm_wbc.scenarios.outputs`).
    """
    with RunOutputs(out_dir) as outputs:
        metrics = _run(outputs, n_components, seed)
        outputs.commit(metrics)
    return metrics


def _run(outputs: RunOutputs, n_components: int, seed: int) -> dict:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..learning.storage import save_dataset, save_model

    out = outputs.folder
    dataset = make_demonstrations(seed=seed)
    model = TPGMM.fit(dataset.local_data(), n_components, reg=1e-3)
    save_dataset(out / "demonstrations.npz", dataset)
    save_model(out / "model.npz", model)

    rng = np.random.default_rng(seed + 1)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.8))
    metrics = {
        "n_components": n_components,
        "em_iterations": model.fit_result.n_iter,
        "own_frames_rmse_m": [],
        "new_frames_rmse_m": [],
        "new_frames_per_frame_gmr_rmse_m": [],
    }
    runs = {}
    for i, demo in enumerate(dataset):
        result = model.regress([f for f in demo.frames], demo.time)
        poses = {k: FramePose(tuple(demo.metadata[k]["position"]), demo.metadata[k]["angle"]) for k in ("start", "end")}
        runs[f"own_frames_{i}"] = _run_file(
            f"own_frames_{i}",
            poses,
            {
                "time": demo.time,
                "position": result.mean,
                "covariance": result.covariance,
                "demonstration": demo.data[:, 1:],
            },
            n_components,
        )
        metrics["own_frames_rmse_m"].append(float(np.sqrt(np.mean(np.sum((result.mean - demo.data[:, 1:]) ** 2, 1)))))
        axes[0].plot(*demo.data[:, 1:].T, color="0.6", lw=2)
        axes[0].plot(*result.mean.T, "C0", lw=1)
    axes[0].set_title("demonstrations (grey) and reproductions with their frames (blue)")
    time = dataset[0].time
    for i in range(3):
        start, end = random_pose(rng, (0.0, 0.0)), random_pose(rng, (1.0, 0.3))
        frames = [task_parameters(start, name="start"), task_parameters(end, name="end")]
        result = model.regress(frames, time)
        per_frame = model.regress_per_frame(frames, time)
        truth = teacher_path(start, end, time / time[-1])
        runs[f"new_frames_{i}"] = _run_file(
            f"new_frames_{i}",
            {"start": start, "end": end},
            {
                "time": time,
                "position": result.mean,
                "covariance": result.covariance,
                "teacher": truth,
                "per_frame_position": per_frame.mean,
            },
            n_components,
        )
        metrics["new_frames_rmse_m"].append(float(np.sqrt(np.mean(np.sum((result.mean - truth) ** 2, 1)))))
        metrics["new_frames_per_frame_gmr_rmse_m"].append(
            float(np.sqrt(np.mean(np.sum((per_frame.mean - truth) ** 2, 1))))
        )
        axes[1].plot(*truth.T, color="0.6", lw=2, ls="--")
        axes[1].plot(*result.mean.T, f"C{i + 1}", lw=1.5)
        axes[1].plot(*per_frame.mean.T, f"C{i + 1}", lw=1, ls=":")
        std = np.sqrt(np.trace(result.covariance, axis1=1, axis2=2))
        for k in range(0, len(time), 20):
            axes[1].add_patch(plt.Circle(result.mean[k], std[k], color=f"C{i + 1}", alpha=0.15, lw=0))
        for pose in (start, end):
            origin, r = np.asarray(pose.position), pose.rotation()
            axes[1].annotate("", origin + 0.15 * r[:, 0], origin, arrowprops={"arrowstyle": "->", "color": "k"})
    axes[1].set_title("new frames: teacher (dashed), product then GMR (solid),\nGMR per frame then product (dotted)")
    for ax in axes:
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
    fig.tight_layout()
    try:
        fig.savefig(out / "two_frames.png", dpi=120)
    finally:
        plt.close(fig)
    metrics["figures"] = [outputs.final("two_frames.png")]
    metrics["runs"] = write_runs(outputs, runs)
    return metrics


def summary(metrics: dict) -> str:
    """The run's main numbers in a few lines; ``metrics.json`` has them all."""
    mm = {key: [1e3 * v for v in metrics[key]] for key in ("own_frames_rmse_m", "new_frames_rmse_m")}
    per_frame = [1e3 * v for v in metrics["new_frames_per_frame_gmr_rmse_m"]]
    return "\n".join(
        [
            f"two_frames: TP-GMM with K = {metrics['n_components']} ({metrics['em_iterations']} EM iterations), "
            f"{len(mm['own_frames_rmse_m'])} demonstrations",
            f"own frames   RMSE to the demonstrations {min(mm['own_frames_rmse_m']):.1f} to "
            f"{max(mm['own_frames_rmse_m']):.1f} mm",
            "new frames   RMSE to the teacher " + ", ".join(f"{v:.1f}" for v in mm["new_frames_rmse_m"]) + " mm "
            "(GMR per frame then product: " + ", ".join(f"{v:.1f}" for v in per_frame) + " mm)",
        ]
    )
