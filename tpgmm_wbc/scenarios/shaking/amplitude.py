"""How fast a shake GMR over time can hold: the amplitude of a learned sinusoid.

A skill learned as a GMM over ``[t, q]`` (time as the input, docs/method.md §2) reproduces the
joints by GMR over time. Each component's conditional mean is affine in time, so a shake
whose period is short against a component's span is smoothed away: the reproduced amplitude
shrinks as the frequency rises and grows with the number of components K.

The demonstrations are synthetic (:func:`synthetic_demonstrations`): a minimum-jerk reach of
the shoulder joints, then a sinusoid at the demanded frequency with a 0.5 s amplitude ramp,
each with its own timing and amplitude as a teacher's would have, DTW-aligned onto one
timeline (:func:`tpgmm_wbc.learning.alignment.align`). :func:`amplitude_ratio` fits the GMM
on them and compares amplitudes; :func:`amplitude_table` sweeps frequencies and K.

Amplitude (one definition for demonstrations and reproduction): the least-squares fit
``q(t) ~ c0 + c1 t + a sin(2 pi f t) + b cos(2 pi f t)`` over the shake window after the ramp,
at the demonstrations' frequency ``f`` on the aligned timeline, amplitude ``sqrt(a² + b²)``
(rad); the affine part absorbs an offset and a drift. Frequency: that of the best-fitting
sinusoid of the same model, searched over ``[0.5 f, 2 f]``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ...checks import check_positive
from ...errors import InputError
from ...learning.alignment import AlignmentResult, align
from ...learning.gmm import GMM

RAMP = 0.5  # s, the shake's amplitude ramp (nominal timing)
REACH_TARGETS = (0.6, 0.45)  # rad, the shoulder joints' reach (nominal amplitude)
#: EM's iteration cap: stopped at the default 100, K = 10 still moves components into the
#: shake (0.5 Hz: ratio 0.59 at 100 iterations, 0.92 converged at 194).
MAX_ITER = 2000


@dataclass(frozen=True)
class ShakeDemonstrations:
    """Synthetic demonstrations aligned onto the reference's timeline.

    Attributes:
        time: ``(T_r,)`` s, the aligned timeline (the reference's sampling).
        joints: ``(M, T_r, J)`` rad, the aligned demonstrations.
        raw: M arrays ``(T_m, J)`` rad, the demonstrations before alignment.
        frequency: Hz, the demanded shake frequency (nominal timing).
        shake_frequency: Hz, the shake's frequency on the aligned timeline (the reference's:
            its shake phase is slower or faster than nominal).
        shake_start: s, the reference's shake start; ``ramp``: s, its ramp duration.
        alignment: the DTW result (paths, distances, reference index).
    """

    time: np.ndarray
    joints: np.ndarray
    raw: list[np.ndarray]
    frequency: float
    shake_frequency: float
    shake_start: float
    ramp: float
    alignment: AlignmentResult

    @property
    def window(self) -> np.ndarray:
        """``(T_r,)`` bool, the shake after its ramp: where amplitudes are measured."""
        return self.time >= self.shake_start + self.ramp


@dataclass(frozen=True)
class AmplitudeRatio:
    """One row of the amplitude table.

    Attributes:
        frequency: Hz demanded; n_components: K.
        amplitude_ratio: reproduced amplitude over the demonstrations' mean amplitude
            (mean over the joints).
        frequency_ratio: the reproduction's best-fit frequency over the demonstrations'.
        coherence: amplitude of the mean aligned demonstration over their mean amplitude:
            below 1 where the aligned shakes are out of phase (the best GMR could do).
        components_in_shake: the components whose mean time is in the shake phase. With
            K = 10 few do, and EM's local optimum (where they sit) decides the ratio: at
            0.5 Hz 0.92 for seed 0, 0.50 for seed 1, both with 4 components in the shake.
        demonstrated, reproduced: ``(J,)`` rad, the amplitudes.
    """

    frequency: float
    n_components: int
    amplitude_ratio: float
    frequency_ratio: float
    coherence: float
    components_in_shake: int
    demonstrated: np.ndarray
    reproduced: np.ndarray


def min_jerk(s: np.ndarray) -> np.ndarray:
    """The minimum-jerk profile ``10 s³ - 15 s⁴ + 6 s⁵`` of ``s`` clipped to [0, 1]."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10.0 - 15.0 * s + 6.0 * s**2)


