"""Live for shaking and priorities: their per-tick hook feeds the live viewer every tick's
joint state, and the run files' ``q`` (recorded every few ticks) are those states; each new
simulation (the next bottle, the next robot) rebuilds the viewer's scene from its model."""

import socket

import numpy as np
import pytest

from tpgmm_wbc.scenarios import priorities, shaking
from tpgmm_wbc.scenarios.run_files import load_run
from tpgmm_wbc.scenarios.shaking.reproduction import RECORD_EVERY as SHAKING_EVERY

DURATION = 0.1  # s of each reproduction


@pytest.fixture
def live(viewer_extra):
    from tpgmm_wbc.viewer.live import LiveView

    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    view = LiveView(port=port, keep=True)
    models = []
    observe = view.observe

    def watch(sim, skill):  # which simulation each tick came from
        observe(sim, skill)
        if not models or models[-1] is not sim:
            models.append(sim)

    view.observe = watch
    yield view, models
    view.close()


def test_shaking_streams_every_reproduction(live, tmp_path):
    view, models = live
    out = tmp_path / "shaking"
    shaking.run(
        out,
        "reproduce",
        duration=DURATION,
        n_demonstrations=2,
        progress=False,
        bic=False,
        frequency_table=False,
        live=view.observe,
    )
    states = np.array(view.states)
    assert len(models) == 3  # one simulation per new bottle
    per_run = len(states) // 3
    assert len(states) == 3 * per_run
    for i in range(3):
        arrays, metadata = load_run(out / "runs" / f"reproduce_{i}.npz")
        ticks = int(round(DURATION / metadata["dt_s"]))
        assert per_run == ticks
        mine = states[i * per_run : (i + 1) * per_run]
        # the run file keeps every RECORD_EVERY-th tick of the skill's joints (a fixed base)
        model = models[i].model
        index = [model.jnt_qposadr[model.joint(j).id] for j in metadata["joints"]]
        recorded = mine[::SHAKING_EVERY][-len(arrays["q"]) :, index]
        assert np.array_equal(recorded, arrays["q"])
    # the folder holds what the demonstrations layer needs: 2 demonstrations, 2 palms each
    from tpgmm_wbc.viewer.demonstrations import demonstrated_paths
    from tpgmm_wbc.viewer.source import open_run

    drawn = demonstrated_paths(open_run(out, "reproduce_1"))
    assert drawn.frame == "bottle" and len(drawn.paths) == 4


def test_priorities_streams_its_reproduction(live, tmp_path):
    view, models = live
    demo = priorities.demonstrate(0, duration=0.5)
    model = priorities.learn([demo], priorities.ORDERS)
    path = tmp_path / "left_priority.npz"
    model.save(path, demo.sizes, {"scenario": "priorities", "candidates": list(priorities.CANDIDATES)})
    first = priorities.reproduce("g1", path, priorities.REACHABLE, duration=DURATION, live=view.observe)
    second = priorities.reproduce("talos", path, priorities.REACHABLE, duration=DURATION, live=view.observe)
    # G1, then Talos: the scene was rebuilt from Talos's model
    assert len(models) == 2 and view.scene.mj_model.nbody == models[1].model.nbody != models[0].model.nbody
    ticks = int(round(DURATION / 0.002))
    assert len(view.states) == 2 * ticks
    for k, run in enumerate((first, second)):
        states = np.array(view.states[k * ticks : (k + 1) * ticks])
        assert np.array_equal(states[:: priorities.RECORD_EVERY], run["q"])  # fixed base: q is the joints


@pytest.mark.parametrize("scenario", ["shaking", "priorities"])
def test_view_is_an_option_of_these_scenarios_and_without_the_extra_one_line(monkeypatch, capsys, tmp_path, scenario):
    from tpgmm_wbc.cli import main
    from tpgmm_wbc.viewer.errors import MissingExtraError

    def missing():
        raise MissingExtraError("viser")

    monkeypatch.setattr("tpgmm_wbc.viewer.live.require_extra", missing)
    out = tmp_path / "o"
    assert main(["run", scenario, "reproduce", "--view", "--view-port", "8099", "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        "tpgmm-wbc: error: the viewer needs its extra: pip install \"tpgmm-wbc[viewer]\" (no module 'viser')"
    ]
    assert not out.exists()
