"""What the live viewer costs a running simulation (``tpgmm-wbc run sweeping reproduce --view``).

A short sweeping reproduction (two demonstrations, K = 10, Talos, 2 ms ticks) runs with the
live viewer's hook (:meth:`tpgmm_wbc.viewer.live.LiveView.observe`) wrapped in a timer, once
with no browser connected and, with ``--browser``, once with Debian's headless chromium
showing the page (the server then serialises and sends every update). Reported: the hook's
median and 99th-percentile time per tick, its median on the ticks where it redrew the scene
(at most :data:`tpgmm_wbc.viewer.live.RATE` times a second of wall time), and its share of the
reproduction's wall time (from the first hook call to the last; the first call, which builds
the scene, left out of all three).

Run: ``MUJOCO_GL=egl OPENBLAS_NUM_THREADS=1 python benchmarks/bench_live.py [--duration S] [--browser]``
(needs the viewer extra; about 40 s).
"""

from __future__ import annotations

import argparse
import shutil
import socket
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from tpgmm_wbc.scenarios import sweeping
from tpgmm_wbc.viewer.live import LiveView


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


class TimedHook:
    """``live.observe`` with its wall time per call and whether it redrew."""

    def __init__(self, live: LiveView):
        self.live = live
        self.times: list[float] = []
        self.redrew: list[bool] = []
        self.first = self.last = None

    def __call__(self, sim, skill=None) -> None:
        before = self.live.redraws
        start = time.perf_counter()
        self.live.observe(sim, skill)
        end = time.perf_counter()
        self.first = start if self.first is None else self.first
        self.last = end
        self.times.append(end - start)
        self.redrew.append(self.live.redraws != before)

    def report(self, label: str) -> None:
        # without the first call: it builds the scene (the model's meshes, about 1 s)
        t = np.array(self.times[1:]) * 1e6
        redraws = t[np.array(self.redrew[1:])]
        wall = self.last - self.first - self.times[0]
        print(
            f"{label:>10}: {len(t)} ticks, hook median {np.median(t):6.1f} us, p99 {np.percentile(t, 99):7.1f} us; "
            f"{len(redraws)} redraws, median {np.median(redraws):7.1f} us; "
            f"{t.sum() * 1e-6:.3f} s of {wall:.2f} s wall ({100 * t.sum() * 1e-6 / wall:.1f} %)"
        )


def run(duration: float, browser: bool) -> None:
    live = LiveView(port=free_port(), title="bench")
    hook = TimedHook(live)
    chromium, profile = None, None
    if browser:
        if shutil.which("chromium") is None:
            raise SystemExit("--browser needs chromium on PATH (apt-get install chromium)")
        profile = tempfile.TemporaryDirectory()
        chromium = subprocess.Popen(
            [
                "chromium",
                "--headless=new",
                "--enable-unsafe-swiftshader",
                "--no-sandbox",
                f"--user-data-dir={profile.name}",
                live.url,
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    out = Path(tempfile.mkdtemp()) / "sweeping"
    try:
        sweeping.run(out, "reproduce", duration=duration, n_demonstrations=2, progress=False, bic=False, live=hook)
    finally:
        live.close()
        if chromium is not None:
            chromium.terminate()
            chromium.wait(timeout=10)
            profile.cleanup()
    hook.report("browser" if browser else "no client")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=4.0, help="s of the reproduction (default 4)")
    parser.add_argument("--browser", action="store_true", help="also with a headless chromium on the page")
    args = parser.parse_args()
    run(args.duration, browser=False)
    if args.browser:
        run(args.duration, browser=True)


if __name__ == "__main__":
    main()