def _demonstration(frequency, reach, scale, shake, targets, amplitude, rate) -> np.ndarray:
    """One demonstration ``(T, J)`` rad: the reach to ``targets (J,)`` over ``reach`` s,
    then the nominal ``shake`` s of shake played ``scale`` times slower."""
    t = np.arange(int(round((reach + scale * shake) * rate)) + 1) / rate
    tau = (t - reach) / scale  # s of nominal shake time; negative during the reach
    envelope = amplitude * min_jerk(tau / RAMP) * np.sin(2.0 * np.pi * frequency * tau)
    return targets * min_jerk(t / reach)[:, None] + envelope[:, None]


def synthetic_demonstrations(
    frequency: float,
    n: int = 10,
    duration: float = 13.0,
    shake_start: float = 8.5,
    amplitude: float = 0.25,
    rate: float = 100.0,
    seed: int = 0,
    timing_spread: float = 0.1,
    amplitude_spread: float = 0.1,
    window: int | None = None,
) -> ShakeDemonstrations:
    """``n`` reach-and-shake demonstrations of the shoulder joints, DTW-aligned.

    Each demonstration reaches :data:`REACH_TARGETS` (rad, scaled by its own factor) by a
    minimum-jerk motion of ``shake_start`` s, then shakes at ``frequency`` Hz with
    ``amplitude`` rad (its own factor too), ramped in over :data:`RAMP` s, until
    ``duration`` s. Human-like variation, uniform and independent per demonstration: each
    phase's duration within ``±timing_spread`` (the shake phase time-scaled, so its
    frequency varies with it), the reach targets and the shake amplitude within
    ``±amplitude_spread``. Sampled at ``rate`` Hz; reproducible by ``seed``.

    The demonstrations are aligned by :func:`~tpgmm_wbc.learning.alignment.align` on the
    joints and their velocities (standardised), onto the one of median length; ``window``
    is its Sakoe–Chiba band in samples.
    """
    frequency = check_positive(frequency, "frequency")
    shake = check_positive(duration - shake_start, "duration - shake_start")
    shake_start = check_positive(shake_start, "shake_start")
    rate = check_positive(rate, "rate")
    if not isinstance(n, (int, np.integer)) or n < 1:
        raise InputError("n", "an int >= 1", repr(n))
    for name, spread in (("timing_spread", timing_spread), ("amplitude_spread", amplitude_spread)):
        if not 0.0 <= spread < 1.0:
            raise InputError(name, "a fraction in [0, 1)", repr(spread))
    rng = np.random.default_rng(seed)
    reach, scale = 1.0 + rng.uniform(-timing_spread, timing_spread, (2, n))
    size, strength = 1.0 + rng.uniform(-amplitude_spread, amplitude_spread, (2, n))
    targets = np.asarray(REACH_TARGETS)
    raw = [
        _demonstration(
            frequency, shake_start * reach[m], scale[m], shake, size[m] * targets, strength[m] * amplitude, rate
        )
        for m in range(n)
    ]
    features = [np.c_[q, np.gradient(q, 1.0 / rate, axis=0)] for q in raw]
    alignment = align(features, [{"joints": q} for q in raw], window=window)
    ref = alignment.reference
    joints = np.stack([item["joints"] for item in alignment.series])
    return ShakeDemonstrations(
        time=np.arange(joints.shape[1]) / rate,
        joints=joints,
        raw=raw,
        frequency=frequency,
        shake_frequency=frequency / scale[ref],
        shake_start=shake_start * reach[ref],
        ramp=RAMP * scale[ref],
        alignment=alignment,
    )


def _sine_fit(t: np.ndarray, q: np.ndarray, frequency: float) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares ``q ~ c0 + c1 t + a sin + b cos`` at ``frequency`` over ``t (N,)`` of
    ``q (N, J)``: the amplitudes ``sqrt(a² + b²)`` ``(J,)`` and the residual sums ``(J,)``."""
    w = 2.0 * np.pi * frequency * t
    basis = np.c_[np.ones_like(t), t - t.mean(), np.sin(w), np.cos(w)]
    coef, *_ = np.linalg.lstsq(basis, q, rcond=None)
    residual = ((q - basis @ coef) ** 2).sum(axis=0)
    return np.hypot(coef[2], coef[3]), residual


def shake_amplitude(t: object, q: object, frequency: float) -> np.ndarray:
    """The amplitude ``(J,)`` rad of ``q (N, J)`` at ``frequency`` Hz over ``t (N,)`` s: the
    module's definition (a least-squares sine with an affine part)."""
    return _sine_fit(np.asarray(t, dtype=float), np.asarray(q, dtype=float), frequency)[0]


