"""``tpgmm-wbc view`` on bad input: one clear line on stderr and exit status 1."""

import socket
import sys

import numpy as np
import pytest

from tpgmm_wbc.cli import main
from tpgmm_wbc.learning import storage
from tpgmm_wbc.scenarios.run_files import TIME, key, save_run


def _one_line(capsys, argv) -> str:
    assert main(["view", *argv]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tpgmm-wbc: error: "), err
    return err[0]


def _tiny_run(path, **metadata):
    arrays = {"time": np.arange(3) * 0.1, "position": np.zeros((3, 3))}
    keys = {"time": TIME, "position": key(("T", 3), "m", "world", "a point")}
    return save_run(path, arrays, {"scenario": "test", "experiment": "tiny", "keys": keys, **metadata})


@pytest.mark.usefixtures("viewer_extra")
def test_a_missing_path_is_one_line(tmp_path, capsys):
    line = _one_line(capsys, [str(tmp_path / "nowhere.npz")])
    assert "PATH" in line and "does not exist" in line


@pytest.mark.usefixtures("viewer_extra")
def test_a_file_that_is_not_a_run_file_is_one_line(tmp_path, capsys):
    (tmp_path / "notes.npz").write_text("not an archive")
    assert "notes.npz" in _one_line(capsys, [str(tmp_path / "notes.npz")])


@pytest.mark.usefixtures("viewer_extra")
def test_a_run_of_a_newer_format_version_is_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(storage.VERSIONS, "run", storage.VERSIONS["run"] + 1)
    path = _tiny_run(tmp_path / "future.npz", robot="talos", base="fixed")
    monkeypatch.undo()
    assert "newer than this library reads" in _one_line(capsys, [str(path)])


@pytest.mark.usefixtures("viewer_extra")
def test_a_run_without_joint_states_or_robot_is_one_line(tmp_path, capsys):
    line = _one_line(capsys, [str(_tiny_run(tmp_path / "no_q.npz", robot="talos", base="fixed"))])
    assert "q: expected the run's joint states" in line
    line = _one_line(capsys, [str(_tiny_run(tmp_path / "no_robot.npz", robot=None))])
    assert "metadata['robot']" in line


@pytest.mark.usefixtures("viewer_extra")
def test_an_unknown_run_of_a_folder_lists_the_runs(standing_folder, capsys):
    line = _one_line(capsys, [str(standing_folder), "--run", "nope"])
    assert "--run: expected one of standing" in line


@pytest.mark.usefixtures("viewer_extra")
def test_a_port_in_use_is_one_line(standing_folder, capsys):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        line = _one_line(capsys, [str(standing_folder), "--port", str(port)])
    assert f"--port: expected a free port on 127.0.0.1, got {port}, which is in use" in line


def test_without_the_extra_the_line_says_how_to_install_it(standing_folder, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "viser", None)  # import viser raises ImportError
    assert 'pip install "tpgmm-wbc[viewer]"' in _one_line(capsys, [str(standing_folder)])


def test_a_port_out_of_range_is_refused_by_the_parser(capsys):
    with pytest.raises(SystemExit) as exit:
        main(["view", "x.npz", "--port", "70000"])
    assert exit.value.code == 2 and "1 to 65535" in capsys.readouterr().err


def test_view_help_imports_neither_the_viewer_nor_physics():
    import json
    import os
    import subprocess
    from pathlib import Path

    code = (
        "import json, sys\n"
        "from tpgmm_wbc.cli import main\n"
        "try:\n"
        "    main(['view', '--help'])\n"
        "except SystemExit:\n"
        "    pass\n"
        "print(json.dumps(sorted(sys.modules)))\n"
    )
    source = str(Path(__file__).resolve().parents[2])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, (source, os.environ.get("PYTHONPATH"))))}
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    assert "--run NAME" in result.stdout and "--host HOST" in result.stdout
    modules = json.loads(result.stdout.splitlines()[-1])
    heavy = {"viser", "mjviser", "mujoco", "pinocchio", "numpy"}
    assert [m for m in modules if m.split(".")[0] in heavy or m.startswith("tpgmm_wbc.viewer")] == []


@pytest.mark.usefixtures("viewer_extra")
def test_an_unknown_ghost_run_or_path_is_one_line(standing_folder, tmp_path, capsys):
    line = _one_line(capsys, [str(standing_folder), "--ghost-run", "nope"])
    assert "--ghost-run: expected one of standing" in line
    line = _one_line(capsys, [str(standing_folder), "--ghost", str(tmp_path / "nowhere")])
    assert "does not exist" in line
