"""The boundary checks (tpgmm_wbc.checks): the per-tick finiteness sum agrees with numpy on
every size, and a NaN or infinity anywhere is caught by as_array with its index."""

import math

import numpy as np
import pytest

from tpgmm_wbc.checks import SMALL, as_array, entry_sum
from tpgmm_wbc.errors import NonFiniteError


@pytest.mark.parametrize("shape", [(0,), (1,), (7,), (3, 3), (SMALL,), (SMALL + 1,), (4, 4, 3), (200,)])
def test_entry_sum_is_numpy_sum_to_rounding(shape):
    """Both ways of summing (a Python sum below SMALL entries, numpy's above) give numpy's sum
    to rounding, for any number of axes."""
    values = np.random.default_rng(0).normal(size=shape)
    assert entry_sum(values) == pytest.approx(float(values.sum()), rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("size", [1, 9, SMALL, SMALL + 1, 500])
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_one_bad_entry_anywhere_makes_the_sum_not_finite(size, bad):
    rng = np.random.default_rng(1)
    for index in {0, size // 2, size - 1}:
        values = rng.normal(size=size)
        values[index] = bad
        assert not math.isfinite(entry_sum(values))
        assert not math.isfinite(entry_sum(values.reshape(1, size)))


def test_as_array_names_the_bad_entry_and_accepts_an_overflowing_sum():
    """A NaN at (1, 2) of a 3 x 3 array is named with its index; finite entries whose sum
    overflows pass (the elementwise test decides)."""
    values = np.eye(3)
    values[1, 2] = np.nan
    with pytest.raises(NonFiniteError, match=r"\(1, 2\)"):
        as_array(values, "covariance", (3, 3))
    huge = np.full(4, 1e308)
    assert as_array(huge, "target") is huge
