"""How fast a shake GMR over time holds (scenarios/shaking/amplitude.py)."""

from __future__ import annotations

import numpy as np
import pytest

from tpgmm_wbc.errors import InputError
from tpgmm_wbc.scenarios.shaking.amplitude import (
    amplitude_ratio,
    amplitude_table,
    dominant_frequency,
    format_table,
    shake_amplitude,
    synthetic_demonstrations,
)

FREQUENCIES = (0.25, 0.5, 0.75, 1.0, 1.5)


@pytest.fixture(scope="module")
def table_k10():
    return amplitude_table(FREQUENCIES, components=(10,))


def test_slow_shake_is_held(table_k10):
    slow = table_k10[0]
    assert slow.frequency == 0.25 and slow.n_components == 10
    assert 0.9 < slow.amplitude_ratio < 1.1  # measured 1.03
    assert abs(slow.frequency_ratio - 1.0) < 0.1  # measured 1.06


def test_ratio_falls_with_frequency(table_k10):
    ratios = [r.amplitude_ratio for r in table_k10]
    assert all(a > b for a, b in zip(ratios, ratios[1:])), ratios  # measured 1.03 0.92 0.31 0.14 0.00
    assert ratios[-1] < 0.2


def test_more_components_hold_a_faster_shake():
    demos = synthetic_demonstrations(1.0)
    k10, k20 = (amplitude_ratio(1.0, k, demonstrations=demos) for k in (10, 20))
    assert k20.amplitude_ratio > k10.amplitude_ratio + 0.2  # measured 0.57 vs 0.14
    assert abs(k20.frequency_ratio - 1.0) < 0.05  # measured 0.98
    assert k20.components_in_shake > k10.components_in_shake
    text = format_table([k10, k20])
    assert text.count("\n") == 3 and "| 1 | 20 |" in text


def test_demonstrations_vary_and_align():
    demos = synthetic_demonstrations(0.5, n=6, seed=4)
    lengths = [len(q) for q in demos.raw]
    assert len(set(lengths)) == 6  # their own timing
    assert demos.joints.shape == (6, lengths[demos.alignment.reference], 2)
    # Aligned, the shakes are in phase: the mean demonstration keeps their mean amplitude.
    t, w = demos.time, demos.window
    amplitudes = [shake_amplitude(t[w], q[w], demos.shake_frequency) for q in demos.joints]
    mean = shake_amplitude(t[w], demos.joints.mean(axis=0)[w], demos.shake_frequency)
    assert np.allclose(mean, np.mean(amplitudes, axis=0), rtol=0.02)
    assert np.ptp(amplitudes) > 0.01  # their own amplitude (rad)
    assert abs(dominant_frequency(t[w], demos.joints[0][w], 0.5) / demos.shake_frequency - 1.0) < 0.01


def test_amplitude_and_frequency_of_a_known_sine():
    t = np.linspace(0.0, 3.0, 301)
    q = np.c_[0.3 + 0.1 * t + 0.2 * np.sin(2 * np.pi * 0.8 * t + 0.4)]
    assert shake_amplitude(t, q, 0.8) == pytest.approx([0.2], abs=1e-9)
    assert dominant_frequency(t, q, 0.7) == pytest.approx(0.8, rel=0.003)


def test_bad_options_raise_named_errors():
    with pytest.raises(InputError, match="frequency"):
        synthetic_demonstrations(0.0)
    with pytest.raises(InputError, match="shake_start"):
        synthetic_demonstrations(1.0, shake_start=13.0)
    with pytest.raises(InputError, match="timing_spread"):
        synthetic_demonstrations(1.0, timing_spread=1.5)
    demos = synthetic_demonstrations(0.5, n=2)
    with pytest.raises(InputError, match="demonstrations"):
        amplitude_ratio(1.0, demonstrations=demos)
