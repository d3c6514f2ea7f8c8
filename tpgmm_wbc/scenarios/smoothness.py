"""How much of a recorded motion rings: the share of its variance above a frequency.

A robot that executes a smooth skill moves at the skill's tempo (a sweep of 8 s has its
energy below 1 Hz); an under-damped joint layer adds a few percent at its resonance (2 Hz
for soft arms). The measure: the Hann-windowed power spectrum of the mean-removed signal,
summed over its components, and the fraction of it above ``cutoff``.
"""

from __future__ import annotations

import numpy as np

from ..checks import as_array, check_positive
from ..errors import InputError

#: Hz: the band above which a sweeping hand's motion counts as ringing (issue 14).
RINGING_CUTOFF = 1.5


def high_frequency_share(signal: object, dt: float, cutoff: float = RINGING_CUTOFF) -> float:
    """Fraction in [0, 1] of ``signal``'s power above ``cutoff`` Hz.

    Args:
        signal: (T,) or (T, d) samples every ``dt`` s (e.g. a hand's positions, m).
        dt: sampling period, s.
        cutoff: Hz, below the Nyquist frequency ``1 / (2 dt)``.

    Returns:
        ``sum_{f > cutoff} |X(f)|^2 / sum_{f > 0} |X(f)|^2`` with ``X`` the real FFT of the
        Hann-windowed, mean-removed signal, summed over the ``d`` components (0 for a
        constant signal).
    """
    x = np.asarray(signal, dtype=float)
    x = as_array(x[:, None] if x.ndim == 1 else x, "signal", (None, None))
    dt = check_positive(dt, "dt")
    cutoff = check_positive(cutoff, "cutoff")
    if x.shape[0] < 8:
        raise InputError("signal", "at least 8 samples", f"{x.shape[0]}")
    if cutoff >= 0.5 / dt:
        raise InputError("cutoff", f"a frequency below the Nyquist frequency {0.5 / dt:g} Hz", f"{cutoff:g} Hz")
    window = np.hanning(x.shape[0])[:, None]
    spectrum = np.abs(np.fft.rfft((x - x.mean(axis=0)) * window, axis=0)) ** 2
    frequency = np.fft.rfftfreq(x.shape[0], dt)
    total = spectrum[frequency > 0].sum()
    if total <= 0.0:
        return 0.0
    return float(spectrum[frequency > cutoff].sum() / total)
