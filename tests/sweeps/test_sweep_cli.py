"""``tpgmm-wbc sweep``: a malformed file or a missing Ray is one line and exit status 1 (nothing
written), a finished sweep reruns nothing, and the options are checked by the parser."""

import io
import shutil
import sys

import pytest
import yaml

from tpgmm_wbc.cli import SWEEP_EXECUTORS, main
from tpgmm_wbc.sweeps.executors import EXECUTORS


def test_the_parser_offers_exactly_the_executors(capsys):
    assert SWEEP_EXECUTORS == EXECUTORS
    with pytest.raises(SystemExit) as exit_:
        main(["sweep", "--help"])
    assert exit_.value.code == 0
    out = capsys.readouterr().out
    assert all(name in out for name in EXECUTORS) and "--retry-failed" in out and "--ray ADDRESS" in out
    for wrong in (["sweep", "x.yaml", "--executor", "cluster"], ["sweep", "x.yaml", "--workers", "0"]):
        with pytest.raises(SystemExit) as exit_:
            main(wrong)
        assert exit_.value.code == 2


def test_a_malformed_sweep_file_is_one_line_and_exit_1(spec, tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(spec | {"fixed": {"duration_s": 0.3, "speed": 2.0}}, sort_keys=False))
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"tpgmm-wbc: error: {path}: fixed.speed: expected a known key here (one of turn_deg,")
    assert err.count("\n") == 1 and not out.exists()
    assert main(["sweep", "no_such_sweep", "--out", str(out)]) == 1
    assert (
        "expected an existing sweep file or one of priorities_reach, shaking_bottle, sweeping_extrapolation"
        in capsys.readouterr().err
    )


def test_ray_missing_is_one_line_naming_the_extra(spec, tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--ray", "auto"]) == 1
    err = capsys.readouterr().err
    assert err == 'tpgmm-wbc: error: the ray executor needs Ray: pip install "tpgmm-wbc[ray]"\n'
    assert not out.exists()


def test_a_finished_sweep_reruns_nothing_and_rebuilds_the_table(serial, spec, tmp_path, capsys):
    finished, _ = serial
    out = tmp_path / "again"
    shutil.copytree(finished, out)
    (out / "results.csv").unlink()
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    assert main(["sweep", str(path), "--out", str(out), "--executor", "serial"]) == 0
    printed = capsys.readouterr()
    assert printed.out.startswith("4 cells: 2 ok, 2 failed (0 run now, 4 already finished)")
    assert "failed" in printed.out and "UnreachableStartError" in printed.out and f"wrote {out}/" in printed.out
    assert printed.err == ""  # no progress bar in a log
    assert (out / "results.csv").read_text() == (finished / "results.csv").read_text()


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_progress_bar_over_the_cells_on_a_terminal(serial, spec, tmp_path, monkeypatch):
    finished, _ = serial
    out = tmp_path / "again"
    shutil.copytree(finished, out)
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    terminal = _Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    assert main(["sweep", str(path), "--out", str(out), "--executor", "serial"]) == 0
    assert "4/4" in terminal.getvalue() and "cell" in terminal.getvalue()
