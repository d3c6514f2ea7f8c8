"""Live: the sweeping scenario's per-tick hook feeds the live viewer every tick's joint state
(the recorded run's ``q`` is the last of them), the viewer draws the simulation's model and
the attractors, and its server starts and stops cleanly; without the extra, one line."""

import urllib.request

import numpy as np
import pytest

from tpgmm_wbc.cli import main
from tpgmm_wbc.scenarios import sweeping
from tpgmm_wbc.scenarios.run_files import load_run

DURATION = 0.2  # s of the reproduction (after the 0.2 s settling)


@pytest.fixture(scope="module")
def live_run(tmp_path_factory):
    import socket

    pytest.importorskip("viser", reason='the viewer extra is not installed: pip install ".[viewer]"')
    pytest.importorskip("mjviser", reason='the viewer extra is not installed: pip install ".[viewer]"')
    from tpgmm_wbc.viewer.live import LiveView

    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    live = LiveView(port=port, keep=True)
    out = tmp_path_factory.mktemp("live") / "sweeping"
    try:
        sweeping.run(
            out, "reproduce", duration=DURATION, n_demonstrations=2, progress=False, bic=False, live=live.observe
        )
        with urllib.request.urlopen(live.url, timeout=10) as response:
            page = response.read().decode("utf-8", "replace")
    finally:
        live.close()
    return live, out, page


def test_the_hook_gets_every_ticks_joint_state(live_run):
    live, out, _ = live_run
    arrays, metadata = load_run(out / "runs" / "reproduce.npz")
    ticks = int(round((0.2 + DURATION) / metadata["dt_s"]))  # the settling, then the run
    assert live.ticks == len(live.states) == ticks
    q = arrays["q"]
    assert len(q) < ticks and np.array_equal(np.array(live.states[-len(q) :]), q)


def test_the_live_view_drew_the_simulation_and_served_its_client(live_run):
    live, _, page = live_run
    assert live.scene is not None and live.scene.mj_model.nbody > 30  # Talos and the broom
    assert set(live.attractors) == {"left", "right"}
    assert "viser" in page.lower()
    with pytest.raises(OSError):  # stopped: nothing serves the port any more
        urllib.request.urlopen(live.url, timeout=2)


def test_without_the_extra_view_is_one_line(monkeypatch, capsys, tmp_path):
    import tpgmm_wbc.viewer.server as server

    def missing():
        from tpgmm_wbc.viewer.errors import MissingExtraError

        raise MissingExtraError("viser")

    monkeypatch.setattr(server, "require_extra", missing)
    monkeypatch.setattr("tpgmm_wbc.viewer.live.require_extra", missing, raising=False)
    assert main(["run", "sweeping", "reproduce", "--view", "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        "tpgmm-wbc: error: the viewer needs its extra: pip install \"tpgmm-wbc[viewer]\" (no module 'viser')"
    ]
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("cost", [0.002, 0.020])
def test_redraws_keep_to_the_rate_and_to_the_budget(viewer_extra, free_port, cost):
    """On a clock of the test's own (1 ms ticks, each redraw taking ``cost`` s): a cheap
    redraw comes every 1/RATE s, an expensive one every cost / BUDGET s, so the redraws never
    take more than BUDGET of the run; none waits a tick longer than that."""
    from types import SimpleNamespace

    from tpgmm_wbc.viewer.live import BUDGET, RATE, LiveView

    live = LiveView(port=free_port)
    try:
        now = [0.0]
        drawn = []

        def draw(sim, skill=None):
            drawn.append(now[0])
            now[0] += cost

        sim = SimpleNamespace(model=object())
        live.clock, live.draw = (lambda: now[0]), draw
        live.scene, live._model = object(), sim.model  # built already: every redraw counts
        while now[0] < 5.0:
            live.observe(sim)
            now[0] += 0.001
        spacing = np.diff(drawn)
        expected = max(1.0 / RATE, cost / BUDGET)
        assert live.ticks > 1000 and live.redraws == len(drawn) > 10
        assert spacing.min() >= expected - 1e-9 and spacing.max() <= expected + 0.001 + 1e-9
        assert len(drawn) * cost / now[0] <= BUDGET + 1e-9
    finally:
        live.close()
