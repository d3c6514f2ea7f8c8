"""The Viser server of a replayed run: the robot (mjviser), the layers, playback, plots, metrics.

:class:`ViewerApp` draws the run's robot with :class:`mjviser.ViserMujocoScene` (its bodies
posed from :class:`.replay.Replay`), adds the :mod:`.layers` with one checkbox each, a
playback panel (play / pause, a time slider to scrub, a speed choice), a time plot of a
chosen quantity (:mod:`.plots`) and a panel of the run's metrics; :meth:`ViewerApp.serve`
advances the time while playing until interrupted.
"""

from __future__ import annotations

import errno
import importlib
import socket
import threading
import time
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..robots import Robot
from .demonstrations import demonstrated_paths
from .errors import MissingExtraError, PortInUseError
from .ghost import GhostRobot
from .layers import (
    N_STD,
    AttractorLayer,
    BroomLayer,
    DemonstrationLayer,
    FrameLayer,
    Layer,
    ObjectLayer,
    PathLayer,
    TargetsLayer,
)
from .plots import CURSOR_SCALE, CURSOR_SERIES, STROKES, plot_data, plottable, with_cursor
from .replay import Replay
from .scene import area_frame, fixed_targets, hands_of, objects_of, robot_of
from .source import RunSource

LOCAL = "127.0.0.1"
SPEEDS = ("0.1x", "0.25x", "0.5x", "1x", "2x", "4x")
RENDER_RATE = 30.0  # Hz, of the playback loop
CURSOR_RATE = 5.0  # Hz: the plot cursor's moves while playing (each resends the plot's data)
MAX_METRICS = 60  # lines of the metrics panel


def require_extra() -> tuple[Any, Any]:
    """The ``viser`` and ``mjviser`` modules, or :class:`MissingExtraError`."""
    modules = []
    for name in ("viser", "mjviser"):
        try:
            modules.append(importlib.import_module(name))
        except ImportError:
            raise MissingExtraError(name) from None
    return modules[0], modules[1]


