"""The overlays drawn over a replayed run, each one switchable (a GUI checkbox).

* :class:`AttractorLayer`: a hand's attractor (or target) at the current frame, a small
  sphere, and, when recorded, its position covariance ``Sigma`` (3, 3) m² as the ellipsoid
  of ``n_std`` standard deviations (:func:`ellipsoid`): the learned precision ``Sigma^-1``
  is the hand position task's weight (``docs/method.md``, the QP's weighted tasks);
* :class:`PathLayer`: a hand's executed path and its commanded one (the attractor's), the
  whole run as line segments;
* :class:`DemonstrationLayer`: the skill's demonstrated hand paths in the run's task frame;
* :class:`FrameLayer`: a task frame recorded in the metadata (the sweep area, its outline);
* :class:`TargetsLayer`: fixed targets recorded in the metadata (the priorities' hand targets);
* :class:`ObjectLayer`: a recorded object's moving frame (the shaking scenario's bottle);
* :class:`BroomLayer`: the broom's handle from the pivot hand to the recorded head.

A layer gets the Viser server's ``scene`` API (no import of Viser here) and the run's
arrays; :meth:`Layer.update` moves it to a frame, ``visible`` switches it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ..errors import InputError
from ..geometry import quaternion as quat
from .scene import Hand

N_STD = 2.0  # the ellipsoids' half-axes, in standard deviations
MAX_SEGMENTS = 2000  # a path's segments drawn (the run is subsampled beyond)
COLORS = {"left": (40, 110, 230), "right": (230, 60, 50)}
COMMANDED = (220, 30, 200)  # magenta: Talos's grippers are orange
ATTRACTOR_RADIUS = 0.003  # m (smaller than the ellipsoids, about a centimetre)
MIN_AXIS = 1e-5  # m: a flat ellipsoid keeps a drawable thickness
ELLIPSOID_OPACITY = 0.35
GHOST_ELLIPSOID_OPACITY = 0.18  # the ghost's: fainter than the first run's
GHOST_PALE = 0.5  # the ghost's colours, this share of the way to white (:func:`pale`)


def ellipsoid(covariance: np.ndarray, n_std: float = N_STD) -> tuple[np.ndarray, np.ndarray]:
    """The ellipsoid ``{x : x^T Sigma^-1 x <= n_std^2}`` of a covariance (3, 3): half-axes
    (3,) (``n_std`` times the square roots of the eigenvalues, m for a covariance in m²) and
    the orientation ``(w, x, y, z)`` of its axes (the eigenvectors, a right-handed frame).

    Raises:
        InputError: ``covariance`` is not a finite symmetric (3, 3) matrix with
            eigenvalues >= 0 (within rounding).
    """
    sigma = np.asarray(covariance, dtype=float)
    if sigma.shape != (3, 3) or not np.isfinite(sigma).all() or not np.allclose(sigma, sigma.T, atol=1e-12):
        raise InputError("covariance", "a finite symmetric (3, 3) matrix", f"shape {sigma.shape}")
    values, vectors = np.linalg.eigh(0.5 * (sigma + sigma.T))
    if values[0] < -1e-12 * max(1.0, values[-1]):
        raise InputError("covariance", "eigenvalues >= 0", f"{values[0]:.3g}")
    if np.linalg.det(vectors) < 0:  # eigh's basis may be left-handed
        vectors[:, 0] = -vectors[:, 0]
    return n_std * np.sqrt(np.clip(values, 0.0, None)), quat.from_matrix(vectors)


def shell_pose(covariance: np.ndarray, n_std: float = N_STD) -> tuple[tuple[float, float, float], np.ndarray]:
    """The ``scale`` and ``wxyz`` of a unit sphere drawn as the ``n_std`` ellipsoid of
    ``covariance`` (:func:`ellipsoid`; axes no thinner than :data:`MIN_AXIS`)."""
    axes, wxyz = ellipsoid(covariance, n_std)
    return tuple(np.maximum(axes, MIN_AXIS)), wxyz


def pale(color: tuple[int, int, int], amount: float = 0.5) -> tuple[int, int, int]:
    """``color`` (RGB, 0-255) ``amount`` of the way to white (the ghost run's colours)."""
    return tuple(int(round(c + amount * (255 - c))) for c in color)


def segments(points: np.ndarray, max_segments: int = MAX_SEGMENTS) -> np.ndarray:
    """A path (T, 3) as line segments (N, 2, 3), N <= ``max_segments`` (every k-th point, the
    last one kept)."""
    points = np.asarray(points, dtype=float)
    step = max(1, int(np.ceil((len(points) - 1) / max_segments)))
    kept = points[::step]
    if len(points) and (len(points) - 1) % step:
        kept = np.vstack([kept, points[-1:]])
    return np.stack([kept[:-1], kept[1:]], axis=1)


class Layer:
    """One switchable overlay: a node of the scene tree (``/layers/<key>``) and its children."""

    key: str
    label: str

    def __init__(self, scene, key: str, label: str):
        self.key, self.label = key, label
        self.root = scene.add_frame(f"/layers/{key}", show_axes=False)

    @property
    def visible(self) -> bool:
        return bool(self.root.visible)

    @visible.setter
    def visible(self, value: bool) -> None:
        self.root.visible = bool(value)

    def update(self, i: int) -> None:
        """Move the layer to frame ``i`` (static layers do nothing)."""


class AttractorLayer(Layer):
    """A hand's attractor (T, 3) m and, if recorded, its covariance ellipsoid (T, 3, 3) m²;
    ``ghost``: the ghost run's (key ``ghost_<side>_attractor``, paler and more transparent)."""

    def __init__(self, scene, hand: Hand, arrays: Mapping[str, np.ndarray], n_std: float = N_STD, ghost: bool = False):
        super().__init__(
            scene,
            f"{'ghost_' * ghost}{hand.side}_attractor",
            "ghost " * ghost + f"{hand.side} attractor" + (" + covariance" * bool(hand.covariance)),
        )
        color, point = COLORS.get(hand.side, COMMANDED), COMMANDED
        if ghost:
            color, point = pale(color, GHOST_PALE), pale(point, GHOST_PALE)
        self.attractor = np.asarray(arrays[hand.attractor], dtype=float)
        self.covariance = None if hand.covariance is None else np.asarray(arrays[hand.covariance], dtype=float)
        self.n_std = n_std
        self.sphere = scene.add_icosphere(
            f"/layers/{self.key}/point", radius=ATTRACTOR_RADIUS, color=point, cast_shadow=False
        )
        self.ellipsoid = None
        if self.covariance is not None:
            scale, wxyz = shell_pose(self.covariance[0], n_std)
            self.ellipsoid = scene.add_icosphere(  # a unit sphere, scaled (created at frame 0's size)
                f"/layers/{self.key}/ellipsoid",
                radius=1.0,
                color=color,
                opacity=GHOST_ELLIPSOID_OPACITY if ghost else ELLIPSOID_OPACITY,
                cast_shadow=False,
                scale=scale,
                wxyz=wxyz,
                position=self.attractor[0],
            )

    def update(self, i: int) -> None:
        self.sphere.position = self.attractor[i]
        if self.ellipsoid is not None:
            self.ellipsoid.position = self.attractor[i]
            self.ellipsoid.scale, self.ellipsoid.wxyz = shell_pose(self.covariance[i], self.n_std)


class PathLayer(Layer):
    """A hand's executed path (its colour) and commanded path (magenta), the whole run;
    ``ghost``: the ghost run's (key ``ghost_<side>_paths``, the colours paled)."""

    def __init__(self, scene, hand: Hand, arrays: Mapping[str, np.ndarray], ghost: bool = False):
        label = f"{hand.side} path" + (" (executed, commanded)" if hand.attractor else " (executed)")
        super().__init__(scene, f"{'ghost_' * ghost}{hand.side}_paths", "ghost " * ghost + label)
        color = COLORS.get(hand.side, (120, 120, 120))
        commanded = COMMANDED
        if ghost:
            color, commanded = pale(color), pale(COMMANDED)
        scene.add_line_segments(f"/layers/{self.key}/executed", segments(arrays[hand.position]), color, thickness=0.003)
        if hand.attractor is not None:
            scene.add_line_segments(
                f"/layers/{self.key}/commanded", segments(arrays[hand.attractor]), commanded, thickness=0.002
            )


class DemonstrationLayer(Layer):
    """The skill's demonstrated hand paths in the run's task frame (:mod:`.demonstrations`):
    thin lines, each hand's colour paled, ``paths`` ``{"<demonstration>/<side>": (T, 3) m}``."""

    def __init__(self, scene, paths: Mapping[str, np.ndarray], frame: str):
        super().__init__(scene, "demonstrations", f"demonstrations ({len(paths) // 2}, in the {frame} frame)")
        self.lines = {}
        for name, points in paths.items():
            side = name.rsplit("/", 1)[-1]
            self.lines[name] = scene.add_line_segments(
                f"/layers/{self.key}/{name}",
                segments(points),
                pale(COLORS.get(side, (120, 120, 120)), 0.6),
                thickness=0.0015,
            )


class FrameLayer(Layer):
    """A task frame (position (3,) m, orientation wxyz, world) as axes, with a rectangle
    outline of ``size`` (2,) m in its x-y plane when given."""

    def __init__(self, scene, key: str, label: str, position, wxyz, size: Sequence[float] | None = None):
        super().__init__(scene, key, label)
        frame = scene.add_frame(
            f"/layers/{key}/frame", position=position, wxyz=wxyz, axes_length=0.15, axes_radius=0.006
        )
        if size is not None:
            hx, hy = 0.5 * size[0], 0.5 * size[1]
            corners = np.array([[hx, hy, 0.002], [-hx, hy, 0.002], [-hx, -hy, 0.002], [hx, -hy, 0.002]])
            loop = np.stack([corners, np.roll(corners, -1, axis=0)], axis=1)
            scene.add_line_segments(f"/layers/{key}/frame/outline", loop, (30, 160, 60), thickness=0.01)
        self.frame = frame


class TargetsLayer(Layer):
    """Fixed targets ``{name: position (3,) m, world}`` (the priorities runs' hand targets),
    small spheres in the hands' colours."""

    def __init__(self, scene, targets: Mapping[str, Sequence[float]]):
        super().__init__(scene, "targets", "targets")
        for name, position in targets.items():
            scene.add_icosphere(
                f"/layers/targets/{name}",
                radius=0.02,
                color=COLORS.get(name, COMMANDED),
                opacity=0.6,
                position=position,
            )


class ObjectLayer(Layer):
    """A recorded object's moving frame: position (T, 3) m and orientation (T, 4) wxyz, world."""

    def __init__(self, scene, name: str, position: np.ndarray, orientation: np.ndarray):
        super().__init__(scene, name, f"{name} (frame)")
        self.position, self.orientation = np.asarray(position, float), np.asarray(orientation, float)
        self.frame = scene.add_frame(
            f"/layers/{name}/frame",
            position=self.position[0],
            wxyz=self.orientation[0],
            axes_length=0.1,
            axes_radius=0.004,
        )

    def update(self, i: int) -> None:
        self.frame.position, self.frame.wxyz = self.position[i], self.orientation[i]


class BroomLayer(Layer):
    """The broom's handle: a segment from the pivot hand (T, 3) to the broom head (T, 3), m."""

    def __init__(self, scene, pivot: np.ndarray, head: np.ndarray):
        super().__init__(scene, "broom", "broom (pivot hand to head)")
        self.pivot, self.head = np.asarray(pivot, float), np.asarray(head, float)
        self.line = scene.add_line_segments(
            f"/layers/{self.key}/handle",
            np.stack([self.pivot[:1], self.head[:1]], axis=1),
            (140, 90, 40),
            thickness=0.02,
        )

    def update(self, i: int) -> None:
        self.line.points = np.stack([self.pivot[i : i + 1], self.head[i : i + 1]], axis=1)


__all__ = [
    "AttractorLayer",
    "BroomLayer",
    "DemonstrationLayer",
    "FrameLayer",
    "Layer",
    "N_STD",
    "ObjectLayer",
    "PathLayer",
    "TargetsLayer",
    "ellipsoid",
    "pale",
    "segments",
    "shell_pose",
]
