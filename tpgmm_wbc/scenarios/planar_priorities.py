"""Soft weighting of strict hierarchies on the planar 3-link arm (thesis §6.3.4, Figs. 6.9, 6.10).

Two tasks on the arm's tool: "vertical position" (its height, the z row of a position task)
and "pointing down" (its rotation about the arm's axis, the y row of an orientation task with
the target tool x-axis along -z). Two candidate strict hierarchies: orientation first
(precision ``Gamma_orient = w_orient I_2``) and position first (``Gamma_pos = w_pos I_2``),
blended by the controller's QP as (6.6) is printed (``form="thesis"``:
``v = (sum_j A_j Gamma_j A_j^T + lambda I)^-1 sum_j A_j Gamma_j mu^(j)`` with each candidate's
projected mean ``mu^(j) = J_bar A_j mu``, (6.9); docs/method.md §6). The weights are swept
from ``(w_orient, w_pos) = (1, 0)`` to ``(0, 1)``; as in the thesis, the first pair starts from
``q_init = [pi/2+0.5, -1, -pi/2+0.5]`` and every further pair where the previous one ended
(continuation), in both sweeps:

* **conflict** (``z_ref`` = 0.8 m above the shoulder: pointing down the tool reaches at most
  0.6 m): the equilibrium moves from the orientation task (pointing down at 0.6 m, links 1-2
  straight up, link 3 down) to the position task (0.8 m, pointing 20 degrees below the
  horizontal). The (1, 0) configuration is a critical point of the height (its Jacobian is
  zero there), approached slowly (pair 0 is still moving after :data:`MAX_TICKS`), hence
  :data:`MONOTONE_TOLERANCE`. The same sweep is also run with ``form="joint"`` (the product
  of the candidates' joint-space Gaussians, the :class:`HierarchyTask` default): with
  continuation it never leaves that configuration (``joint_form`` in the metrics);
* **feasible** (``z_ref`` = 0.3 m): both errors stay negligible for every pair.

``run(out_dir)`` saves ``fig_6_9_conflict.png``, ``fig_6_10_feasible.png``, every tick of both
thesis-form sweeps (``runs/conflict.npz``, ``runs/feasible.npz``, :data:`RUN_KEYS`) and
``metrics.json`` (replacing the output folder once complete, :mod:`tpgmm_wbc.scenarios.outputs`)
and returns the numbers (also used by the tests).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..control import (
    ConfigurationLimit,
    Controller,
    HierarchyBlend,
    HierarchyTask,
    OrientationTask,
    PositionTask,
    SelectionTask,
    VelocityLimit,
)
from ..robots import load_robot
from .outputs import RunOutputs
from .progress import Progress
from .run_files import SAMPLES, TIME, key, write_runs

Q_INIT = np.array([np.pi / 2 + 0.5, -1.0, -np.pi / 2 + 0.5])
SHOULDER_HEIGHT = 1.3  # m, joint 1 above the floor (robots/planar_3link.yaml)
LINKS = (0.5, 0.4, 0.3)  # m
POINTING_DOWN = -np.pi / 2  # rad, tool angle in the x-z plane (0: along +x, +pi/2: up)
Z_CONFLICT, Z_FEASIBLE = 0.8, 0.3  # m above the shoulder

DT = 0.01  # s
GAIN = 5.0  # 1/s, both tasks
DAMPING = 1e-2  # lambda of the QP (rank-2 candidate weights on 3 joints)
PINV_DAMPING = 0.05  # damped pseudo-inverses inside the hierarchies (singularities)
MAX_TICKS = 4000  # per weight pair (40 s)
CONVERGED = 1e-8  # rad/s: a pair is done when |v| falls below this
FORM = "thesis"  # (6.6) as printed, with the candidates' projected means
#: m and rad: "monotone" allows the height (angle) to fall back by this much from one pair to
#: the next. Pair 0 approaches the singular links-straight-up configuration slowly: after
#: MAX_TICKS its height is still 1.3e-6 m below 0.6 m and rose 2e-5 m over its last 1000
#: ticks; the first pairs inherit that residual (their heights fall back by at most 3.8e-6 m).
MONOTONE_TOLERANCE = 1e-5


ARM = "arm's vertical plane (x, z)"
#: The arrays of ``runs/conflict.npz`` and ``runs/feasible.npz``: every controller tick of a
#: sweep, the weight pairs one after the other (each pair's ticks until it converged).
RUN_KEYS = {
    "time": {**TIME, "description": "ticks of the sweep so far times the tick DT (all weight pairs), s"},
    "pair": key((SAMPLES,), "index", "", "index of the weight pair of the tick"),
    "weights": key((SAMPLES, 2), "1", "", "(w_orient, w_pos) of the tick"),
    "q": key((SAMPLES, 3), "rad", "", "joints after the tick (integrated, kinematic)"),
    "velocity": key((SAMPLES, 3), "rad/s", "", "joint velocity commanded by the QP"),
    "tool_height": key((SAMPLES,), "m", ARM, "tool height above the shoulder (vertical position task)"),
    "tool_angle": key((SAMPLES,), "rad", ARM, "tool angle in the x-z plane, 0 along +x (pointing-down task)"),
}
RUN_SHAPES = {k: tuple(spec["shape"][1:]) for k, spec in RUN_KEYS.items()}


def weight_sweep(n: int = 41) -> np.ndarray:
    """(w_orient, w_pos) pairs from (1, 0) to (0, 1); w_pos = s^2 (denser near (1, 0), where
    the conflict's equilibrium moves fastest)."""
    s = np.linspace(0.0, 1.0, n) ** 2
    return np.column_stack([1.0 - s, s])


class PlanarPriorities:
    """The arm, its two tasks, the two candidate hierarchies (``form`` of
    :class:`HierarchyTask`) and the controller."""

    def __init__(self, form: str = FORM) -> None:
        self.robot = load_robot("planar_3link")
        position = PositionTask("tool", gain=GAIN)
        orientation = OrientationTask("tool", gain=GAIN)
        # tool x-axis along -z: a rotation of +pi/2 about world y (joints turn about -y)
        c, s = np.cos(-POINTING_DOWN), np.sin(-POINTING_DOWN)
        orientation.set_target(np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]))
        self.position, self.orientation = position, orientation
        vertical = SelectionTask(position, [2], name="vertical position")
        pointing = SelectionTask(orientation, [1], name="pointing down")
        self.candidates = [
            HierarchyTask(
                [pointing, vertical], precision=1.0, form=form, damping=PINV_DAMPING, name="orientation first"
            ),
            HierarchyTask([vertical, pointing], precision=0.0, form=form, damping=PINV_DAMPING, name="position first"),
        ]
        self.blend = HierarchyBlend(self.candidates)
        self.controller = Controller(
            self.robot, self.blend, [ConfigurationLimit(), VelocityLimit()], dt=DT, damping=DAMPING
        )
        self.tool = self.controller.model.frame("tool")

    def tool_state(self, q: np.ndarray) -> tuple[float, float]:
        """Tool height above the shoulder (m) and tool angle in the x-z plane (rad)."""
        model = self.controller.model
        model.update(q)
        rotation = model.frame_rotation(self.tool)
        return float(model.frame_position(self.tool)[2] - SHOULDER_HEIGHT), float(
            np.arctan2(rotation[2, 0], rotation[0, 0])
        )

    def converge(
        self,
        q: np.ndarray,
        weights: tuple[float, float],
        record: Callable[[np.ndarray, np.ndarray], None] | None = None,
    ) -> tuple[np.ndarray, dict]:
        """Run the blended controller at fixed weights until the velocity vanishes;
        ``record(q, v)`` is called after every tick with the new joints (3,) rad and the
        commanded velocity (3,) rad/s."""
        self.blend.set_weights(weights)
        limits = self.controller.model.limits
        worst_limit, ticks, speed = -np.inf, 0, np.inf
        statuses = set()
        for ticks in range(1, MAX_TICKS + 1):  # noqa: B007 - the count is reported after the loop
            result = self.controller.solve(q)
            statuses.add(result.status.value)
            q = self.controller.integrate(q, result.velocity)
            if record is not None:
                record(q, result.velocity)
            worst_limit = max(worst_limit, float((q - limits.upper).max()), float((limits.lower - q).max()))
            speed = float(np.abs(result.velocity).max())
            if speed < CONVERGED:
                break
        return q, {"ticks": ticks, "final_speed": speed, "limit_excess": worst_limit, "statuses": sorted(statuses)}

    def sweep(
        self,
        z_ref: float,
        weights: np.ndarray,
        restart: bool = False,
        progress: Callable[[float], None] | None = None,
    ) -> dict:
        """Equilibria along the weights; each pair starts where the previous one ended (the
        thesis's continuation; the first from q_init), or from q_init if ``restart``.
        ``progress`` is called with the fraction of the pairs done. The result's ``run`` holds
        every tick of the sweep (:data:`RUN_KEYS`)."""
        self.position.set_target([0.0, 0.0, SHOULDER_HEIGHT + z_ref])
        q = Q_INIT.copy()
        heights, angles, configurations, infos = [], [], [], []
        rows: dict[str, list] = {k: [] for k in RUN_KEYS}
        for index, pair in enumerate(weights):
            if restart:
                q = Q_INIT.copy()

            def record(q_tick: np.ndarray, velocity: np.ndarray, index: int = index, pair: np.ndarray = pair) -> None:
                height, angle = self.tool_state(q_tick)
                row = (len(rows["time"]) * DT + DT, index, pair, q_tick, velocity, height, angle)
                for name, value in zip(RUN_KEYS, row):
                    rows[name].append(value)

            q, info = self.converge(q, (float(pair[0]), float(pair[1])), record)
            z, angle = self.tool_state(q)
            heights.append(z)
            angles.append(angle)
            configurations.append(q.copy())
            infos.append(info)
            if progress is not None:
                progress(len(infos) / len(weights))
        return {
            "z_ref": z_ref,
            "weights": weights,
            "height": np.array(heights),
            "angle": np.array(angles),
            "q": np.array(configurations),
            "info": infos,
            "run": {k: np.array(v, dtype=float).reshape(len(v), *RUN_SHAPES[k]) for k, v in rows.items()},
        }


