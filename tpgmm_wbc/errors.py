"""Typed errors of tpgmm-wbc.

Every error raised for bad input names the input and says what was expected, so that a
user reading a traceback knows which argument (or which file and key) to fix. All of them
derive from :class:`TpgmmWbcError`; the input errors also derive from :class:`ValueError`
so that generic ``except ValueError`` handlers keep working.
"""

from __future__ import annotations


class TpgmmWbcError(Exception):
    """Base class of every error raised by tpgmm-wbc."""


class InputError(TpgmmWbcError, ValueError):
    """An input does not have the expected form.

    Args:
        name: name of the offending input, as the caller knows it (e.g. ``"data"``,
            ``"task_parameters[1].A"``).
        expected: what was expected, in words (e.g. ``"shape (N, 15)"``).
        got: what was received, in words; optional.
    """

    def __init__(self, name: str, expected: str, got: str | None = None):
        self.name = name
        self.expected = expected
        self.got = got
        message = f"{name}: expected {expected}"
        if got is not None:
            message += f", got {got}"
        super().__init__(message)


class ShapeError(InputError):
    """An array has the wrong number of dimensions or the wrong size along one."""


class NonFiniteError(InputError):
    """An array contains NaN or infinity."""


class QuaternionError(InputError):
    """A quaternion is not of unit norm, or a sequence of them is not sign-continuous."""


class SingularMatrixError(InputError):
    """A matrix that must be inverted (or factorised) is singular or not positive definite."""


class DegenerateDataError(InputError):
    """Data cannot support the requested model (too few points, zero-variance dimensions)."""


class FileFormatError(TpgmmWbcError, ValueError):
    """A file is truncated, of a foreign format, or of a newer format version.

    Args:
        path: the file.
        problem: what is wrong with it, in words.
    """

    def __init__(self, path: object, problem: str):
        self.path = path
        self.problem = problem
        super().__init__(f"{path}: {problem}")
