"""Per-tick observers of the scenarios' reproductions: ``observer(sim, skill)`` called after
every control tick (a video writer, the MuJoCo viewer, the browser viewer's live hook)."""

from __future__ import annotations

from collections.abc import Callable

Observer = Callable[[object, object], None]


def both(first: Observer | None, second: Observer | None) -> Observer | None:
    """One observer calling ``first`` then ``second``; either may be None (None if both are)."""
    if first is None or second is None:
        return first or second

    def observe(sim, skill) -> None:
        first(sim, skill)
        second(sim, skill)

    return observe


__all__ = ["Observer", "both"]
