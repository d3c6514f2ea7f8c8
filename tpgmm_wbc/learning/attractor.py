"""DS-GMR virtual attractors and the unit-mass spring–dampers that follow them (thesis ch. 4.2.3).

The learned quantity of DS-GMR is not the demonstrated pose but a *virtual attractor*: the
point that a unit-mass spring–damper with given gains must be pulled towards to move
exactly as demonstrated. For position (4.6) ``x_dd = Kp (x_hat - x) - Kv x_d``, hence the
attractor (4.7) ``x_hat = Kp^-1 x_dd + Kp^-1 Kv x_d + x``. For orientation (4.8)
``w_d = Ko 2 log(e_hat * conj(e)) - Kw w``, hence (4.9)
``e_hat = exp(1/2 Ko^-1 w_d + 1/2 Ko^-1 Kw w) * e``. Angular velocities are in the base
frame, quaternions ``[w, x, y, z]`` (see :mod:`tpgmm_wbc.geometry.quaternion`).

Derivatives of a demonstration (sampled at a fixed ``dt``) come from smoothed finite
differences, :func:`smooth_derivatives` and :func:`angular_derivatives`:

1. a Savitzky–Golay filter (``scipy.signal.savgol_filter``, polynomial order
   ``polyorder=3``, window ``window`` seconds rounded to an odd number of samples,
   ``mode="interp"``: polynomial fits at the ends) smooths the positions, or the
   quaternion components (then renormalised; the sequence must be sign-continuous);
2. velocities by centred differences: ``np.gradient`` (second order, second-order
   one-sided at the ends); angular velocities by the centred form of (3.29),
   ``w_k = 2 log(e_{k+1} * conj(e_{k-1})) / (2 dt)``, exact for a constant angular
   velocity, and second-order one-sided formulas at the ends;
3. accelerations by compact second differences, ``(x_{k+1} - 2 x_k + x_{k-1}) / dt^2``,
   i.e. differences of the mean velocities over consecutive sample intervals (for
   orientation ``2 log(e_{k+1} * conj(e_k)) / dt``), extrapolated linearly at the ends
   (second order there too).

Accuracy is second order in ``dt`` except within half a window of the ends, where the
Savitzky–Golay edge fits dominate (measured: ~0.2 % of the peak acceleration of a 0.5 Hz
sinusoid at 200 Hz with the default window). The attractor uses the *smoothed* signal
with its derivatives, so that it is consistent with them; ``window=None`` disables
smoothing.

Integration (:func:`position_step`, :func:`orientation_step`, and the rollouts) is
semi-implicit (symplectic) Euler: the velocity is updated first with the acceleration of
the current state, then the pose with the new velocity — for orientation through the exp
map, ``e <- exp(dt/2 w) * e`` (3.32). It is one acceleration evaluation per tick, like the
controller that integrates the desired acceleration into the task velocity once per tick,
and its stability limit is checked (:func:`check_stable`) by the rollouts and classes.

Gains are scalars (times ``I_3``) or 3x3 matrices; stiffnesses must be invertible.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..checks import as_array, check_positive
from ..errors import DegenerateDataError, InputError, ShapeError, SingularMatrixError
from ..geometry import quaternion as quat
from ..geometry import quaternion_kernels as qk
from . import spring_damper_kernels as kernels

# Thesis gains (ch. 4.3.1, bimanual sweeping with two WAM arms); scalars multiply I_3.
LEFT_ARM_KP = 500.0  #: left-arm position stiffness (1/s^2, unit mass)
LEFT_ARM_KV = 45.0  #: left-arm position damping (1/s)
RIGHT_ARM_KP = 250.0  #: right-arm position stiffness (1/s^2)
RIGHT_ARM_KV = 35.0  #: right-arm position damping (1/s)
ORIENTATION_KO = 250.0  #: orientation stiffness, both arms (1/s^2)
ORIENTATION_KW = 35.0  #: orientation damping, both arms (1/s)

#: Default smoothing window (s) of the Savitzky–Golay filter.
DEFAULT_WINDOW = 0.05
#: Default polynomial order of the Savitzky–Golay filter.
DEFAULT_POLYORDER = 3

_MAX_CONDITION = 1e12


class AttractorTrajectory(NamedTuple):
    """Attractors computed from one demonstration, with the signal they were computed from.

    Attributes:
        attractor: ``x_hat`` ``(T, 3)`` (m) or ``e_hat`` ``(T, 4)``.
        value: the smoothed demonstration, positions ``(T, 3)`` or unit quaternions ``(T, 4)``.
        velocity: ``x_d`` (m/s) or the base-frame angular velocity ``w`` (rad/s), ``(T, 3)``.
        acceleration: ``x_dd`` (m/s^2) or ``w_d`` (rad/s^2), ``(T, 3)``.
    """

    attractor: np.ndarray
    value: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


# --------------------------------------------------------------------------- gains


def as_gain(value: object, name: str, invertible: bool = False) -> np.ndarray:
    """Return a gain as a 3x3 matrix: a scalar ``k`` gives ``k I_3``.

    Args:
        value: a scalar or a ``(3, 3)`` matrix.
        name: the argument's name, for errors.
        invertible: require an invertible gain (stiffnesses, inverted in (4.7), (4.9)):
            a scalar must then be > 0, a matrix well conditioned; otherwise a scalar must
            be >= 0.

    Raises:
        ShapeError, NonFiniteError, InputError, SingularMatrixError.
    """
    array = as_array(value, name)
    if array.ndim == 0:
        k = float(array)
        if invertible:
            k = check_positive(k, name)
        elif k < 0:
            raise InputError(name, "a non-negative gain", repr(k))
        return k * np.eye(3)
    if array.shape != (3, 3):
        raise ShapeError(name, "a scalar or shape (3, 3)", f"shape {array.shape}")
    if invertible:
        condition = np.linalg.cond(array)
        if not condition < _MAX_CONDITION:
            raise SingularMatrixError(name, "an invertible 3x3 gain matrix", f"condition number {condition:.3g}")
    return array


def check_stable(stiffness: object, damping: object, dt: float) -> float:
    """Check that semi-implicit Euler with step ``dt`` is stable for these gains.

    The homogeneous update of (4.6) (and of (4.8) linearised at the attractor) is
    ``[x; v] <- [[I - dt^2 K, dt (I - dt D)], [-dt K, I - dt D]] [x; v]``; it must not
    amplify, i.e. its spectral radius must be <= 1. For scalar gains this is roughly
    ``dt < 2 / sqrt(K)`` (critically damped: ``dt < 1 / sqrt(K)`` for no overshoot).

    Returns:
        the spectral radius.

    Raises:
        InputError: naming ``dt`` if the update is unstable.
    """
    K = as_gain(stiffness, "stiffness", invertible=True)
    D = as_gain(damping, "damping")
    dt = check_positive(dt, "dt")
    eye = np.eye(3)
    update = np.block([[eye - dt * dt * K, dt * (eye - dt * D)], [-dt * K, eye - dt * D]])
    radius = float(np.abs(np.linalg.eigvals(update)).max())
    if radius > 1.0 + 1e-9:
        raise InputError(
            "dt",
            "a time step for which semi-implicit Euler of the spring–damper is stable"
            f" (roughly dt < 2/sqrt(max eig(stiffness)) = {2 / np.sqrt(np.abs(np.linalg.eigvals(K)).max()):.3g} s)",
            f"dt = {dt:g} s, spectral radius {radius:.6g} > 1",
        )
    return radius


# --------------------------------------------------------------------- derivatives


def _window_samples(window: float | None, dt: float, polyorder: int, n: int, name: str) -> int | None:
    """The Savitzky–Golay window in samples (odd, > polyorder), or None for no smoothing."""
    if window is None or window == 0:
        return None
    window = check_positive(window, "window")
    samples = max(int(round(window / dt)) // 2 * 2 + 1, (polyorder + 1) | 1)  # odd, > polyorder
    if samples > n:
        raise DegenerateDataError(
            name, f"at least {samples} samples for a smoothing window of {window:g} s at dt = {dt:g} s", f"{n} samples"
        )
    return samples


def _check_polyorder(polyorder: int) -> int:
    if not isinstance(polyorder, (int, np.integer)) or polyorder < 1:
        raise InputError("polyorder", "an integer >= 1", repr(polyorder))
    return int(polyorder)


def _check_length(array: np.ndarray, name: str) -> None:
    if array.shape[0] < 4:
        raise DegenerateDataError(name, "at least 4 samples for second-order differences", f"{array.shape[0]} samples")


def _acceleration_from_midpoints(mid: np.ndarray, dt: float) -> np.ndarray:
    """Accelerations ``(T, D)`` from the velocities ``mid`` ``(T-1, D)`` over each sample interval.

    Interior: the compact second difference ``(mid[k] - mid[k-1]) / dt``; ends: linear
    extrapolation of the two nearest ones, ``(2 x0 - 5 x1 + 4 x2 - x3) / dt^2`` for
    positions. Second order everywhere.
    """
    inner = np.diff(mid, axis=0) / dt
    return np.concatenate([2 * inner[:1] - inner[1:2], inner, 2 * inner[-1:] - inner[-2:-1]], axis=0)


def smooth_derivatives(
    x: object, dt: float, window: float | None = DEFAULT_WINDOW, polyorder: int = DEFAULT_POLYORDER
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Smoothed positions, velocities and accelerations of a uniformly sampled trajectory.

    Args:
        x: positions, shape ``(T, D)`` (m), ``T >= 4``, sampled every ``dt``.
        dt: sampling period (s), > 0.
        window: Savitzky–Golay window (s), or ``None`` for no smoothing.
        polyorder: Savitzky–Golay polynomial order.

    Returns:
        ``(x_smooth, x_d, x_dd)``, each ``(T, D)``: see the module docstring for the method.
    """
    x = as_array(x, "x", (None, None))
    dt = check_positive(dt, "dt")
    polyorder = _check_polyorder(polyorder)
    _check_length(x, "x")
    samples = _window_samples(window, dt, polyorder, x.shape[0], "x")
    smooth = x if samples is None else _savgol(x, samples, polyorder)
    velocity = np.gradient(smooth, dt, axis=0, edge_order=2)
    return smooth, velocity, _acceleration_from_midpoints(np.diff(smooth, axis=0) / dt, dt)


