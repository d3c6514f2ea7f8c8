"""The command line runs a scenario end to end, reports errors in one line, and refuses what it
cannot do."""

import io
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import tpgmm_wbc
from tpgmm_wbc.cli import main

# The source tree of the package under test, for the subprocess.
SOURCE = Path(tpgmm_wbc.__file__).resolve().parents[1]

# Quick variants of the scenarios (short durations, few weight pairs).
QUICK = {
    "priorities": ["demonstrate"],
    "two_frames": [],
    "planar_priorities": ["--pairs", "2"],
    "talos_standing": ["--duration", "0.2"],
}


@pytest.fixture
def quick(monkeypatch):
    """planar_priorities with at most 100 ticks per weight pair (the CLI is tested, not the
    numbers: tests/control/test_planar_priorities.py checks those)."""
    from tpgmm_wbc.scenarios import planar_priorities

    monkeypatch.setattr(planar_priorities, "MAX_TICKS", 100)


def _files(folder: Path) -> list[str]:
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file())


class _Terminal(io.StringIO):
    """A stderr that says it is a terminal."""

    def isatty(self) -> bool:
        return True


def test_run_two_frames_writes_metrics_and_figure(tmp_path, capsys):
    assert main(["run", "two_frames", "--out", str(tmp_path)]) == 0
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert (tmp_path / "two_frames.png").stat().st_size > 10_000
    # Reproductions with the demonstrations' own frames stay near them (paths ~1.2 m long).
    assert max(metrics["own_frames_rmse_m"]) < 0.1
    assert "wrote" in capsys.readouterr().out


def test_unknown_scenario_and_impossible_video_are_refused(tmp_path):
    with pytest.raises(SystemExit):
        main(["run", "no_such_scenario"])
    with pytest.raises(SystemExit):
        main(["run", "two_frames", "--video", "--out", str(tmp_path)])


# --------------------------------------------------------------------------- errors


def test_an_unknown_experiment_is_refused_by_the_parser(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["run", "sweeping", "nosuch", "--out", str(tmp_path / "out")])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert "invalid choice: 'nosuch'" in err and "Traceback" not in err
    assert all(name in err for name in ("reproduce", "perturb", "extrapolate", "all"))
    assert not (tmp_path / "out").exists()


