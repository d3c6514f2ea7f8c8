"""A second run as a ghost: its robot replays its own recorded hands, on the first run's
clock, and holds its last frame past its end."""

import numpy as np
import pytest

from tpgmm_wbc.viewer.ghost import GhostRobot
from tpgmm_wbc.viewer.scene import hands_of, robot_of
from tpgmm_wbc.viewer.source import open_run


@pytest.fixture
def app(standing_folder, short_standing_folder, free_port, viewer_extra):
    from tpgmm_wbc.viewer.server import ViewerApp

    source = open_run(standing_folder)
    app = ViewerApp(source, robot_of(source), port=free_port, ghost=open_run(short_standing_folder))
    yield app
    app.server.stop()


def test_the_ghost_layers_are_its_robot_and_its_hand_paths(app):
    assert [layer.key for layer in app.ghost_layers] == [
        "ghost_robot",
        "ghost_left_attractor",
        "ghost_right_attractor",
        "ghost_left_paths",
        "ghost_right_paths",
    ]
    assert isinstance(app.ghost_layers[0], GhostRobot) and len(app.ghost_layers[0].bodies) > 10
    assert len(app.ghost_replay) < len(app.replay)  # the ghost is the shorter run


def test_the_ghosts_replayed_hands_are_its_recorded_ones(app):
    ghost, replay = app.ghost, app.ghost_replay
    worst = 0.0
    for j in range(len(replay)):
        for hand in hands_of(ghost):
            worst = max(worst, np.abs(replay.frame_position(j, hand.frame) - ghost.arrays[hand.position][j]).max())
    assert worst < 1e-9
    # the two runs differ (another circle): a ghost drawn from the first run's q would not pass
    i = len(replay) - 1
    first = app.source.arrays["left_hand_position"][i]
    assert np.abs(ghost.arrays["left_hand_position"][i] - first).max() > 1e-6


def test_the_two_replays_advance_on_one_clock_and_the_ghost_holds_its_end(app):
    robot = app.ghost_layers[0]
    t0, ghost_end = float(app.replay.time[0]), float(app.ghost_replay.time[-1])
    app.step(0.5 * (ghost_end - t0))
    assert app.replay.index == app.replay.index_at(app.t)
    assert app.ghost_replay.index == app.ghost_replay.index_at(app.t) > 0
    assert app.replay.time[app.replay.index] == pytest.approx(app.ghost_replay.time[app.ghost_replay.index])
    app.step(ghost_end - t0)  # past the ghost's end, within the first run
    assert app.replay.index < len(app.replay) - 1 and app.ghost_replay.index == len(app.ghost_replay) - 1
    # the drawn ghost bodies sit where its replay poses them
    data = app.ghost_replay.update(app.ghost_replay.index)
    body, handle = next(iter(robot.bodies.items()))
    assert np.allclose(handle.position, data.xpos[body]) and np.allclose(handle.wxyz, data.xquat[body])


def test_a_ghost_of_another_robot_is_drawn_as_its_own_robot(standing_folder, free_port, tmp_path, viewer_extra):
    from tpgmm_wbc.robots import load_robot
    from tpgmm_wbc.scenarios.run_files import TIME, key, save_run
    from tpgmm_wbc.viewer.ghost import body_geoms
    from tpgmm_wbc.viewer.server import ViewerApp

    g1 = load_robot("g1", base="fixed")
    q = np.tile(g1.home, (3, 1))
    q[:, 0] = [0.0, 0.3, 0.6]  # one joint moves
    arrays = {"time": np.arange(3) * 0.01, "q": q}
    keys = {"time": TIME, "q": key(("T", "n"), "rad", "", "joints")}
    path = save_run(
        tmp_path / "g1.npz",
        arrays,
        {"scenario": "test", "experiment": "g1", "robot": "g1", "base": "fixed", "keys": keys},
    )
    source = open_run(standing_folder)
    app = ViewerApp(source, robot_of(source), port=free_port, ghost=open_run(path))
    try:
        ghost = app.ghost_layers[0]
        assert app.ghost_replay.robot.name == "g1" and app.robot.name == "talos"
        assert set(ghost.bodies) == set(body_geoms(app.ghost_replay.model)) and len(ghost.bodies) > 10
        app.render(len(app.replay) - 1)  # past the ghost's 0.02 s: its last frame
        data = app.ghost_replay.update(2)
        assert all(np.allclose(h.position, data.xpos[b]) for b, h in ghost.bodies.items())
    finally:
        app.server.stop()


def test_the_ghosts_attractors_and_ellipsoids_are_drawn_at_its_recorded_ones(
    standing_folder, free_port, tmp_path, viewer_extra
):
    from tpgmm_wbc.robots import load_robot
    from tpgmm_wbc.scenarios.run_files import TIME, key, save_run
    from tpgmm_wbc.viewer.layers import COLORS, GHOST_ELLIPSOID_OPACITY, MIN_AXIS, N_STD, AttractorLayer, ellipsoid
    from tpgmm_wbc.viewer.server import ViewerApp

    g1 = load_robot("g1", base="fixed")
    rng = np.random.default_rng(3)
    n = 4
    factors = rng.normal(scale=0.05, size=(n, 3, 3))
    arrays = {
        "time": np.arange(n) * 0.01,
        "q": np.tile(g1.home, (n, 1)),
        "left_position": rng.normal(size=(n, 3)),
        "left_attractor": rng.normal(size=(n, 3)),
        "left_covariance": factors @ factors.transpose(0, 2, 1),
    }
    keys = {
        "time": TIME,
        "q": key(("T", "n"), "rad", "", "joints"),
        **{k: key(("T", 3), "m", "world", k) for k in ("left_position", "left_attractor")},
        "left_covariance": key(("T", 3, 3), "m^2", "world", "covariance"),
    }
    hands = {
        "left": {
            "frame": "left_tool",
            "position": "left_position",
            "attractor": "left_attractor",
            "covariance": "left_covariance",
        }
    }
    path = save_run(
        tmp_path / "g1.npz",
        arrays,
        {"scenario": "test", "experiment": "g1", "robot": "g1", "base": "fixed", "keys": keys, "hands": hands},
    )
    source = open_run(standing_folder)
    app = ViewerApp(source, robot_of(source), port=free_port, ghost=open_run(path))
    try:
        layer = next(x for x in app.ghost_layers if isinstance(x, AttractorLayer))
        assert layer.key == "ghost_left_attractor" and layer.ellipsoid is not None
        assert layer.ellipsoid.opacity == GHOST_ELLIPSOID_OPACITY < 0.35
        assert all(p > c for p, c in zip(layer.ellipsoid.color, COLORS["left"]))  # paler
        for i in range(len(app.replay)):
            app.render(i)
            j = app.ghost_replay.index_at(float(app.replay.time[i]))
            axes, wxyz = ellipsoid(arrays["left_covariance"][j], N_STD)
            assert np.allclose(layer.sphere.position, arrays["left_attractor"][j])
            assert np.allclose(layer.ellipsoid.position, arrays["left_attractor"][j])
            assert np.allclose(layer.ellipsoid.scale, np.maximum(axes, MIN_AXIS))
            assert np.allclose(np.abs(np.dot(layer.ellipsoid.wxyz, wxyz)), 1.0)
        assert j == n - 1  # the ghost's last frame, held
    finally:
        app.server.stop()
