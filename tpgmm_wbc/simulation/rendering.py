"""Offscreen rendering of a simulation to PNG images and MP4 videos.

Headless machines render with ``MUJOCO_GL=egl`` (set before ``mujoco`` is imported).
Frames come from ``mujoco.Renderer``; PNGs are written with Pillow (a dependency of
matplotlib); MP4s are encoded by an ``ffmpeg`` executable, from the PATH or from the
``imageio-ffmpeg`` package when it is installed.
"""

from __future__ import annotations

import shutil
import subprocess
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np
from PIL import Image

from ..checks import check_positive
from ..errors import InputError, TpgmmWbcError
from ..robots import UnknownFrameError
from .simulator import Simulator


class VideoEncoderUnavailableError(TpgmmWbcError, RuntimeError):
    """No ffmpeg executable: install ffmpeg (``apt-get install ffmpeg``) or ``pip install imageio-ffmpeg``."""


def find_ffmpeg() -> str | None:
    """Path of an ffmpeg executable, or None."""
    found = shutil.which("ffmpeg")
    if found:
        return found
    try:
        import imageio_ffmpeg  # optional
    except ImportError:
        return None
    return imageio_ffmpeg.get_ffmpeg_exe()


class SceneRenderer:
    """Renders a simulator's current state from a named camera or a free view.

    Args:
        sim: the simulator.
        width, height: pixels (at most the model's offscreen buffer, 1280 x 960).
        camera: a camera of the model (default ``"overview"``, placed from the robot
            definition's ``view``), or None for a free camera set with :meth:`look_at`.

    Attributes:
        overlays: callables ``f(scene)`` run on every frame's :class:`mujoco.MjvScene`
            after ``mjv_updateScene`` and before rendering, to add decorative geoms (see
            :mod:`tpgmm_wbc.simulation.overlays`; world frame; the scene's ``maxgeom``
            bounds them).
    """

    def __init__(self, sim: Simulator, width: int = 960, height: int = 720, camera: str | None = "overview"):
        model = sim.model
        if not (0 < width <= model.vis.global_.offwidth and 0 < height <= model.vis.global_.offheight):
            raise InputError(
                "width, height",
                f"at most {model.vis.global_.offwidth} x {model.vis.global_.offheight}",
                f"{width} x {height}",
            )
        if camera is not None and mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera) < 0:
            raise UnknownFrameError(camera, [model.camera(i).name for i in range(model.ncam)], kind="camera")
        self.sim = sim
        self.camera: str | mujoco.MjvCamera = camera if camera is not None else mujoco.MjvCamera()
        self._renderer = mujoco.Renderer(model, height=height, width=width)
        self.overlays: list[Callable[[mujoco.MjvScene], None]] = []

    def look_at(self, lookat: tuple[float, float, float], distance: float, azimuth: float, elevation: float) -> None:
        """Use a free camera looking at ``lookat`` (m) from ``distance`` (m), angles in degrees."""
        camera = mujoco.MjvCamera()
        camera.lookat[:] = lookat
        camera.distance = check_positive(distance, "distance")
        camera.azimuth, camera.elevation = azimuth, elevation
        self.camera = camera

    def render(self) -> np.ndarray:
        """The current state as an RGB image (height, width, 3), uint8."""
        self._renderer.update_scene(self.sim.data, camera=self.camera)
        for overlay in self.overlays:
            overlay(self._renderer.scene)
        return self._renderer.render().copy()

    def save_png(self, path: str | Path) -> Path:
        """Render and write a PNG; returns its path."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        Image.fromarray(self.render()).save(path)
        return path

    def close(self) -> None:
        self._renderer.close()

    def __enter__(self) -> SceneRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class VideoWriter:
    """Streams rendered frames to an H.264 MP4 through ffmpeg.

    Attach it to a simulator (``sim.observers.append(writer)``) to grab a frame every
    ``1 / fps`` s of simulation time, or call :meth:`add_frame` yourself; :meth:`close` ends
    the file. A reset of the simulator (its clock going back) restarts the frame clock, so
    one writer may span several runs.

    Raises:
        VideoEncoderUnavailableError: no ffmpeg executable.
    """

    def __init__(self, renderer: SceneRenderer, path: str | Path, fps: float = 30.0):
        executable = find_ffmpeg()
        if executable is None:
            raise VideoEncoderUnavailableError(
                "MP4 needs ffmpeg: install it (apt-get install ffmpeg) or pip install imageio-ffmpeg"
            )
        self.renderer = renderer
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.fps = check_positive(fps, "fps")
        self.frames = 0
        self._next_time = renderer.sim.time
        height, width = renderer._renderer.height, renderer._renderer.width
        self._process = subprocess.Popen(
            [
                executable,
                "-y",
                "-loglevel",
                "error",
                "-f",
                "rawvideo",
                "-pix_fmt",
                "rgb24",
                "-s",
                f"{width}x{height}",
                "-r",
                f"{self.fps}",
                "-i",
                "-",
                "-an",
                "-vcodec",
                "libx264",
                "-pix_fmt",
                "yuv420p",
                str(self.path),
            ],
            stdin=subprocess.PIPE,
            stderr=subprocess.PIPE,
        )

    def __call__(self, sim: Simulator) -> None:
        if sim.time + 1e-9 < self._next_time - 1.0 / self.fps:
            self._next_time = sim.time  # the simulator was reset (time 0): follow its new clock
        if sim.time + 1e-9 >= self._next_time:
            self.add_frame()
            self._next_time += 1.0 / self.fps

    def add_frame(self) -> None:
        """Render the current state and append it to the video."""
        assert self._process.stdin is not None
        self._process.stdin.write(self.renderer.render().tobytes())
        self.frames += 1

    def close(self) -> Path:
        """Finish encoding; returns the MP4's path."""
        if self in self.renderer.sim.observers:
            self.renderer.sim.observers.remove(self)
        assert self._process.stdin is not None
        self._process.stdin.close()
        error = self._process.stderr.read().decode() if self._process.stderr else ""
        if self._process.wait() != 0:
            raise VideoEncoderUnavailableError(f"ffmpeg failed to encode {self.path}: {error.strip()}")
        return self.path
