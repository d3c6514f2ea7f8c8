"""Short recorded runs shared by the viewer's tests (made once per session)."""

import importlib.util
import os
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path

import pytest

from tpgmm_wbc.scenarios import talos_standing

SOURCE = Path(__file__).resolve().parents[2]
START_TIMEOUT = 90.0  # s: loading the robot and the first render on a shared machine
STOP_TIMEOUT = 10.0  # s

#: Whether the optional extra (viser, mjviser) is installed.
HAS_VIEWER = all(importlib.util.find_spec(m) is not None for m in ("viser", "mjviser"))


@pytest.fixture
def viewer_extra():
    """Skip a test that needs the optional extra where it is not installed."""
    if not HAS_VIEWER:
        pytest.skip('the viewer extra (viser, mjviser) is not installed: pip install ".[viewer]"')


@pytest.fixture(scope="session")
def standing_folder(tmp_path_factory):
    """A talos_standing output folder: 0.1 s on Talos's floating base (runs/standing.npz)."""
    out = tmp_path_factory.mktemp("viewer") / "talos_standing"
    talos_standing.run(out, duration=0.1, progress=False)
    return out


class Viewer:
    """``tpgmm-wbc view PATH --port PORT`` in a subprocess, its stdout read by a thread."""

    def __init__(self, path: Path, port: int):
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, (str(SOURCE), os.environ.get("PYTHONPATH"))))}
        command = [sys.executable, "-m", "tpgmm_wbc.cli", "view", str(path), "--port", str(port)]
        self.port = port
        self.process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        self.lines: list[str] = []
        self._reader = threading.Thread(target=lambda: self.lines.extend(self.process.stdout), daemon=True)
        self._reader.start()

    def wait_ready(self) -> str:
        """The client page at ``http://127.0.0.1:PORT/`` once the viewer said it is ready
        (its ``open http://...`` line); fails if the process ends or the time runs out."""
        deadline = time.monotonic() + START_TIMEOUT
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                pytest.fail(f"the viewer exited with {self.process.returncode}: {self.process.stderr.read()[-500:]}")
            if any(line.startswith("open http") for line in self.lines):
                with urllib.request.urlopen(f"http://127.0.0.1:{self.port}/", timeout=5) as response:
                    return response.read().decode("utf-8", "replace")
            time.sleep(0.2)
        pytest.fail(f"the viewer was not ready within {START_TIMEOUT} s")

    def stop(self) -> tuple[int, str]:
        """SIGINT, then its exit status and stderr (fails if it outlives ``STOP_TIMEOUT``)."""
        self.process.send_signal(signal.SIGINT)
        try:
            self.process.wait(timeout=STOP_TIMEOUT)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
            pytest.fail(f"the viewer did not stop within {STOP_TIMEOUT} s of SIGINT")
        self._reader.join(timeout=STOP_TIMEOUT)
        return self.process.returncode, self.process.stderr.read()


@pytest.fixture
def start_viewer():
    """``start_viewer(path, port) -> Viewer`` (a subprocess); any still running is killed at the end."""
    started: list[Viewer] = []

    def start(path: Path, port: int) -> Viewer:
        started.append(Viewer(path, port))
        return started[-1]

    yield start
    for viewer in started:
        if viewer.process.poll() is None:
            viewer.process.kill()
            viewer.process.wait()


@pytest.fixture
def free_port() -> int:
    """A TCP port of 127.0.0.1 free a moment ago."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@pytest.fixture(scope="session")
def short_standing_folder(tmp_path_factory):
    """A second, shorter talos_standing folder (0.05 s, a smaller circle): the ghost run."""
    out = tmp_path_factory.mktemp("viewer") / "talos_standing_short"
    talos_standing.run(out, duration=0.05, radius=0.02, progress=False)
    return out