def _arm_points(q: np.ndarray) -> np.ndarray:
    """Joint and tool positions (4, 2) in the x-z plane, m above the shoulder."""
    angles = np.cumsum(q)
    steps = np.column_stack([np.cos(angles), np.sin(angles)]) * np.array(LINKS)[:, None]
    return np.vstack([np.zeros(2), np.cumsum(steps, axis=0)])


def _summary(result: dict) -> dict:
    z, angle = result["height"], result["angle"]
    infos = result["info"]
    return {
        "z_ref": result["z_ref"],
        "pairs": len(z),
        "height_first_last": [float(z[0]), float(z[-1])],
        "angle_first_last": [float(angle[0]), float(angle[-1])],
        "position_error_first_last": [float(abs(z[0] - result["z_ref"])), float(abs(z[-1] - result["z_ref"]))],
        "orientation_error_first_last": [float(abs(angle[0] - POINTING_DOWN)), float(abs(angle[-1] - POINTING_DOWN))],
        "max_position_error": float(np.abs(z - result["z_ref"]).max()),
        "max_orientation_error": float(np.abs(angle - POINTING_DOWN).max()),
        "largest_height_step": float(np.abs(np.diff(z)).max()),
        "largest_angle_step": float(np.abs(np.diff(angle)).max()),
        "largest_height_decrease": float(max(0.0, -np.diff(z).min())),
        "largest_angle_decrease": float(max(0.0, -np.diff(angle).min())),
        "height_monotone": bool((np.diff(z) >= -MONOTONE_TOLERANCE).all()),
        "angle_monotone": bool((np.diff(angle) >= -MONOTONE_TOLERANCE).all()),
        "monotone_tolerance": MONOTONE_TOLERANCE,
        "max_final_speed": float(max(i["final_speed"] for i in infos)),
        "max_ticks": int(max(i["ticks"] for i in infos)),
        "unconverged_pairs": [k for k, i in enumerate(infos) if i["final_speed"] >= CONVERGED],
        "joint_limit_excess": float(max(i["limit_excess"] for i in infos)),
        "statuses": sorted({s for i in infos for s in i["statuses"]}),
    }


