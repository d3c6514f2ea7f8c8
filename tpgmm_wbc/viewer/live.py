"""Live: a running simulation in the viewer (``tpgmm-wbc run sweeping reproduce --view``).

:class:`LiveView` starts the Viser server first (the URL is printed before the long
demonstrations and learning), and its :meth:`LiveView.observe` is the scenario's per-tick
hook (``observer(sim, skill)``, :func:`tpgmm_wbc.scenarios.sweeping.reproduction.run`): on
the first tick it draws the simulation's own MuJoCo model (robot and scene: the broom, the
area), then after every tick it records the joint state and, at most :data:`RATE` times a
second of wall time and within a :data:`BUDGET` of it, poses the scene from the simulation's
data and moves each hand's attractor and its covariance ellipsoid (the skill's last command,
:func:`.layers.ellipsoid`).
After the run the server keeps serving the last state until Ctrl-C (:meth:`LiveView.serve`).
"""

from __future__ import annotations

import copy
import threading
import time

import numpy as np

from .layers import ATTRACTOR_RADIUS, COLORS, COMMANDED, ELLIPSOID_OPACITY, N_STD, shell_pose
from .server import LOCAL, check_port, require_extra

RATE = 30.0  # Hz of wall time: the scene's updates while the simulation runs, at most
#: The largest share of the simulation's wall time the redraws may take. A redraw costs
#: 5-6 ms here with no browser and about 14 ms with one on the same machine (Talos and the
#: broom, `benchmarks/bench_live.py`), 17-42 % of the run at 30 Hz: after a redraw of d s the
#: next waits at least d (1 - BUDGET) / BUDGET s.
BUDGET = 0.2


class LiveView:
    """A Viser server showing a simulation as it runs.

    Args:
        host, port: where to serve (``check_port`` first).
        title: the panel's first line.
        keep: keep every tick's joint state in :attr:`states` (for the tests).

    Raises:
        MissingExtraError: viser or mjviser is not installed; PortInUseError: ``port`` is taken.
    """

    def __init__(self, host: str = LOCAL, port: int = 8080, title: str = "live", keep: bool = False):
        viser, _ = require_extra()
        check_port(host, port)
        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self.host, self.port = host, port
        self.scene = None
        self.ticks = 0
        self.states: list[np.ndarray] = []
        self.keep = keep
        self._next = -np.inf  # wall time (clock) of the next allowed redraw
        self.redraws = 0
        self.clock = time.perf_counter  # s; replaceable (the tests' own clock)
        self._lock = threading.Lock()
        self.title = title
        self.status = self.server.gui.add_markdown(f"**{title}**: waiting for the simulation")
        self.attractors: dict[str, tuple[object, object]] = {}
        self._sim = self._skill = None
        self._model = None  # the simulation model the scene was built from

    @property
    def url(self) -> str:
        return f"http://{'127.0.0.1' if self.host in ('0.0.0.0', '::') else self.host}:{self.port}/"

    def _needs_scene(self, sim) -> bool:
        """Whether ``sim`` needs a scene built: the first, or a simulation of another model."""
        return self.scene is None or sim.model is not self._model

    def _build(self, sim) -> None:
        from mjviser import ViserMujocoScene

        if self.scene is not None:  # a new simulation (the next robot of a scenario): a new scene
            self.server.scene.reset()
            self.attractors.clear()
        self._model = sim.model
        # a copy: mjviser rescales the model's visual options, the simulation's are left alone
        self.scene = ViserMujocoScene(self.server, copy.copy(sim.model), num_envs=1)
        self.scene.camera_tracking_enabled = False
        self.server.initial_camera.look_at = (0.5, 0.0, 0.8)
        self.server.initial_camera.position = (2.5, 1.2, 1.4)
        self.server.initial_camera.up = (0.0, 0.0, 1.0)

    def _attractor(self, side: str) -> tuple[object, object]:
        if side not in self.attractors:
            scene = self.server.scene
            point = scene.add_icosphere(f"/live/{side}/point", radius=ATTRACTOR_RADIUS, color=COMMANDED)
            shell = scene.add_icosphere(
                f"/live/{side}/ellipsoid",
                radius=1.0,
                color=COLORS.get(side, COMMANDED),
                opacity=ELLIPSOID_OPACITY,
                cast_shadow=False,
            )
            self.attractors[side] = (point, shell)
        return self.attractors[side]

    def observe(self, sim, skill=None) -> None:
        """The per-tick hook: keep the joint state; redraw at most :data:`RATE` times a second
        and with the redraws at most :data:`BUDGET` of the wall time (those that build a scene,
        the first of each simulation model, excepted)."""
        with self._lock:
            self.ticks += 1
            self._sim, self._skill = sim, skill
            if self.keep:
                self.states.append(sim.robot_state()[0].copy())
            start = self.clock()
            if start < self._next:
                return
            builds = self._needs_scene(sim)
            self.draw(sim, skill)
            self.redraws += 1
            end = self.clock()
            cost = 0.0 if builds else end - start
            self._next = max(start + 1.0 / RATE, end + cost * (1.0 - BUDGET) / BUDGET)

    def draw(self, sim, skill=None) -> None:
        """Pose the scene from ``sim``'s data and the attractors from the skill's last command
        (a skill without per-hand commands, e.g. the shaking's configuration-space one: none);
        a simulation of another model than the last (the next run) rebuilds the scene."""
        if self._needs_scene(sim):
            self._build(sim)
        with self.server.atomic():
            self.scene.update_from_mjdata(sim.data)
            last = getattr(skill, "last", None)
            last = last if isinstance(last, dict) else {}
            for side in ("left", "right"):
                command = last.get(side)
                if command is None:
                    continue
                point, shell = self._attractor(side)
                target = command.target
                point.position = shell.position = np.asarray(target.position, float)
                if target.position_covariance is not None:
                    shell.scale, shell.wxyz = shell_pose(target.position_covariance, N_STD)
            self.status.content = f"**{self.title}**: simulated t = {sim.time:.2f} s, tick {self.ticks}"

    def serve(self, stop: threading.Event) -> None:
        """Keep serving the last state until ``stop`` is set; then stop the server."""
        try:
            if self._sim is not None:  # the last tick, which the rate limit may have skipped
                with self._lock:
                    self.draw(self._sim, self._skill)
            while not stop.wait(0.2):
                pass
        finally:
            self.close()

    def close(self) -> None:
        self.server.stop()


__all__ = ["BUDGET", "LiveView", "RATE"]
