"""The command line runs a scenario end to end and refuses what it cannot do."""

import json

import pytest

from tpgmm_wbc.cli import main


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