def check_port(host: str, port: int) -> None:
    """Raise :class:`PortInUseError` if ``(host, port)`` cannot be bound (Viser would quietly
    take the next free port instead)."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as the server binds
        try:
            probe.bind((host, port))
        except OSError as exc:
            if exc.errno in (errno.EADDRINUSE, errno.EACCES):
                raise PortInUseError(host, port, exc.strerror or str(exc)) from None
            raise


def metrics_lines(metrics: Mapping, experiment: str, limit: int = MAX_METRICS) -> list[str]:
    """The metrics of a run's experiment as ``key: value`` lines (nested keys joined by
    ``.``; lists shortened): the section named by the longest prefix of ``experiment``
    (``perturb_P1`` -> ``perturb``), else the scalars of the top level."""
    parts = experiment.split("_")
    prefixes = ["_".join(parts[:n]) for n in range(len(parts), 0, -1)]
    section = next((p for p in prefixes if isinstance(metrics.get(p), Mapping)), None)
    lines: list[str] = []

    def walk(value: object, name: str) -> None:
        if len(lines) >= limit:
            return
        if isinstance(value, Mapping):
            for k, v in value.items():
                walk(v, f"{name}.{k}" if name else str(k))
        elif isinstance(value, float):
            lines.append(f"{name}: {value:.4g}")
        elif isinstance(value, (list, tuple)):
            if len(value) <= 4 and all(isinstance(v, (int, float)) for v in value):
                lines.append(f"{name}: [{', '.join(f'{v:.4g}' for v in value)}]")
        elif isinstance(value, (int, str, bool)) or value is None:
            lines.append(f"{name}: {value}")

    if section is not None:
        walk(metrics[section], section)
    else:
        walk({k: v for k, v in metrics.items() if not isinstance(v, (Mapping, list))}, "")
    return lines[:limit]


class ViewerApp:
    """A run replayed on a Viser server.

    Args:
        source: the run; robot: its robot (:func:`.scene.robot_of`).
        host, port: where to serve (``check_port`` first).
        ghost: a second run drawn as a ghost (:mod:`.ghost`) on the first run's clock, and
            ghost_robot its robot (default: :func:`.scene.robot_of` of it).
    """

    def __init__(
        self,
        source: RunSource,
        robot: Robot,
        host: str = LOCAL,
        port: int = 8080,
        ghost: RunSource | None = None,
        ghost_robot: Robot | None = None,
    ):
        viser, mjviser = require_extra()
        self.source, self.robot = source, robot
        self.replay = Replay(robot, source)
        self.ghost = ghost
        self.ghost_replay = None
        if ghost is not None:
            self.ghost_replay = Replay(ghost_robot or robot_of(ghost), ghost)
        check_port(host, port)
        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        if self.server.get_port() != port:  # taken between the check and the bind
            self.server.stop()
            raise PortInUseError(host, port, "taken while starting")
        self.port = port
        self._lock = threading.RLock()
        try:
            self.scene = mjviser.ViserMujocoScene(self.server, robot.mj_model, num_envs=1)
            self.scene.camera_tracking_enabled = False  # the layers are drawn in world coordinates
            self._shown_groups = list(self.scene.geom_groups_visible)
            self.layers = self._layers()
            self.ghost_layers = self._ghost_layers()
            self.playing = True
            self.t = float(self.replay.time[0])
            self._gui()
            self._camera()
            self.render(0)
        except BaseException:  # an error or Ctrl-C while building: no server left behind
            self.server.stop()
            raise

    # -- building -------------------------------------------------------------------------

    def _layers(self) -> list[Layer]:
        scene, arrays, metadata = self.server.scene, self.source.arrays, self.source.metadata
        layers: list[Layer] = []
        hands = hands_of(self.source)
        for hand in hands:
            if hand.attractor is not None:
                layers.append(AttractorLayer(scene, hand, arrays))
        for hand in hands:
            layers.append(PathLayer(scene, hand, arrays))
        demonstrated = demonstrated_paths(self.source)
        if demonstrated is not None:
            layers.append(DemonstrationLayer(scene, demonstrated.paths, demonstrated.frame))
        area = area_frame(metadata)
        if area is not None:
            layers.append(FrameLayer(scene, "area", "sweep area (frame)", area[0], area[1], area[2]))
        targets = fixed_targets(metadata)
        if targets:
            layers.append(TargetsLayer(scene, targets))
        for name, position, orientation in objects_of(self.source):
            layers.append(ObjectLayer(scene, name, arrays[position], arrays[orientation]))
        broom = metadata.get("scene", {}).get("broom") if isinstance(metadata.get("scene"), Mapping) else None
        pivot = next((h for h in hands if broom and h.frame == broom.get("pivot")), None)
        if broom and pivot is not None and broom.get("head") in arrays:
            layers.append(BroomLayer(scene, arrays[pivot.position], arrays[broom["head"]]))
        return layers

    def _ghost_layers(self) -> list[Layer]:
        """The ghost run's robot, attractors (with their ellipsoids) and hand paths (none without a ghost)."""
        if self.ghost is None:
            return []
        scene, arrays, hands = self.server.scene, self.ghost.arrays, hands_of(self.ghost)
        attractors = [AttractorLayer(scene, hand, arrays, ghost=True) for hand in hands if hand.attractor is not None]
        paths = [PathLayer(scene, hand, arrays, ghost=True) for hand in hands]
        return [GhostRobot(scene, self.ghost_replay), *attractors, *paths]

    def _gui(self) -> None:
        gui, replay = self.server.gui, self.replay
        meta = self.source.metadata
        title = f"**{meta.get('scenario')}** / {self.source.name} — {self.robot.name} ({self.robot.base_mode} base)"
        if self.ghost is not None:
            title += f"; ghost: {self.ghost.name} — {self.ghost_replay.robot.name}"
        gui.add_markdown(title)
        with gui.add_folder("Playback"):
            self.play_button = gui.add_button("Pause")
            self.slider = gui.add_slider(
                "time (s)",
                min=float(replay.time[0]),
                max=float(replay.time[-1]),
                step=float(np.median(np.diff(replay.time))) if len(replay) > 1 else 0.01,
                initial_value=float(replay.time[0]),
            )
            self.speed = gui.add_dropdown("speed", SPEEDS, initial_value="1x")
            self.play_button.on_click(lambda _: self.toggle())
            self.slider.on_update(lambda _: self._scrubbed())
        with gui.add_folder("Layers"):
            robot = gui.add_checkbox("robot", initial_value=True)
            robot.on_update(lambda event: self.show_robot(event.target.value))
            for layer in self.layers + self.ghost_layers:
                box = gui.add_checkbox(layer.label, initial_value=True)
                box.on_update(lambda event, layer=layer: setattr(layer, "visible", event.target.value))
            attractors = self.layers + self.ghost_layers
            if any(isinstance(layer, AttractorLayer) and layer.ellipsoid is not None for layer in attractors):
                # about a centimetre at 2 std: inside the hand's mesh; larger to see its shape
                size = gui.add_slider("ellipsoid (std)", min=1.0, max=10.0, step=0.5, initial_value=N_STD)
                size.on_update(lambda _: self._ellipsoid_size(float(size.value)))
        self._plot_gui()
        lines = metrics_lines(self.source.metrics, str(meta.get("experiment", self.source.name)))
        if lines:
            with gui.add_folder("Metrics", expand_by_default=False):
                gui.add_markdown("\n".join(f"- `{line}`" for line in lines))

    def _plot_gui(self) -> None:
        """A time plot of a chosen quantity of the run (:mod:`.plots`)."""
        gui, arrays = self.server.gui, self.source.arrays
        keys = plottable(arrays)
        if not keys:
            return
        self.plot_folder = gui.add_folder("Plot", expand_by_default=False)
        with self.plot_folder:
            choice = gui.add_dropdown("quantity", tuple(keys), initial_value=keys[0])
        self.plot = None
        self.show_plot(keys[0])
        choice.on_update(lambda _: self.show_plot(str(choice.value)))

    def show_plot(self, name: str) -> None:
        """Plot ``name``'s columns over the run's time (replacing the plot shown), with a
        cursor at the replayed time (:func:`.plots.with_cursor`)."""
        data, labels = plot_data(self.source.arrays, name)
        series = (
            ({"label": "t (s)"},)
            + tuple(
                {"label": label, "stroke": STROKES[j % len(STROKES)], "width": 1.5} for j, label in enumerate(labels)
            )
            + (CURSOR_SERIES,)
        )
        with self._lock:
            if self.plot is not None:
                self.plot.remove()
            self._plot_data = data
            with self.plot_folder:
                self.plot = self.server.gui.add_uplot(
                    with_cursor(data, self.t), series, scales=CURSOR_SCALE, aspect=1.5
                )
            self._cursor_wall = time.perf_counter()

    def _move_cursor(self, force: bool) -> None:
        """The plot's cursor to the replayed time; while playing at most :data:`CURSOR_RATE`
        times a second (each move sends the plot's data again)."""
        if getattr(self, "plot", None) is None:
            return
        now = time.perf_counter()
        if force or now - self._cursor_wall >= 1.0 / CURSOR_RATE:
            self.plot.data = with_cursor(self._plot_data, self.t)
            self._cursor_wall = now

    def _camera(self) -> None:
        """Look at the robot's bodies' mean position (frame 0) from its front left, about 2.4 m away."""
        data = self.replay.update(0)
        ids = [i for i in self.robot.mj_body_ids if i > 0]
        center = data.xpos[ids].mean(axis=0) if ids else np.zeros(3)
        self.server.initial_camera.look_at = tuple(center)
        self.server.initial_camera.position = tuple(center + np.array([2.0, 1.2, 0.6]))
        self.server.initial_camera.up = (0.0, 0.0, 1.0)

    # -- playback -------------------------------------------------------------------------

    def toggle(self) -> None:
        """Play or pause."""
        with self._lock:
            self.playing = not self.playing
            self.play_button.label = "Pause" if self.playing else "Play"

    def _scrubbed(self) -> None:
        with self._lock:
            if abs(float(self.slider.value) - self.t) < 0.5 * self.slider.step:
                return  # the playback's own update (step), already rendered
            self.t = float(self.slider.value)
            self.render(self.replay.index_at(self.t))
            self._move_cursor(force=True)

    def show_robot(self, visible: bool) -> None:
        """Show or hide the robot's meshes (the ellipsoids, about a centimetre across at 2 std,
        sit inside the hands); mjviser rebuilds its handles with the geom groups switched."""
        with self._lock:
            groups = self.scene.geom_groups_visible
            groups[:] = self._shown_groups if visible else [False] * len(groups)
            self.scene.rebuild_visual_handles()
            self.render(self.replay.index_at(self.t))

    def _ellipsoid_size(self, n_std: float) -> None:
        with self._lock:
            for layer in self.layers + self.ghost_layers:
                if isinstance(layer, AttractorLayer):
                    layer.n_std = n_std
            self.render(self.replay.index_at(self.t))

    def render(self, i: int) -> None:
        """Pose the robot and the layers at frame ``i``."""
        with self._lock, self.server.atomic():
            self.scene.update_from_mjdata(self.replay.update(i))
            for layer in self.layers:
                layer.update(i)
            if self.ghost_replay is not None:  # on the first run's clock, held past its end
                j = self.ghost_replay.index_at(float(self.replay.time[i]))
                for layer in self.ghost_layers:
                    layer.update(j)

    def step(self, elapsed: float) -> None:
        """Advance the playback clock by ``elapsed`` s of wall time times the speed (looping)."""
        with self._lock:
            if not self.playing or len(self.replay) < 2:
                return
            t0, t1 = float(self.replay.time[0]), float(self.replay.time[-1])
            t = self.t + elapsed * float(self.speed.value.rstrip("x"))
            self.t = t0 + (t - t0) % (t1 - t0) if t > t1 else t
            self.slider.value = self.t
            self.render(self.replay.index_at(self.t))
            self._move_cursor(force=False)

    def serve(self, stop: threading.Event | None = None) -> None:
        """Play until ``stop`` is set or KeyboardInterrupt; the server is stopped either way."""
        stop = stop or threading.Event()
        last = time.perf_counter()
        try:
            while not stop.wait(1.0 / RENDER_RATE):
                now = time.perf_counter()
                self.step(now - last)
                last = now
        finally:
            self.server.stop()


__all__ = ["LOCAL", "SPEEDS", "ViewerApp", "check_port", "metrics_lines", "require_extra"]
