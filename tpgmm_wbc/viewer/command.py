"""``tpgmm-wbc view PATH [--run NAME] [--port P] [--host H]``: serve a run's replay until Ctrl-C."""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Callable

from .scene import robot_of
from .source import open_run

EXPOSED_WARNING = (
    "tpgmm-wbc view: warning: serving on {host}:{port}, reachable from other machines; the viewer has no authentication"
)


def view(
    path: str,
    run: str | None = None,
    host: str = "127.0.0.1",
    port: int = 8080,
    ghost: str | None = None,
    ghost_run: str | None = None,
) -> int:
    """Load the run, start the viewer, block until SIGINT (Ctrl-C) or SIGTERM; returns 0
    (130 when interrupted while loading).

    ``ghost`` (a run file or folder) and/or ``ghost_run`` (a run of that folder, or of
    ``path``'s folder without ``ghost``) name a second run drawn as a ghost (:mod:`.ghost`).

    Raises:
        the typed errors of :func:`.source.open_run`, :func:`.scene.robot_of`,
        :class:`.replay.Replay` (no joint states), :class:`.errors.PortInUseError` and
        :class:`.errors.MissingExtraError` (checked first, before anything is loaded).
    """
    from .server import ViewerApp, require_extra

    require_extra()
    source = open_run(path, run)
    second = None
    if ghost is not None or ghost_run is not None:
        second = open_run(ghost if ghost is not None else source.folder or source.path, ghost_run, "--ghost-run")
    try:
        app = ViewerApp(source, robot_of(source), host=host, port=port, ghost=second)
    except KeyboardInterrupt:  # Ctrl-C while loading: the server (if started) is stopped
        print("tpgmm-wbc view: interrupted while loading", file=sys.stderr)
        return 130
    if host not in ("127.0.0.1", "localhost", "::1"):
        print(EXPOSED_WARNING.format(host=host, port=port), file=sys.stderr)
    others = f"; other runs: {', '.join(source.others)} (--run NAME)" if source.others else ""
    print(f"viewing {source.path} ({len(app.replay)} frames, {app.replay.duration:.3g} s){others}")
    if second is not None:
        print(f"ghost {second.path} ({len(app.ghost_replay)} frames, {app.ghost_replay.duration:.3g} s)")
    print(f"open http://{'127.0.0.1' if host in ('0.0.0.0', '::') else host}:{port}/ (Ctrl-C to stop)", flush=True)
    serve_until_signal(app.serve)
    print("tpgmm-wbc view: stopped", file=sys.stderr)
    return 0


def serve_until_signal(serve: Callable[[threading.Event], None]) -> None:
    """Run ``serve(stop)`` with ``stop`` set on SIGINT (Ctrl-C) or SIGTERM (the handlers
    restored after)."""
    stop = threading.Event()
    previous = {s: signal.signal(s, lambda *_: stop.set()) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        serve(stop)
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


__all__ = ["serve_until_signal", "view"]
