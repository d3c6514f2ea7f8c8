"""Progress of a scenario over named stages: a ``tqdm`` bar on stderr, on a terminal only.

In a log (stderr redirected to a file or a pipe) nothing is written: no ``\\r`` updates."""

from __future__ import annotations

import sys
from collections.abc import Sequence
from types import TracebackType
from typing import TextIO


def is_terminal(stream: TextIO | None) -> bool:
    """Whether ``stream`` is an open terminal."""
    try:
        return bool(stream is not None and stream.isatty())
    except (AttributeError, ValueError):  # no isatty, or closed
        return False


class Progress:
    """Overall fraction done over ``stages``, with the current stage's name.

    Args:
        stages: the names of the stages, in order.
        enabled: False: never shown. True: shown if ``stream`` is a terminal.
        stream: default ``sys.stderr`` (at construction).

    Call it with the fraction of the current stage done; :meth:`at` moves to another stage,
    :meth:`next` to the next one; :meth:`close` (or the end of a ``with`` block) ends the bar.
    """

    def __init__(self, stages: Sequence[str], enabled: bool = True, stream: TextIO | None = None):
        self.stages = list(stages) or [""]
        self.stream = sys.stderr if stream is None else stream
        self.enabled = bool(enabled) and is_terminal(self.stream)
        self.index = 0
        self._bar = None
        if self.enabled:
            from tqdm import tqdm

            self._bar = tqdm(
                total=len(self.stages),
                file=self.stream,
                bar_format="{percentage:5.1f}%|{bar:30}| {desc} {elapsed}",
                desc=self.stages[0],
                mininterval=0.2,
            )

    def __call__(self, fraction: float) -> None:
        if self._bar is None:
            return
        done = self.index + min(max(float(fraction), 0.0), 1.0)
        self._bar.set_description_str(self.stages[min(self.index, len(self.stages) - 1)], refresh=False)
        self._bar.update(done - self._bar.n)

    def at(self, index: int, fraction: float) -> None:
        """Stage ``index`` is ``fraction`` done."""
        self.index = index
        self(fraction)

    def next(self) -> None:
        self.at(self.index + 1, 0.0)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def __enter__(self) -> Progress:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()


__all__ = ["Progress", "is_terminal"]