def dominant_frequency(t: object, q: object, around: float) -> float:
    """The frequency (Hz) of the best-fitting sinusoid (with an affine part) to ``q (N, J)``
    summed over the joints, searched over ``[0.5, 2] x around`` on a log grid of 0.2 %
    steps; robust with a cycle or two in the window, where an FFT peak is not."""
    t, q = np.asarray(t, dtype=float), np.asarray(q, dtype=float)
    grid = around * np.geomspace(0.5, 2.0, 700)
    residual = np.array([_sine_fit(t, q, f)[1].sum() for f in grid])
    return float(grid[int(np.argmin(residual))])


def amplitude_ratio(
    frequency: float,
    n_components: int = 10,
    *,
    demonstrations: ShakeDemonstrations | None = None,
    reg_mode: str = "constant",
    **options: object,
) -> AmplitudeRatio:
    """Learn the shake with a GMM over ``[t, q]`` and measure the amplitude GMR keeps.

    Args:
        frequency: Hz demanded.
        n_components: K of the GMM (:meth:`~tpgmm_wbc.learning.gmm.GMM.fit`, initialised by
            equal time bins).
        demonstrations: from :func:`synthetic_demonstrations` at ``frequency``; default made
            here with ``options`` (its keyword arguments).
        reg_mode: how EM regularises (the configuration skill's ``"constant"``, pbdlib's).

    The reproduction is GMR of the joints at every time of the aligned timeline; both
    amplitudes are :func:`shake_amplitude` over the shake window after the ramp, at the
    aligned demonstrations' frequency.
    """
    if demonstrations is None:
        demonstrations = synthetic_demonstrations(frequency, **options)
    elif options or not np.isclose(demonstrations.frequency, frequency):
        raise InputError(
            "demonstrations",
            f"demonstrations at {frequency} Hz and no other options",
            f"{demonstrations.frequency} Hz, options {sorted(options)}",
        )
    demos = demonstrations
    m, n, j = demos.joints.shape
    data = np.c_[np.tile(demos.time, m), demos.joints.reshape(m * n, j)]
    model = GMM.fit(data, n_components, max_iter=MAX_ITER, reg_mode=reg_mode)
    reproduction = model.regress(demos.time, [0]).mean  # (T_r, J)

    t, f = demos.time[demos.window], demos.shake_frequency
    shown = np.mean([shake_amplitude(t, q[demos.window], f) for q in demos.joints], axis=0)
    mean_demo = shake_amplitude(t, demos.joints.mean(axis=0)[demos.window], f)
    reproduced = shake_amplitude(t, reproduction[demos.window], f)
    return AmplitudeRatio(
        frequency=float(frequency),
        n_components=int(n_components),
        amplitude_ratio=float(np.mean(reproduced / shown)),
        frequency_ratio=dominant_frequency(t, reproduction[demos.window], f) / f,
        coherence=float(np.mean(mean_demo / shown)),
        components_in_shake=int((model.means[:, 0] >= demos.shake_start).sum()),
        demonstrated=shown,
        reproduced=reproduced,
    )


def amplitude_table(
    frequencies: Sequence[float] = (0.25, 0.5, 0.75, 1.0, 1.5),
    components: Sequence[int] = (10, 20),
    reg_mode: str = "constant",
    **options: object,
) -> list[AmplitudeRatio]:
    """:func:`amplitude_ratio` for every frequency and K (the same demonstrations for every
    K of a frequency; ``options`` go to :func:`synthetic_demonstrations`), by frequency then K."""
    rows = []
    for frequency in frequencies:
        demos = synthetic_demonstrations(frequency, **options)
        rows += [amplitude_ratio(frequency, k, demonstrations=demos, reg_mode=reg_mode) for k in components]
    return rows


def format_table(rows: Sequence[AmplitudeRatio]) -> str:
    """The rows as a markdown table."""
    lines = [
        "| shake (Hz) | K | amplitude ratio | frequency ratio | components in the shake | aligned coherence |",
        "|---:|---:|---:|---:|---:|---:|",
    ]
    lines += [
        f"| {r.frequency:g} | {r.n_components} | {r.amplitude_ratio:.2f} | {r.frequency_ratio:.2f} "
        f"| {r.components_in_shake} | {r.coherence:.2f} |"
        for r in rows
    ]
    return "\n".join(lines)


__all__ = [
    "RAMP",
    "REACH_TARGETS",
    "AmplitudeRatio",
    "ShakeDemonstrations",
    "amplitude_ratio",
    "amplitude_table",
    "dominant_frequency",
    "format_table",
    "min_jerk",
    "shake_amplitude",
    "synthetic_demonstrations",
]
