"""The viewer's server in this process (no browser): its layers, the playback clock, the
layers following the frames."""

import numpy as np
import pytest

from tpgmm_wbc.viewer.scene import robot_of
from tpgmm_wbc.viewer.source import open_run


@pytest.fixture
def app(standing_folder, free_port, viewer_extra):
    from tpgmm_wbc.viewer.server import ViewerApp

    source = open_run(standing_folder)
    app = ViewerApp(source, robot_of(source), port=free_port)
    yield app
    app.server.stop()


def test_the_layers_of_a_standing_run(app):
    assert [layer.key for layer in app.layers] == ["left_attractor", "right_attractor", "left_paths", "right_paths"]
    assert all(layer.ellipsoid is None for layer in app.layers[:2])  # talos_standing records no covariance


def test_the_playback_clock_advances_loops_and_pauses(app):
    t0, t1 = float(app.replay.time[0]), float(app.replay.time[-1])
    app.step(0.25 * (t1 - t0))
    assert app.t == pytest.approx(t0 + 0.25 * (t1 - t0))
    assert app.replay.index == app.replay.index_at(app.t)
    app.step(t1 - t0)  # past the end: around again
    assert app.t == pytest.approx(t0 + 0.25 * (t1 - t0), abs=1e-9)
    app.toggle()
    before = app.t
    app.step(0.1)
    assert not app.playing and app.t == before


def test_a_rendered_frame_moves_the_attractors_to_the_recorded_targets(app):
    i = len(app.replay) - 1
    app.render(i)
    targets = app.source.arrays["right_hand_target"]
    assert np.allclose(app.layers[1].sphere.position, targets[i]) and not np.allclose(targets[i], targets[0])
    app.layers[1].visible = False
    assert not app.layers[1].root.visible


def test_the_plot_shows_the_chosen_quantity_and_a_cursor_at_the_replayed_time(app):
    app.show_plot("com")
    data = app.plot.data
    assert len(data) == 5  # time, x, y, z, the cursor
    assert np.allclose(app._plot_data[3], app.source.arrays["com"][:, 2])
    t = app.source.arrays["time"]
    assert np.allclose(np.interp(t, data[0], data[3]), app.source.arrays["com"][:, 2])  # the curve unchanged
    app.slider.value = float(t[len(t) // 2])  # a scrub moves the cursor at once
    app._scrubbed()
    data = app.plot.data
    cursor = np.flatnonzero(data[4] >= 0)
    assert np.allclose(data[0][cursor], app.t) and np.array_equal(data[4][cursor], [0.0, 1.0, 0.0])
    app.show_plot("left_hand_position")
    assert np.allclose(app.plot.data[1][app.plot.data[4] < 0], app.source.arrays["left_hand_position"][:, 0])
