"""The sweeping scenario's progress (a tqdm bar on a terminal, nothing in a log) and an
interrupted rerun, without the 90 s of the real scenario: the demonstrations are replaced by a
stub that reports progress and is then interrupted."""

import io
import os
import subprocess
import sys
from pathlib import Path

import pytest

import tpgmm_wbc
from tpgmm_wbc.scenarios import sweeping

# The source tree of the package under test, for the subprocess.
SOURCE = Path(tpgmm_wbc.__file__).resolve().parents[1]


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def _interrupted_demonstrations(scene, areas, seed=1, progress=None):
    progress(0, 0.5)
    progress(1, 0.25)
    raise KeyboardInterrupt


@pytest.fixture
def interrupted(monkeypatch):
    monkeypatch.setattr(sweeping, "build_scene", lambda: None)
    monkeypatch.setattr(sweeping, "demonstrations", _interrupted_demonstrations)


def test_no_progress_in_a_log(tmp_path):
    """stderr redirected to a file (a log, not a terminal): no bar, no \\r updates."""
    script = (
        "import sys\n"
        "from tpgmm_wbc.scenarios import sweeping\n"
        "def demonstrations(scene, areas, seed=1, progress=None):\n"
        "    progress(0, 0.5)\n"
        "    progress(1, 0.25)\n"
        "    raise KeyboardInterrupt\n"
        "sweeping.build_scene = lambda: None\n"
        "sweeping.demonstrations = demonstrations\n"
        "try:\n"
        "    sweeping.run(sys.argv[1], 'reproduce')\n"
        "except KeyboardInterrupt:\n"
        "    print('interrupted')\n"
    )
    log = tmp_path / "stderr.log"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, (str(SOURCE), os.environ.get("PYTHONPATH"))))}
    with open(log, "w") as stderr:
        result = subprocess.run(
            [sys.executable, "-c", script, str(tmp_path / "out")], stdout=subprocess.PIPE, stderr=stderr, env=env
        )
    assert result.returncode == 0 and result.stdout == b"interrupted\n"
    assert log.read_text() == ""


def test_progress_bar_on_a_terminal(interrupted, tmp_path, monkeypatch):
    terminal = _Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    with pytest.raises(KeyboardInterrupt):
        sweeping.run(tmp_path / "out", "reproduce")
    shown = terminal.getvalue()
    assert "%|" in shown and "demonstration 2/4" in shown


def test_an_interrupted_rerun_keeps_the_old_folder(interrupted, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "metrics.json").write_text('{"scenario": "sweeping"}')
    (out / "fig_4_5_positions.png").write_bytes(b"old figure")
    with pytest.raises(KeyboardInterrupt):
        sweeping.run(out, "reproduce", progress=False)
    assert sorted(os.listdir(out)) == ["fig_4_5_positions.png", "metrics.json"]
    assert (out / "metrics.json").read_text() == '{"scenario": "sweeping"}'
    assert os.listdir(tmp_path) == ["out"]
