"""Input checks at the public boundary: shapes and finiteness, with named errors.

Library functions call :func:`as_array` on every array argument before computing with it,
so bad input fails early with an error that names the argument instead of producing NaN
deep inside a computation.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .errors import InputError, NonFiniteError, ShapeError

# A shape pattern: ints are required sizes, None accepts any size, and a leading "..."
# accepts any number of leading (batch) axes.
ShapePattern = Sequence["int | None | type[Ellipsis]"]
# Up to this many entries, Python's sum of an array's entries as a list is faster than
# numpy's reduction, whose cost is its call (here 0.43 against 1.25 us for 9 entries, 0.88
# against 1.31 us for 32; even at 48).
SMALL = 32


def entry_sum(array: np.ndarray) -> float:
    """The sum of ``array``'s entries: finite iff every entry is finite, unless finite
    entries overflow it. The per-tick finiteness test (a NaN or infinity makes any sum NaN
    or infinite), computed the faster way for the array's size."""
    if array.size <= SMALL:
        return sum((array if array.ndim == 1 else array.ravel()).tolist())
    return array.sum()


def _describe(pattern: ShapePattern) -> str:
    parts = ["..." if p is Ellipsis else ("*" if p is None else str(p)) for p in pattern]
    return "shape (" + ", ".join(parts) + ")"


def as_array(value: object, name: str, shape: ShapePattern | None = None) -> np.ndarray:
    """Return ``value`` as a finite float64 array of the given shape pattern.

    Args:
        value: anything ``numpy.asarray`` accepts.
        name: the argument's name, used in the error message.
        shape: e.g. ``(None, 3)`` for N x 3, ``(..., 4)`` for any leading axes then 4.

    Raises:
        ShapeError: if the shape does not match ``shape``.
        NonFiniteError: if any element is NaN or infinite.
    """
    if type(value) is np.ndarray and value.dtype == np.float64:
        array = value  # what np.asarray would return, without its call (per-tick arguments)
    else:
        try:
            array = np.asarray(value, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ShapeError(name, "a numeric array", f"{type(value).__name__} ({exc})") from None
    # A pattern of sizes only that equals the shape needs no matching (the common case).
    if shape is not None and array.shape != shape:
        check_shape(array, name, shape)
    # A finite sum means finite entries (a NaN or infinity makes any sum NaN or infinite);
    # only a non-finite sum (which may be an overflow of finite entries) needs the
    # elementwise test: one numpy call instead of two on the per-tick path.
    if not math.isfinite(entry_sum(array)) and not np.isfinite(array).all():
        bad = np.argwhere(~np.isfinite(array))[0]
        raise NonFiniteError(name, "finite values", f"{array[tuple(bad)]} at index {tuple(int(i) for i in bad)}")
    return array


def check_shape(array: np.ndarray, name: str, shape: ShapePattern) -> None:
    """Raise :class:`ShapeError` unless ``array.shape`` matches the pattern ``shape``."""
    pattern = list(shape)
    actual = array.shape
    if pattern and pattern[0] is Ellipsis:
        tail = pattern[1:]
        ok = len(actual) >= len(tail) and all(
            p is None or p == a for p, a in zip(tail, actual[len(actual) - len(tail) :])
        )
    else:
        ok = len(actual) == len(pattern) and all(p is None or p == a for p, a in zip(pattern, actual))
    if not ok:
        raise ShapeError(name, _describe(pattern), f"shape {tuple(actual)}")


def check_positive(value: float, name: str) -> float:
    """Return ``value`` as a float if it is finite and > 0, else raise :class:`InputError`."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise InputError(name, "a positive number", repr(value)) from None
    if not (0.0 < number < math.inf):  # also False for NaN
        raise InputError(name, "a positive finite number", repr(value))
    return number