def _plot_weights_axis(ax, weights: np.ndarray) -> None:
    ticks = np.linspace(0.0, 1.0, 5)
    ax.set_xticks(ticks)
    ax.set_xticklabels([f"({1 - t:.2g}, {t:.2g})" for t in ticks], fontsize=8)
    ax.set_xlabel("weights (w_orient, w_pos)")
    ax.set_xlim(0.0, 1.0)


def _draw_arm(ax, q: np.ndarray, color: str, label: str, width: float = 3.0, style: str = "-") -> None:
    points = _arm_points(q)
    ax.plot(points[:, 0], points[:, 1], style, marker="o", color=color, lw=width, ms=5, label=label)
    ax.annotate(
        "",
        xy=points[-1],
        xytext=points[-1] - 0.4 * (points[-1] - points[-2]),
        arrowprops={"arrowstyle": "->", "color": color, "lw": 1.5},
    )


def _arm_axes(ax, z_ref: float, title: str) -> None:
    ax.axhline(z_ref, color="red", ls="--", lw=1, label="height reference")
    ax.set_aspect("equal")
    ax.set_xlim(-0.7, 0.7)
    ax.set_ylim(-0.2, 1.25)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z above the shoulder (m)")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=7, loc="lower left")


def _figure_conflict(result: dict, joint: dict, path: Path) -> None:
    import matplotlib.pyplot as plt

    weights, z, angle = result["weights"], result["height"], result["angle"]
    fig = plt.figure(figsize=(12, 7.5))
    grid = fig.add_gridspec(2, 6)
    for column, index, start, start_label, color, title in (
        (0, 0, Q_INIT, "start: q_init", "tab:orange", "(1, 0): orientation first"),
        (2, -1, result["q"][-2], "start: previous pair", "tab:blue", "(0, 1): position first"),
    ):
        ax = fig.add_subplot(grid[0, column : column + 2])
        _draw_arm(ax, start, "0.7", start_label, width=2.0)
        _draw_arm(ax, result["q"][index], color, "end of the pair")
        _arm_axes(ax, result["z_ref"], title)
    ax = fig.add_subplot(grid[0, 4:])
    ax.plot(angle, z, "-", color="tab:blue", lw=2)
    ax.plot(angle, z, ".", color="tab:blue", ms=4)
    ax.plot([POINTING_DOWN], [result["z_ref"]], "o", color="red", ms=8, label="references")
    ax.annotate("(1, 0)", (angle[0], z[0]), textcoords="offset points", xytext=(8, -4), fontsize=8)
    ax.annotate("(0, 1)", (angle[-1], z[-1]), textcoords="offset points", xytext=(-30, -12), fontsize=8)
    ax.set_xlabel("tool angle (rad)")
    ax.set_ylabel("tool height (m)")
    ax.set_title("end-effector state as the weights vary", fontsize=10)
    ax.legend(fontsize=8)
    for columns, values, joint_values, reference, label, title in (
        (
            slice(0, 3),
            angle,
            joint["angle"],
            POINTING_DOWN,
            "tool angle (rad)",
            "orientation (reference: pointing down)",
        ),
        (slice(3, 6), z, joint["height"], result["z_ref"], "tool height (m)", "vertical position"),
    ):
        ax = fig.add_subplot(grid[1, columns])
        ax.plot(weights[:, 1], values, "-", color="tab:blue", lw=2, label="(6.6), projected means (thesis form)")
        ax.axhline(reference, color="red", lw=1, label="reference")
        ax.plot(weights[:, 1], joint_values, "o", color="tab:green", ms=3, zorder=3, label="joint form")
        ax.set_ylabel(label)
        ax.set_title(title, fontsize=10)
        ax.legend(fontsize=8)
        _plot_weights_axis(ax, weights)
    fig.suptitle(
        "Fig. 6.9 - conflicting tasks: (6.6), weights swept from (1, 0) to (0, 1), "
        "each pair starting where the previous one ended"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _figure_feasible(result: dict, path: Path) -> None:
    import matplotlib.pyplot as plt

    weights, z, angle = result["weights"], result["height"], result["angle"]
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.5))
    ax = axes[0, 0]
    _draw_arm(ax, Q_INIT, "0.7", "q_init", width=2.0)
    _draw_arm(ax, result["q"][-1], "tab:blue", "end of the sweep (every pair)")
    _arm_axes(ax, result["z_ref"], "both tasks fulfilled")
    ax = axes[0, 1]
    position_error = np.maximum(np.abs(z - result["z_ref"]), 1e-16)
    orientation_error = np.maximum(np.abs(angle - POINTING_DOWN), 1e-16)
    ax.semilogy(weights[:, 1], position_error, "-o", ms=3, label="|height error| (m)")
    ax.semilogy(weights[:, 1], orientation_error, "-s", ms=3, label="|angle error| (rad)")
    ax.set_title("tracking errors (log scale)")
    ax.legend(fontsize=8)
    _plot_weights_axis(ax, weights)
    ax = axes[1, 0]
    ax.plot(weights[:, 1], angle, "-", color="tab:blue", lw=2)
    ax.axhline(POINTING_DOWN, color="red", lw=1, ls="--")
    ax.set_ylim(POINTING_DOWN - 0.5, POINTING_DOWN + 0.5)
    ax.set_ylabel("tool angle (rad)")
    ax.set_title("orientation")
    _plot_weights_axis(ax, weights)
    ax = axes[1, 1]
    ax.plot(weights[:, 1], z, "-", color="tab:blue", lw=2)
    ax.axhline(result["z_ref"], color="red", lw=1, ls="--")
    ax.set_ylim(result["z_ref"] - 0.2, result["z_ref"] + 0.2)
    ax.set_ylabel("tool height (m)")
    ax.set_title("vertical position")
    _plot_weights_axis(ax, weights)
    fig.suptitle("Fig. 6.10 - both tasks achievable: (6.6), each weight pair starting where the previous one ended")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(
    out_dir: str | Path | None = "docs/controller", pairs: int = 41, plots: bool = True, progress: bool = True
) -> dict:
    """Both sweeps; save the two figures and ``metrics.json`` in ``out_dir`` (if ``plots``; no
    file at all otherwise, or with ``out_dir=None``); return the numbers. ``progress``: a bar on
    stderr if it is a terminal."""
    if not plots or out_dir is None:
        return _sweeps(pairs, progress)
    with RunOutputs(out_dir) as outputs:
        metrics = _sweeps(pairs, progress, outputs)
        outputs.commit(metrics)
    return metrics