def test_an_unwritable_output_folder_is_one_line_and_exit_1(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    assert main(["run", "two_frames", "--out", str(blocker / "sub")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("tpgmm-wbc: error: ") and err.count("\n") == 1, err
    assert "Not a directory" in err and str(blocker) in err and "Traceback" not in err
    assert blocker.read_text() == "not a folder"


def test_a_typed_error_is_one_line_and_exit_1(tmp_path, monkeypatch, capsys):
    """A robots folder without the robot: the stack file's typed error, in one line."""
    empty = tmp_path / "robots"
    empty.mkdir()
    monkeypatch.setenv("TPGMM_WBC_ROBOTS_DIR", str(empty))
    assert main(["run", "talos_standing", "--out", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("tpgmm-wbc: error: ") and err.count("\n") == 1, err
    assert "talos" in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()
    assert sorted(os.listdir(tmp_path)) == ["robots"]  # no staging folder left behind


def test_debug_shows_the_traceback(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    with pytest.raises(NotADirectoryError):
        main(["run", "two_frames", "--out", str(blocker / "sub"), "--debug"])


def test_an_empty_out_is_refused(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exit_:
        main(["run", "two_frames", "--out", ""])
    assert exit_.value.code == 2
    assert "--out" in capsys.readouterr().err
    assert os.listdir(tmp_path) == []


# --------------------------------------------------------------------------- help


def test_help_imports_no_scenario_and_no_physics():
    code = (
        "import json, sys\n"
        "from tpgmm_wbc.cli import main\n"
        "for argv in (['--help'], ['run', '--help'], ['run', 'sweeping', '--help']):\n"
        "    try:\n"
        "        main(argv)\n"
        "    except SystemExit:\n"
        "        pass\n"
        "print(json.dumps(sorted(sys.modules)))\n"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, (str(SOURCE), os.environ.get("PYTHONPATH"))))}
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    modules = json.loads(result.stdout.splitlines()[-1])
    heavy = {"mujoco", "pinocchio", "mink", "numpy", "scipy", "matplotlib", "tqdm"}
    loaded = [m for m in modules if m.split(".")[0] in heavy or m.startswith("tpgmm_wbc.scenarios")]
    assert loaded == []
    assert "tpgmm_wbc.cli" in modules


@pytest.mark.parametrize(
    "scenario, present, absent",
    [
        ("sweeping", ["reproduce", "perturb", "extrapolate", "--video", "--viewer", "--duration"], ["--pairs"]),
        ("two_frames", ["--components"], ["--video", "--viewer", "reproduce"]),
        ("shaking", ["reproduce", "ablation", "null_space", "--video", "--duration", "--demonstrations"], ["--viewer"]),
        ("priorities", ["demonstrate", "reproduce", "transfer", "switch"], ["--viewer", "--video"]),
        ("planar_priorities", ["--pairs"], ["--video", "--viewer"]),
        ("talos_standing", ["--duration", "--radius", "--frequency", "--video"], ["--viewer", "reproduce"]),
    ],
)
def test_each_scenario_has_its_own_help(scenario, present, absent, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["run", scenario, "--help"])
    assert exit_.value.code == 0
    text = capsys.readouterr().out
    assert all(word in text for word in [*present, "--out", "--json", "--debug"]), text
    assert not any(word in text for word in absent), text


def test_the_parser_offers_exactly_the_shaking_and_priorities_experiments():
    from tpgmm_wbc.cli import PRIORITIES_EXPERIMENTS, SHAKING_EXPERIMENTS
    from tpgmm_wbc.scenarios import priorities, shaking

    assert SHAKING_EXPERIMENTS == shaking.EXPERIMENTS
    assert PRIORITIES_EXPERIMENTS == priorities.EXPERIMENTS


def test_the_parser_offers_exactly_the_sweeping_experiments(tmp_path, monkeypatch, capsys):
    from tpgmm_wbc.scenarios import sweeping

    calls = []

    def fake_run(**options):
        calls.append(options)
        return {"files": ["metrics.json"]}

    monkeypatch.setattr(sweeping, "run", fake_run)
    monkeypatch.setattr(sweeping, "summary", lambda metrics: "SWEEPING SUMMARY")
    for experiment in (*sweeping.EXPERIMENTS, "all"):
        assert main(["run", "sweeping", experiment, "--duration", "2", "--out", str(tmp_path)]) == 0
        assert calls[-1]["experiment"] == experiment and calls[-1]["duration"] == 2.0
        assert calls[-1]["out_dir"] == str(tmp_path)
        assert "SWEEPING SUMMARY" in capsys.readouterr().out
    assert main(["run", "sweeping", "--video", "--out", str(tmp_path)]) == 0
    assert calls[-1]["experiment"] == "all" and calls[-1]["video"] is True and calls[-1]["duration"] is None


# --------------------------------------------------------------------------- summaries and progress


@pytest.mark.parametrize("scenario", sorted(QUICK))
def test_every_scenario_prints_a_summary_and_json_on_request(scenario, quick, tmp_path, capsys):
    out = tmp_path / "summary"
    assert main(["run", scenario, *QUICK[scenario], "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert not printed.lstrip().startswith("{") and '": ' not in printed, printed
    assert printed.startswith(scenario) and len(printed.splitlines()) <= 10, printed
    metrics = json.loads((out / "metrics.json").read_text())
    assert _files(out) == sorted(metrics["files"]) and "metrics.json" in metrics["files"]
    assert f"wrote {out}" in printed

    out = tmp_path / "json"
    assert main(["run", scenario, *QUICK[scenario], "--json", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out) == json.loads((out / "metrics.json").read_text())
    assert f"wrote {out}" in captured.err


@pytest.mark.parametrize("scenario", ["planar_priorities", "talos_standing"])
def test_progress_only_on_a_terminal(scenario, quick, tmp_path, monkeypatch, capsys):
    assert main(["run", scenario, *QUICK[scenario], "--json", "--out", str(tmp_path / "log")]) == 0
    err = capsys.readouterr().err
    assert "\r" not in err and "%|" not in err
    terminal = _Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    assert main(["run", scenario, *QUICK[scenario], "--json", "--out", str(tmp_path / "tty")]) == 0
    assert "%|" in terminal.getvalue() and "100" in terminal.getvalue()
