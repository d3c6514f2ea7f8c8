"""``tpgmm-wbc view`` as a process: it serves Viser's client page over HTTP on the port
asked for and stops cleanly on SIGINT (Ctrl-C)."""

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

SOURCE = Path(__file__).resolve().parents[2]
START_TIMEOUT = 90.0  # s: loading the robot and the first render on a shared machine
STOP_TIMEOUT = 10.0  # s


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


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


@pytest.mark.usefixtures("viewer_extra")
def test_the_viewer_serves_the_client_and_stops_on_sigint(standing_folder):
    viewer = Viewer(standing_folder, free_port())
    try:
        page = viewer.wait_ready()
    finally:
        code, err = viewer.stop()
    assert "<html" in page.lower() and "viser" in page.lower()
    assert code == 0, err
    assert "tpgmm-wbc view: stopped" in err
    assert any(f"viewing {standing_folder / 'runs' / 'standing.npz'}" in line for line in viewer.lines)
