"""The viewer in a real browser: Debian's headless ``chromium`` (software WebGL), driven
through the DevTools protocol, loads the client of ``tpgmm-wbc view`` on a short sweeping
run; the client connects and shows the run's GUI (both hands' attractor + covariance
layers), the rendered scene is not blank, and switching the two attractor layers off
changes the picture, the robot hidden, only in a small region holding a blue (left) and a
red (right) translucent ellipsoid, and back on restores it; the server then stops cleanly.

Skipped where ``chromium`` is not on PATH (CI: ``apt-get install -y chromium``)."""

import base64
import io
import json
import shutil
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from tpgmm_wbc.scenarios import sweeping

pytestmark = [
    pytest.mark.slow,
    pytest.mark.usefixtures("viewer_extra"),
    pytest.mark.skipif(shutil.which("chromium") is None, reason="no chromium on PATH (apt-get install chromium)"),
]

WINDOW = (1280, 800)
PANEL = 360  # px: viser's control panel on the right (its checkboxes change with the layers)
LOAD_TIMEOUT = 90.0  # s: the client, then the robot's meshes, in software WebGL
ATTRACTORS = ("left attractor + covariance", "right attractor + covariance")


class Browser:
    """A headless chromium and one page, through the DevTools protocol (a websocket)."""

    def __init__(self):
        from websockets.sync.client import connect  # installed with viser

        self.profile = tempfile.TemporaryDirectory()
        self.process = subprocess.Popen(
            [
                "chromium",
                "--headless=new",
                "--enable-unsafe-swiftshader",
                "--no-sandbox",
                "--remote-debugging-port=0",
                f"--user-data-dir={self.profile.name}",
                f"--window-size={WINDOW[0]},{WINDOW[1]}",
                "about:blank",
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        port_file = Path(self.profile.name) / "DevToolsActivePort"
        deadline = time.monotonic() + 30.0
        while not (port_file.exists() and port_file.read_text().strip()):
            if time.monotonic() > deadline:
                pytest.fail("chromium did not open its DevTools port")
            time.sleep(0.1)
        port = int(port_file.read_text().split()[0])
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10) as response:
            targets = json.load(response)
        page = next(t["webSocketDebuggerUrl"] for t in targets if t["type"] == "page")
        self.socket = connect(page, max_size=None, open_timeout=10)
        self.calls = 0

    def call(self, method: str, **params) -> dict:
        self.calls += 1
        self.socket.send(json.dumps({"id": self.calls, "method": method, "params": params}))
        while True:
            message = json.loads(self.socket.recv(timeout=60))
            if message.get("id") == self.calls:
                if "error" in message:
                    pytest.fail(f"DevTools {method}: {message['error']}")
                return message["result"]

    def evaluate(self, expression: str):
        return self.call("Runtime.evaluate", expression=expression, returnByValue=True)["result"].get("value")

    def text(self) -> str:
        return self.evaluate("document.body ? document.body.innerText : ''") or ""

    def screenshot(self) -> np.ndarray:
        data = base64.b64decode(self.call("Page.captureScreenshot", format="png")["data"])
        return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"))

    def close(self) -> None:
        self.socket.close()
        self.process.terminate()
        self.process.wait(timeout=10)
        self.profile.cleanup()


def click_checkbox(browser: Browser, label: str) -> None:
    """Click the GUI checkbox whose row reads ``label`` (viser draws the label beside it)."""
    clicked = browser.evaluate(
        "(() => { for (const box of document.querySelectorAll('input[type=checkbox]')) {"
        " let row = box; for (let k = 0; k < 6 && row; k++) row = row.parentElement;"
        f" if (row && row.innerText.trim() === {json.dumps(label)}) {{ box.click(); return true; }} }}"
        " return false; })()"
    )
    assert clicked, f"no checkbox {label!r}"


def settled(browser: Browser, stable: int = 3, robot: bool = True) -> np.ndarray:
    """A screenshot once ``stable`` taken a second apart agree and, with ``robot``, the robot
    is drawn (its dark links: the meshes arrive over a few seconds in software WebGL)."""
    deadline = time.monotonic() + LOAD_TIMEOUT
    shots = [browser.screenshot()]
    while time.monotonic() < deadline:
        time.sleep(1.0)
        shots = [*shots[-(stable - 1) :], browser.screenshot()]
        same = len(shots) == stable and all(np.array_equal(shots[0], shot) for shot in shots)
        if same and (not robot or dark_pixels(shots[0]) > 1000):
            return shots[0]
    pytest.fail(f"the page did not settle within {LOAD_TIMEOUT} s")


def dark_pixels(image: np.ndarray) -> int:
    return int((image.max(axis=2) < 110).sum())


def changed(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The pixels of the 3-D view (left of the panel) that differ between two screenshots."""
    return np.abs(a[:, :-PANEL].astype(int) - b[:, :-PANEL].astype(int)).max(axis=2) > 8


@pytest.fixture(scope="module")
def sweeping_folder(tmp_path_factory):
    """A short sweeping reproduction (2 demonstrations, 0.3 s): runs/reproduce.npz with covariances."""
    out = tmp_path_factory.mktemp("viewer_sweeping") / "sweeping"
    sweeping.run(out, "reproduce", duration=0.3, n_demonstrations=2, progress=False, bic=False)
    return out


def test_the_browser_shows_the_robot_and_both_ellipsoids(sweeping_folder, start_viewer, free_port, tmp_path):
    viewer = start_viewer(sweeping_folder, free_port)
    viewer.wait_ready()
    browser = Browser()
    try:
        # fixedDpr: viser lowers the pixel ratio of a slow (software WebGL) page on its own, so two
        # renders of one still scene differ at every edge (seen: 70 000 pixels)
        browser.call("Page.navigate", url=f"http://127.0.0.1:{free_port}/?fixedDpr=1")
        deadline = time.monotonic() + LOAD_TIMEOUT
        while not all(label in browser.text() for label in ATTRACTORS) and time.monotonic() < deadline:
            time.sleep(0.5)
        text = browser.text()
        assert "Connected" in text and "sweeping / reproduce" in text and "talos (fixed base)" in text
        assert all(label in text for label in ATTRACTORS), text[-1000:]
        assert browser.evaluate(
            "(() => { const b = [...document.querySelectorAll('button')].find(b => b.innerText === 'Pause');"
            " if (b) b.click(); return !!b; })()"
        )
        shown = settled(browser)
        Image.fromarray(shown).save(tmp_path / "viewer.png")  # kept with the test's files
        # not blank: the robot's dark links and the broom cover many pixels of many colours
        assert dark_pixels(shown) > 1000 and len(np.unique(shown.reshape(-1, 3), axis=0)) > 200
        # the robot hidden (the ellipsoids, about a centimetre across, sit inside its hands)
        click_checkbox(browser, "robot")
        bare = settled(browser, robot=False)
        assert dark_pixels(bare) < 0.2 * dark_pixels(shown)
        for label in ATTRACTORS:
            click_checkbox(browser, label)
        hidden = settled(browser, robot=False)
        Image.fromarray(bare).save(tmp_path / "bare.png")
        Image.fromarray(hidden).save(tmp_path / "hidden.png")
        drawn = changed(bare, hidden)
        rows, cols = np.nonzero(drawn)
        assert rows.size > 0, "the attractor layers drew nothing"
        # ... only around the hands: a small part of the picture
        height, width = shown.shape[0], shown.shape[1] - PANEL
        assert (np.ptp(rows) + 1) * (np.ptp(cols) + 1) < 0.05 * height * width
        # ... both ellipsoids: the left one's blue and the right one's red (translucent)
        r, g, b = (bare[:, :-PANEL][drawn].astype(int)[:, k] for k in range(3))
        assert (b > r + 20).sum() > 0 and (r > b + 20).sum() > 0
        for label in ATTRACTORS:
            click_checkbox(browser, label)
        restored = settled(browser, robot=False)
        Image.fromarray(restored).save(tmp_path / "restored.png")
        assert changed(bare, restored).sum() < 0.1 * rows.size
    finally:
        browser.close()
        code, err = viewer.stop()
    assert code == 0, err
