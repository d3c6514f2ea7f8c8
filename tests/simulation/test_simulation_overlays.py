"""Overlays: covariance ellipsoids against their closed form, and geoms in a rendered frame."""

import mujoco
import numpy as np
import pytest

from tpgmm_wbc.errors import InputError, NonFiniteError, ShapeError
from tpgmm_wbc.robots import load_robot
from tpgmm_wbc.simulation import SceneRenderer, Simulator
from tpgmm_wbc.simulation.overlays import (
    add_box,
    add_ellipsoid,
    add_sphere,
    body_geoms,
    covariance_ellipsoid,
    fade_geoms,
    subtree_bodies,
)

CENTRE = np.array([0.4, -0.2, 1.1])


def test_diagonal_covariance_gives_n_sigma_sqrt_diagonal_along_the_axes():
    variances = np.array([9e-4, 1e-4, 4e-4])
    e = covariance_ellipsoid(CENTRE, np.diag(variances), n_sigma=2.0)
    order = np.argsort(variances)
    np.testing.assert_allclose(e.size, 2.0 * np.sqrt(variances[order]))
    # each semi-axis lies along the coordinate axis of its variance
    np.testing.assert_allclose(np.abs(e.rotation), np.eye(3)[:, order], atol=1e-12)
    np.testing.assert_allclose(e.position, CENTRE)


def test_rotated_covariance_has_the_rotation_columns_as_axes():
    rotation, _ = np.linalg.qr(np.random.default_rng(3).normal(size=(3, 3)))
    rotation[:, 0] *= np.sign(np.linalg.det(rotation))  # a proper rotation
    variances = np.array([1e-4, 4e-4, 2.5e-3])  # ascending: the axes keep R's column order
    covariance = rotation @ np.diag(variances) @ rotation.T
    e = covariance_ellipsoid(CENTRE, covariance, n_sigma=3.0)
    np.testing.assert_allclose(e.size, 3.0 * np.sqrt(variances), rtol=1e-9)
    for i in range(3):  # the same axis up to its sign
        assert abs(e.rotation[:, i] @ rotation[:, i]) == pytest.approx(1.0, abs=1e-9)
    assert np.linalg.det(e.rotation) == pytest.approx(1.0)
    # and the ellipsoid gives back the covariance
    back = e.rotation @ np.diag((e.size / 3.0) ** 2) @ e.rotation.T
    np.testing.assert_allclose(back, covariance, atol=1e-15)


def test_singular_covariance_gives_a_flat_ellipsoid():
    e = covariance_ellipsoid(CENTRE, np.diag([0.0, 1e-4, 1e-4]))
    assert e.size[0] == 0.0
    np.testing.assert_allclose(e.size[1:], 0.02)


