"""The sweeping overlay: what it draws for each hand from the skill's last tick."""

from types import SimpleNamespace

import mujoco
import numpy as np
import pytest

from tpgmm_wbc.errors import InputError
from tpgmm_wbc.scenarios.sweeping.overlay import GEOMS_PER_HAND, N_SIGMA, HandOverlay
from tpgmm_wbc.skills.bimanual.layout import HandTarget
from tpgmm_wbc.skills.bimanual.skill import HandCommand

MODEL = mujoco.MjModel.from_xml_string("<mujoco><worldbody/></mujoco>")


def command(attractor, covariance, commanded):
    target = HandTarget(np.array(attractor), np.array([1.0, 0, 0, 0]), np.array(covariance), 1e-3 * np.eye(3))
    return HandCommand(
        target, np.array(commanded), np.array([np.sqrt(0.5), 0, 0, np.sqrt(0.5)]), np.zeros(3), np.zeros(3)
    )


def skill_at(**hands):
    return SimpleNamespace(last={**hands, "t": 1.0})


def test_each_hand_gets_its_ellipsoid_attractor_and_commanded_pose():
    left = command([0.5, 0.3, 0.9], np.diag([1e-4, 4e-4, 2.5e-5]), [0.52, 0.3, 0.9])
    right = command([0.4, -0.2, 0.8], 1e-4 * np.eye(3), [0.4, -0.21, 0.8])
    overlay = HandOverlay()
    overlay.skill = skill_at(left=left, right=right)
    scene = mujoco.MjvScene(MODEL, maxgeom=20)
    overlay(scene)
    assert scene.ngeom == 2 * GEOMS_PER_HAND
    geoms = [scene.geoms[i] for i in range(scene.ngeom)]
    ellipsoid, attractor, cube = geoms[:3]
    assert ellipsoid.type == mujoco.mjtGeom.mjGEOM_ELLIPSOID
    np.testing.assert_allclose(ellipsoid.pos, left.target.position, rtol=1e-6)
    np.testing.assert_allclose(np.sort(ellipsoid.size), N_SIGMA * np.sqrt([2.5e-5, 1e-4, 4e-4]), rtol=1e-6)
    assert 0 < ellipsoid.rgba[3] < 1  # translucent
    np.testing.assert_allclose(attractor.pos, left.target.position, rtol=1e-6)
    np.testing.assert_allclose(cube.pos, left.position, rtol=1e-6)
    # a quarter turn about z: the cube's x axis along world y
    np.testing.assert_allclose(cube.mat[:, 0], [0, 1, 0], atol=1e-6)
    assert not np.allclose(geoms[0].rgba[:3], geoms[3].rgba[:3])  # one colour per hand


def test_nothing_before_the_first_tick_and_no_commanded_pose_on_request():
    scene = mujoco.MjvScene(MODEL, maxgeom=20)
    overlay = HandOverlay(commanded=False)
    overlay(scene)
    overlay.skill = SimpleNamespace(last={})
    overlay(scene)
    assert scene.ngeom == 0
    overlay.skill = skill_at(left=command([0.5, 0.3, 0.9], 1e-4 * np.eye(3), [0.5, 0.3, 0.9]))
    overlay(scene)
    assert scene.ngeom == 2


def test_a_full_scene_takes_what_fits_and_a_bad_covariance_names_the_hand():
    scene = mujoco.MjvScene(MODEL, maxgeom=4)
    overlay = HandOverlay()
    hand = command([0.5, 0.3, 0.9], 1e-4 * np.eye(3), [0.5, 0.3, 0.9])
    overlay.skill = skill_at(left=hand, right=hand)
    overlay(scene)
    assert scene.ngeom == 4
    overlay.skill = skill_at(right=command([0.5, 0.3, 0.9], -1e-4 * np.eye(3), [0.5, 0.3, 0.9]))
    with pytest.raises(InputError, match="right position covariance"):
        overlay(mujoco.MjvScene(MODEL, maxgeom=4))