def _savgol(x: np.ndarray, samples: int, polyorder: int) -> np.ndarray:
    """The Savitzky–Golay filter along axis 0 (edges fitted, ``mode="interp"``)."""
    # Imported here: scipy.signal takes about 0.9 s to import, and only learning filters
    # (a sweep's or a replay's process that loads a model never does).
    from scipy.signal import savgol_filter

    return savgol_filter(x, samples, polyorder, axis=0, mode="interp")


def angular_derivatives(
    e: object, dt: float, window: float | None = DEFAULT_WINDOW, polyorder: int = DEFAULT_POLYORDER
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Smoothed orientations, base-frame angular velocities and accelerations.

    Args:
        e: unit quaternions ``[w, x, y, z]``, shape ``(T, 4)``, ``T >= 4``, sign-continuous.
        dt: sampling period (s), > 0.
        window: Savitzky–Golay window (s), or ``None`` for no smoothing.
        polyorder: Savitzky–Golay polynomial order.

    Returns:
        ``(e_smooth (T, 4), w (T, 3) rad/s, w_d (T, 3) rad/s^2)``.

    Raises:
        QuaternionError: non-unit samples, or a sign flip (naming its index).
    """
    e = _check_sequence(e, "e")
    dt = check_positive(dt, "dt")
    polyorder = _check_polyorder(polyorder)
    _check_length(e, "e")
    samples = _window_samples(window, dt, polyorder, e.shape[0], "e")
    if samples is not None:
        # Filtering the components is valid on a sign-continuous sequence: it stays in one
        # hemisphere, and renormalising projects the (slightly shrunk) result back on S^3.
        e = _savgol(e, samples, polyorder)
        e = e / np.linalg.norm(e, axis=-1, keepdims=True)
    # r[i, k] = rotation vector 2 log(e[k + i] * conj(e[k])) for i = 1, 2.
    r1 = 2.0 * qk.log(qk.mul(e[1:], qk.conj(e[:-1])))
    r2 = 2.0 * qk.log(qk.mul(e[2:], qk.conj(e[:-2])))
    w = np.empty((e.shape[0], 3))
    w[1:-1] = r2 / (2.0 * dt)  # centred (3.29)
    # One-sided second order, f'(0) = (4 (f1 - f0) - (f2 - f0)) / (2 dt), and mirrored.
    w[0] = (4.0 * r1[0] - r2[0]) / (2.0 * dt)
    w[-1] = (4.0 * r1[-1] - r2[-1]) / (2.0 * dt)
    return e, w, _acceleration_from_midpoints(r1 / dt, dt)


def _check_sequence(e: object, name: str) -> np.ndarray:
    array = quat.check_unit(as_array(e, name, (None, 4)), name)
    return quat.check_continuous(array, name)


# ----------------------------------------------------------------------- attractors


def position_attractor(
    x: object, velocity: object, acceleration: object, stiffness: object, damping: object
) -> np.ndarray:
    """Position attractor (4.7): ``x_hat = Kp^-1 x_dd + Kp^-1 Kv x_d + x``.

    Args:
        x, velocity, acceleration: position (m), velocity (m/s), acceleration (m/s^2),
            each ``(..., 3)`` (broadcast), in one frame (usually the base).
        stiffness: ``Kp``, scalar or 3x3, invertible.
        damping: ``Kv``, scalar or 3x3.

    Returns:
        ``x_hat``, shape ``(..., 3)``, same frame.
    """
    x = as_array(x, "x", (..., 3))
    xd = as_array(velocity, "velocity", (..., 3))
    xdd = as_array(acceleration, "acceleration", (..., 3))
    _same_batch((x, xd, xdd), "x, velocity, acceleration")
    Kp = as_gain(stiffness, "stiffness", invertible=True)
    Kv = as_gain(damping, "damping")
    return x + _solve(Kp, xdd + xd @ Kv.T)


def orientation_attractor(
    e: object, angular_velocity: object, angular_acceleration: object, stiffness: object, damping: object
) -> np.ndarray:
    """Orientation attractor (4.9): ``e_hat = exp(1/2 Ko^-1 w_d + 1/2 Ko^-1 Kw w) * e``.

    Args:
        e: unit quaternions, ``(..., 4)``.
        angular_velocity: ``w`` in the base frame (rad/s), ``(..., 3)``.
        angular_acceleration: ``w_d`` (rad/s^2), ``(..., 3)``.
        stiffness: ``Ko``, scalar or 3x3, invertible.
        damping: ``Kw``, scalar or 3x3.

    Returns:
        ``e_hat``, unit quaternions ``(..., 4)``. While ``|1/2 Ko^-1 (w_d + Kw w)| < pi/2``
        (a rotation from ``e`` below 180 deg; for the thesis gains ``w`` would need to
        exceed ~20 rad/s) ``e_hat`` is on the hemisphere of ``e`` and (4.8) recovers
        ``w_d`` exactly.
    """
    e = quat.check_unit(e, "e")
    w = as_array(angular_velocity, "angular_velocity", (..., 3))
    wd = as_array(angular_acceleration, "angular_acceleration", (..., 3))
    _same_batch((e, w, wd), "e, angular_velocity, angular_acceleration")
    Ko = as_gain(stiffness, "stiffness", invertible=True)
    Kw = as_gain(damping, "damping")
    return _orientation_attractor(e, w, wd, Ko, Kw)


def _orientation_attractor(e: np.ndarray, w: np.ndarray, wd: np.ndarray, Ko: np.ndarray, Kw: np.ndarray) -> np.ndarray:
    return qk.mul(qk.exp(0.5 * _solve(Ko, wd + w @ Kw.T)), e)


def _solve(K: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``K^-1 y`` for every row ``y[..., :]`` (``K`` 3x3, checked well conditioned)."""
    return np.linalg.solve(K, y[..., None])[..., 0]


def _same_batch(arrays: tuple[np.ndarray, ...], names: str) -> None:
    try:
        np.broadcast_shapes(*(a.shape[:-1] for a in arrays))
    except ValueError:
        raise ShapeError(
            names, "broadcast-compatible leading axes", ", ".join(f"shape {a.shape}" for a in arrays)
        ) from None


def position_attractor_from_demonstration(
    x: object,
    dt: float,
    stiffness: object,
    damping: object,
    window: float | None = DEFAULT_WINDOW,
    polyorder: int = DEFAULT_POLYORDER,
) -> AttractorTrajectory:
    """Position attractors (4.7) of one demonstration ``x`` ``(T, 3)`` (m) sampled every ``dt`` (s).

    Derivatives by :func:`smooth_derivatives` (``window``, ``polyorder``). Rolling out
    :func:`rollout_position` on ``result.attractor`` from ``(result.value[0],
    result.velocity[0])`` with the same gains and ``dt`` reproduces ``result.value``.
    """
    x = as_array(x, "x", (None, 3))
    Kp = as_gain(stiffness, "stiffness", invertible=True)
    Kv = as_gain(damping, "damping")
    smooth, xd, xdd = smooth_derivatives(x, dt, window, polyorder)
    attractor = smooth + _solve(Kp, xdd + xd @ Kv.T)
    return AttractorTrajectory(attractor, smooth, xd, xdd)


def orientation_attractor_from_demonstration(
    e: object,
    dt: float,
    stiffness: object,
    damping: object,
    window: float | None = DEFAULT_WINDOW,
    polyorder: int = DEFAULT_POLYORDER,
) -> AttractorTrajectory:
    """Orientation attractors (4.9) of one demonstration ``e`` ``(T, 4)`` sampled every ``dt`` (s).

    ``e`` must be unit and sign-continuous (see :func:`tpgmm_wbc.geometry.quaternion.make_continuous`).
    Derivatives by :func:`angular_derivatives`; the attractor sequence is sign-continuous
    too, ready to be learned.
    """
    e = _check_sequence(e, "e")
    Ko = as_gain(stiffness, "stiffness", invertible=True)
    Kw = as_gain(damping, "damping")
    smooth, w, wd = angular_derivatives(e, dt, window, polyorder)
    return AttractorTrajectory(_orientation_attractor(smooth, w, wd, Ko, Kw), smooth, w, wd)


# ----------------------------------------------------------------- spring–dampers


def position_acceleration(
    x: object, velocity: object, attractor: object, stiffness: object, damping: object
) -> np.ndarray:
    """Unit-mass spring–damper (4.6): ``x_dd = Kp (x_hat - x) - Kv x_d``, shape ``(..., 3)`` (m/s^2)."""
    x = as_array(x, "x", (..., 3))
    v = as_array(velocity, "velocity", (..., 3))
    target = as_array(attractor, "attractor", (..., 3))
    _same_batch((x, v, target), "x, velocity, attractor")
    return _position_acceleration(x, v, target, as_gain(stiffness, "stiffness"), as_gain(damping, "damping"))


def _position_acceleration(x, v, target, Kp, Kv):
    return (target - x) @ Kp.T - v @ Kv.T


def orientation_acceleration(
    e: object, angular_velocity: object, attractor: object, stiffness: object, damping: object
) -> np.ndarray:
    """Rotational spring–damper (4.8): ``w_d = Ko 2 log(e_hat * conj(e)) - Kw w``, ``(..., 3)`` (rad/s^2).

    The error quaternion ``e_hat * conj(e)`` is taken with a non-negative scalar part, so
    the spring pulls along the shortest rotation whatever the sign of ``e_hat`` (``e_hat``
    and ``-e_hat`` are the same orientation); ``w`` is in the base frame.
    """
    e = quat.check_unit(e, "e")
    w = as_array(angular_velocity, "angular_velocity", (..., 3))
    target = quat.check_unit(attractor, "attractor")
    _same_batch((e, w, target), "e, angular_velocity, attractor")
    return _orientation_acceleration(e, w, target, as_gain(stiffness, "stiffness"), as_gain(damping, "damping"))


def _orientation_acceleration(e, w, target, Ko, Kw):
    error = qk.mul(target, qk.conj(e))
    error = np.where(error[..., :1] < 0, -error, error)
    return (2.0 * qk.log(error)) @ Ko.T - w @ Kw.T


def position_step(
    x: object, velocity: object, attractor: object, dt: float, stiffness: object, damping: object
) -> tuple[np.ndarray, np.ndarray]:
    """One semi-implicit Euler step of (4.6): returns ``(x_next, velocity_next)``, each ``(..., 3)``.

    ``v' = v + dt x_dd(x, v)``, ``x' = x + dt v'``, with the attractor held over the step.
    Stability for the chosen ``dt`` is not re-checked here (it costs an eigenvalue
    problem): call :func:`check_stable` once, or use :class:`PositionSpringDamper`.
    """
    x = as_array(x, "x", (..., 3))
    v = as_array(velocity, "velocity", (..., 3))
    target = as_array(attractor, "attractor", (..., 3))
    _same_batch((x, v, target), "x, velocity, attractor")
    dt = check_positive(dt, "dt")
    return _position_step(x, v, target, dt, as_gain(stiffness, "stiffness"), as_gain(damping, "damping"))


def _position_step(x, v, target, dt, Kp, Kv):
    v = v + dt * _position_acceleration(x, v, target, Kp, Kv)
    return x + dt * v, v


def orientation_step(
    e: object, angular_velocity: object, attractor: object, dt: float, stiffness: object, damping: object
) -> tuple[np.ndarray, np.ndarray]:
    """One semi-implicit Euler step of (4.8) on S^3: returns ``(e_next (..., 4), w_next (..., 3))``.

    ``w' = w + dt w_d(e, w)``, ``e' = exp(dt/2 w') * e`` (3.32); ``e'`` stays unit.
    Stability: as :func:`position_step`.
    """
    e = quat.check_unit(e, "e")
    w = as_array(angular_velocity, "angular_velocity", (..., 3))
    target = quat.check_unit(attractor, "attractor")
    _same_batch((e, w, target), "e, angular_velocity, attractor")
    dt = check_positive(dt, "dt")
    return _orientation_step(e, w, target, dt, as_gain(stiffness, "stiffness"), as_gain(damping, "damping"))


def _orientation_step(e, w, target, dt, Ko, Kw):
    w = w + dt * _orientation_acceleration(e, w, target, Ko, Kw)
    return qk.integrate(e, w, dt), w


def rollout_position(
    attractor: object, x0: object, v0: object, dt: float, stiffness: object, damping: object
) -> tuple[np.ndarray, np.ndarray]:
    """Follow an attractor sequence with (4.6): returns positions and velocities, each ``(T, 3)``.

    Sample ``k`` of the result is the state at ``t_k = k dt``; ``attractor[k]`` acts from
    ``t_k`` to ``t_{k+1}`` (its last sample is not used).

    Args:
        attractor: ``x_hat``, ``(T, 3)`` (m).
        x0, v0: initial position (m) and velocity (m/s), ``(3,)``.
        dt: time step (s), > 0, within the stability limit (:func:`check_stable`).
        stiffness, damping: ``Kp``, ``Kv`` (scalar or 3x3).
    """
    target = as_array(attractor, "attractor", (None, 3))
    x = as_array(x0, "x0", (3,))
    v = as_array(v0, "v0", (3,))
    Kp = as_gain(stiffness, "stiffness", invertible=True)
    Kv = as_gain(damping, "damping")
    check_stable(Kp, Kv, dt)
    dt = float(dt)
    positions = np.empty_like(target)
    velocities = np.empty_like(target)
    for k in range(target.shape[0]):  # a recurrence: each state depends on the previous one
        positions[k], velocities[k] = x, v
        x, v = _position_step(x, v, target[k], dt, Kp, Kv)
    return positions, velocities


def rollout_orientation(
    attractor: object, e0: object, w0: object, dt: float, stiffness: object, damping: object
) -> tuple[np.ndarray, np.ndarray]:
    """Follow an orientation attractor sequence with (4.8): returns ``(e (T, 4), w (T, 3))``.

    Timing as :func:`rollout_position`. The attractor need not be sign-continuous (the
    spring uses the shortest rotation); the output is sign-continuous.

    Args:
        attractor: ``e_hat``, unit quaternions ``(T, 4)``.
        e0: initial orientation, unit ``(4,)``; w0: initial angular velocity (rad/s, base frame) ``(3,)``.
        dt, stiffness, damping: as :func:`rollout_position` (``Ko``, ``Kw``).
    """
    target = quat.check_unit(as_array(attractor, "attractor", (None, 4)), "attractor")
    e = quat.check_unit(as_array(e0, "e0", (4,)), "e0")
    w = as_array(w0, "w0", (3,))
    Ko = as_gain(stiffness, "stiffness", invertible=True)
    Kw = as_gain(damping, "damping")
    check_stable(Ko, Kw, dt)
    dt = float(dt)
    orientations = np.empty_like(target)
    velocities = np.empty((target.shape[0], 3))
    for k in range(target.shape[0]):  # a recurrence
        orientations[k], velocities[k] = e, w
        e, w = _orientation_step(e, w, target[k], dt, Ko, Kw)
    return orientations, velocities


class PositionSpringDamper:
    """A unit-mass spring–damper (4.6) with explicit state, stepped once per control tick.

    Attributes:
        stiffness, damping: ``Kp``, ``Kv`` as 3x3 matrices.
        position (m), velocity (m/s): the state, ``(3,)``.
    """

    def __init__(self, stiffness: object, damping: object, position: object, velocity: object = (0.0, 0.0, 0.0)):
        self.stiffness = as_gain(stiffness, "stiffness", invertible=True)
        self.damping = as_gain(damping, "damping")
        self.position = as_array(position, "position", (3,)).copy()
        self.velocity = as_array(velocity, "velocity", (3,)).copy()
        self._stable_dt: set[float] = set()

    def acceleration(self, attractor: object) -> np.ndarray:
        """``x_dd`` (4.6) of the current state towards ``attractor`` ``(3,)``."""
        target = as_array(attractor, "attractor", (3,))
        return _position_acceleration(self.position, self.velocity, target, self.stiffness, self.damping)

    def step(self, attractor: object, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Advance the state by ``dt`` towards ``attractor`` (semi-implicit Euler); return ``(position, velocity)``."""
        return self.advance(as_array(attractor, "attractor", (3,)), dt)

    def advance(self, attractor: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`step` for per-tick code whose attractor is already a finite float ``(3,)``
        array (e.g. a GMR output): the same update without re-validating it."""
        dt = _checked_dt(self._stable_dt, self.stiffness, self.damping, dt)
        # The compiled step (spring_damper_kernels); _position_step is its reference.
        x, v = np.empty(3), np.empty(3)
        kernels.position_step(self.position, self.velocity, attractor, dt, self.stiffness, self.damping, x, v)
        self.position, self.velocity = x, v
        return x.copy(), v.copy()


class OrientationSpringDamper:
    """A rotational unit-inertia spring–damper (4.8) with explicit state.

    Attributes:
        stiffness, damping: ``Ko``, ``Kw`` as 3x3 matrices.
        orientation: unit quaternion ``(4,)``; angular_velocity: base frame (rad/s) ``(3,)``.
    """

    def __init__(
        self, stiffness: object, damping: object, orientation: object, angular_velocity: object = (0.0, 0.0, 0.0)
    ):
        self.stiffness = as_gain(stiffness, "stiffness", invertible=True)
        self.damping = as_gain(damping, "damping")
        self.orientation = quat.check_unit(as_array(orientation, "orientation", (4,)), "orientation").copy()
        self.angular_velocity = as_array(angular_velocity, "angular_velocity", (3,)).copy()
        self._stable_dt: set[float] = set()

    def acceleration(self, attractor: object) -> np.ndarray:
        """``w_d`` (4.8) of the current state towards ``attractor`` (unit ``(4,)``, either sign)."""
        target = quat.check_unit(as_array(attractor, "attractor", (4,)), "attractor")
        return _orientation_acceleration(self.orientation, self.angular_velocity, target, self.stiffness, self.damping)

    def step(self, attractor: object, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Advance by ``dt`` towards ``attractor``; return ``(orientation, angular_velocity)``."""
        return self.advance(quat.check_unit(as_array(attractor, "attractor", (4,)), "attractor"), dt)

    def advance(self, attractor: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`step` for per-tick code whose attractor is already a unit float ``(4,)``
        array (e.g. a normalised GMR output): the same update without re-validating it."""
        dt = _checked_dt(self._stable_dt, self.stiffness, self.damping, dt)
        # The compiled step (spring_damper_kernels); _orientation_step is its reference.
        e, w = np.empty(4), np.empty(3)
        kernels.orientation_step(
            self.orientation, self.angular_velocity, attractor, dt, self.stiffness, self.damping, e, w
        )
        self.orientation, self.angular_velocity = e, w
        return e.copy(), w.copy()


def _checked_dt(cache: set[float], K: np.ndarray, D: np.ndarray, dt: float) -> float:
    """``dt`` as a float, stability-checked once per distinct value (the check is an eigenproblem)."""
    dt = check_positive(dt, "dt")
    if dt not in cache:
        check_stable(K, D, dt)
        cache.add(dt)
    return dt