@pytest.mark.parametrize(
    ("covariance", "error", "text"),
    [
        (np.eye(2), ShapeError, "shape (3, 3)"),
        (np.diag([1.0, np.nan, 1.0]), NonFiniteError, "finite"),
        (np.array([[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]), InputError, "symmetric"),
        (np.diag([1e-4, -1e-4, 1e-4]), InputError, "positive semidefinite"),
    ],
)
def test_bad_covariance_is_refused_by_name(covariance, error, text):
    with pytest.raises(error, match="left covariance") as info:
        covariance_ellipsoid(CENTRE, covariance, name="left covariance")
    assert text in str(info.value)


def test_bad_centre_and_n_sigma_are_refused():
    with pytest.raises(ShapeError, match="centre"):
        covariance_ellipsoid([0.0, 0.0], np.eye(3))
    with pytest.raises(InputError, match="n_sigma"):
        covariance_ellipsoid(CENTRE, np.eye(3), n_sigma=0.0)


# -- in a scene ---------------------------------------------------------------------------

# A point in empty space above and in front of the robot, seen from below (sky behind it: no
# floor, so no shadow of the marker anywhere in the frame).
POINT = (1.5, 1.5, 2.0)
WIDTH, HEIGHT = 320, 240


@pytest.fixture(scope="module")
def renderer():
    sim = Simulator(load_robot("talos", base="fixed"))
    with SceneRenderer(sim, WIDTH, HEIGHT, camera=None) as r:
        r.look_at(POINT, distance=1.0, azimuth=45.0, elevation=30.0)
        yield r
        r.overlays.clear()


def test_overlay_changes_the_frame_only_around_its_point(renderer):
    renderer.overlays.clear()
    plain = renderer.render().astype(int)
    renderer.overlays.append(lambda scene: add_sphere(scene, POINT, 0.05, (1.0, 0.0, 0.0, 1.0)))
    marked = renderer.render().astype(int)
    renderer.overlays.clear()
    changed = np.abs(marked - plain).sum(axis=2) > 30
    # the free camera looks at POINT: it projects to the centre of the image
    assert changed[HEIGHT // 2, WIDTH // 2]
    red, green, blue = marked[HEIGHT // 2, WIDTH // 2]
    assert red > 100 and red > 2 * green and red > 2 * blue
    rows, cols = np.nonzero(changed)
    # 5 cm at 1 m with a 45 deg field of view: about 15 px; nothing changes further away
    assert np.hypot(rows - HEIGHT / 2, cols - WIDTH / 2).max() < 20
    assert changed.sum() > 0.6 * np.pi * 15**2


def test_overlays_add_their_geoms_after_the_model_and_stop_at_maxgeom(renderer):
    counts = []

    def draw(scene):
        counts.append(scene.ngeom)
        add_ellipsoid(scene, covariance_ellipsoid(POINT, np.diag([1e-4, 4e-4, 9e-4])), (0, 0, 1, 0.3))
        add_box(scene, POINT, 0.01, (0, 1, 0, 1), rotation=np.eye(3))
        counts.append(scene.ngeom)
        last = scene.geoms[scene.ngeom - 2]
        assert last.type == mujoco.mjtGeom.mjGEOM_ELLIPSOID
        np.testing.assert_allclose(np.sort(last.size), [0.02, 0.04, 0.06], rtol=1e-6)
        np.testing.assert_allclose(last.pos, POINT, rtol=1e-6)

    renderer.overlays.append(draw)
    renderer.render()
    renderer.overlays.clear()
    assert counts[1] == counts[0] + 2

    scene = mujoco.MjvScene(renderer.sim.model, maxgeom=3)
    assert all(add_sphere(scene, POINT, 0.01, (1, 1, 1, 1)) for _ in range(3))
    assert scene.ngeom == 3
    assert not add_sphere(scene, POINT, 0.01, (1, 1, 1, 1))
    assert scene.ngeom == 3


def test_fade_makes_only_the_chosen_bodies_geoms_translucent(renderer):
    model = renderer.sim.model
    geoms = body_geoms(model, subtree_bodies(model, "gripper_left_base_link"))
    assert geoms.size > 0 and np.all(np.isin(model.geom_bodyid[geoms], subtree_bodies(model, "gripper_left_base_link")))
    seen = {}

    def fade(scene):
        seen["faded"] = fade_geoms(scene, geoms, 0.2)
        alphas = {scene.geoms[i].objid: scene.geoms[i].rgba[3] for i in range(scene.ngeom)}
        seen["inside"] = [alphas[g] for g in geoms if g in alphas]
        seen["outside"] = [a for g, a in alphas.items() if g not in set(geoms)]

    renderer.overlays.append(fade)
    renderer.render()
    renderer.overlays.clear()
    assert seen["faded"] == len(seen["inside"]) > 0
    assert max(seen["inside"]) <= 0.2 + 1e-6 and min(seen["outside"]) > 0.2
    with pytest.raises(InputError, match="root"):
        subtree_bodies(model, "no_such_body")