def _sweeps(pairs: int, progress: bool, outputs: RunOutputs | None = None) -> dict:
    scenario = PlanarPriorities()
    weights = weight_sweep(pairs)
    stages = ["conflict (Fig. 6.9)", "feasible (Fig. 6.10)", "conflict, joint form"]
    with Progress(stages, enabled=progress) as bar:
        conflict = scenario.sweep(Z_CONFLICT, weights, progress=bar)
        bar.next()
        feasible = scenario.sweep(Z_FEASIBLE, weights, progress=bar)
        bar.next()
        joint = PlanarPriorities(form="joint").sweep(Z_CONFLICT, weights, progress=bar)
    conflict_summary, feasible_summary = _summary(conflict), _summary(feasible)
    metrics = {
        "form": FORM,
        "continuation": True,
        "max_ticks_per_pair": MAX_TICKS,
        "conflict": {
            **conflict_summary,
            # height non-decreasing and angle non-decreasing (from -pi/2 up), within the tolerance
            "monotone": conflict_summary["height_monotone"] and conflict_summary["angle_monotone"],
            "height_end_m": float(conflict["height"][-1]),
        },
        "feasible": {
            **feasible_summary,
            # the larger of the height error (m) and the angle error (rad) over every pair
            "max_error": max(feasible_summary["max_position_error"], feasible_summary["max_orientation_error"]),
        },
        "joint_form": {
            "form": "joint",
            "conflict": {
                **_summary(joint),
                "height_end_m": float(joint["height"][-1]),
                "heights": [float(v) for v in joint["height"]],
                "angles": [float(v) for v in joint["angle"]],
            },
        },
        "weights_w_pos": [float(w) for w in weights[:, 1]],
        "conflict_height": [float(v) for v in conflict["height"]],
        "conflict_angle": [float(v) for v in conflict["angle"]],
    }
    if outputs is not None:
        import matplotlib

        matplotlib.use("Agg")
        _figure_conflict(conflict, joint, outputs.path("fig_6_9_conflict.png"))
        _figure_feasible(feasible, outputs.path("fig_6_10_feasible.png"))
        metrics["figures"] = [outputs.final("fig_6_9_conflict.png"), outputs.final("fig_6_10_feasible.png")]
        metrics["runs"] = write_runs(
            outputs,
            {
                name: (
                    result["run"],
                    {
                        "scenario": "planar_priorities",
                        "experiment": name,
                        "robot": "planar_3link",
                        "base": "fixed",
                        "plant": "kinematic (integrated QP velocities)",
                        "dt_s": DT,
                        "z_ref_m": result["z_ref"],
                        "form": FORM,
                        "continuation": True,
                        "push": None,
                        "keys": RUN_KEYS,
                    },
                )
                for name, result in (("conflict", conflict), ("feasible", feasible))
            },
        )
    return metrics


def summary(metrics: dict) -> str:
    """The run's main numbers in a few lines; ``metrics.json`` has them all."""
    c, f, j = metrics["conflict"], metrics["feasible"], metrics["joint_form"]["conflict"]
    return "\n".join(
        [
            f"planar_priorities: {c['pairs']} weight pairs (w_orient, w_pos) from (1, 0) to (0, 1), planar 3-link arm, "
            "(6.6) with projected means, each pair from the previous one's end",
            f"conflict (z_ref {c['z_ref']:.1f} m, Fig. 6.9)  height {c['height_first_last'][0]:.3f} -> "
            f"{c['height_first_last'][1]:.3f} m, tool angle {c['angle_first_last'][0]:+.3f} -> "
            f"{c['angle_first_last'][1]:+.3f} rad; monotone (within {c['monotone_tolerance']:.0e}): "
            f"{'yes' if c['monotone'] else 'no'}",
            f"feasible (z_ref {f['z_ref']:.1f} m, Fig. 6.10)  largest errors {f['max_position_error']:.1e} m, "
            f"{f['max_orientation_error']:.1e} rad",
            f"conflict with the joint form (continuation): height {j['height_first_last'][0]:.3f} -> "
            f"{j['height_end_m']:.3f} m",
            f"joint limits exceeded by at most {max(c['joint_limit_excess'], f['joint_limit_excess']):.1e} rad; "
            f"QP statuses: {', '.join(sorted(set(c['statuses']) | set(f['statuses'])))}",
        ]
    )
