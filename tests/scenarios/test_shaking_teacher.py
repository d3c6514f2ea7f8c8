"""The shaking scenario's scene, grasp and scripted teacher on G1 (fixed base) in MuJoCo:
the grasp engages only within its tolerance and then carries the bottle; one nominal
demonstration grasps, lifts, brings and shakes the bottle at the demanded frequency and
amplitude, and records it at 100 Hz."""

import numpy as np
import pytest

from tpgmm_wbc.runtime.loop import ControlLoop
from tpgmm_wbc.scenarios.shaking import grasp as gr
from tpgmm_wbc.scenarios.shaking.motion import CARRY_POSITION, SHAKE_JOINTS, ShakeMotion
from tpgmm_wbc.scenarios.shaking.scene import (
    BOTTLE,
    HAND_FRAMES,
    NOMINAL_BOTTLE,
    TRAY_TOP,
    WELDS,
    BottlePose,
    build_scene,
    place,
)
from tpgmm_wbc.scenarios.shaking.teacher import bottle_poses, demonstrate, new_poses
from tpgmm_wbc.scenarios.sweeping.scene import reach


@pytest.fixture(scope="module")
def scene():
    return build_scene()


def _at(scene, sim, stack, pose, outward):
    """The robot at rest with its palms ``outward`` m out of their grasp poses (IK)."""
    q = reach(stack, gr.grasp_targets(pose, outward=outward), scene.home, tolerance=2e-3)
    place(sim, pose, q)
    return q


def test_grasp_engages_only_within_tolerance_and_carries_the_bottle(scene):
    sim, stack = scene.simulator(), scene.stack()
    pose = BottlePose((0.38, 0.02), np.deg2rad(10.0))
    grasp = gr.Grasp(sim)
    _at(scene, sim, stack, pose, outward=0.05)
    assert not grasp.update(sim) and not grasp.engaged
    assert min(d for d, _ in grasp.hand_errors().values()) > 0.045
    eq = [sim.model.equality(WELDS.equality(side)).id for side in ("left", "right")]
    assert not sim.data.eq_active[eq].any()

    _at(scene, sim, stack, pose, outward=0.005)
    grasp.reset()
    assert not grasp.update(sim)  # one sample: no speed yet
    sim.step(1)  # at rest: settled within the tolerance
    assert grasp.update(sim) and grasp.engaged and sim.data.eq_active[eq].all()
    assert grasp.time == pytest.approx(sim.time)
    assert all(d == pytest.approx(0.005, abs=2e-3) and a < 0.01 for d, a in grasp.errors.values())

    # lift both palms 6 cm: the bottle rises with them
    loop = ControlLoop(stack, sim)
    loop.start()
    start = {side: sim.frame_pose(frame).position.copy() for side, frame in HAND_FRAMES.items()}
    bottle0 = sim.frame_pose(BOTTLE).position.copy()
    for side in ("left", "right"):
        stack.task(f"{side}_position").set_target(start[side] + [0.0, 0.0, 0.06])
    reports = [loop.tick() for _ in range(int(1.5 / stack.dt))]
    assert all(r.status.value == "ok" for r in reports)
    rise = np.mean([sim.frame_pose(f).position[2] - start[s][2] for s, f in HAND_FRAMES.items()])
    assert rise == pytest.approx(0.06, abs=0.01)
    assert sim.frame_pose(BOTTLE).position[2] - bottle0[2] == pytest.approx(rise, abs=0.004)
    grasp.release()
    assert not sim.data.eq_active[eq].any()


def test_bottle_poses_spread_and_new_poses_inside():
    poses = bottle_poses(10, seed=3)
    centres = np.array([p.center for p in poses]) - NOMINAL_BOTTLE.center
    yaws = np.array([p.yaw for p in poses])
    assert len(poses) == 10 and np.abs(centres).max() <= 0.06 and np.abs(yaws).max() <= np.deg2rad(20.0)
    assert np.ptp(centres, axis=0).min() > 0.08 and np.ptp(yaws) > np.deg2rad(28.0)
    assert bottle_poses(10, seed=3) == poses
    for new in new_poses():
        d = np.array(new.center) - NOMINAL_BOTTLE.center
        assert np.abs(d).max() <= 0.06 and abs(new.yaw) <= np.deg2rad(20.0)
        assert min(np.linalg.norm(np.array(new.center) - p.center) for p in poses) > 1e-3


@pytest.fixture(scope="module")
def run(scene):
    return demonstrate(scene, ShakeMotion(), NOMINAL_BOTTLE)


def test_demonstration_grasps_lifts_and_brings_the_bottle(run):
    r = run.recording
    assert run.statuses == {"ok": run.statuses.get("ok", 0)}  # no failed or partial QP tick
    assert run.grasp.engaged
    starts = r.metadata["phase_starts_s"]
    assert starts["grasp"] < r.metadata["grasp"]["time_s"] < starts["bring"]
    assert max(r.metadata["grasp"]["position_error_m"].values()) <= gr.POSITION_TOLERANCE
    i_shake = int(round(starts["shake"] * 100))
    bottle = run.bottle
    assert np.abs(bottle[: int(starts["grasp"] * 100), 2] - TRAY_TOP).max() < 2e-3  # on the tray until grasped
    assert bottle[i_shake:, 2].min() > TRAY_TOP + 0.03  # lifted off the tray throughout the shake
    assert np.linalg.norm(bottle[i_shake, :3] - CARRY_POSITION) < 0.02
    tilt = 2 * np.arccos(np.clip(np.abs(bottle[i_shake, 3]), 0, 1))
    assert tilt < np.deg2rad(3.0)  # upright when the shake starts


def _sine_fit(t, x, frequencies):
    best = None
    for f in frequencies:
        a = np.column_stack([np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t), np.ones_like(t)])
        c, *_ = np.linalg.lstsq(a, x, rcond=None)
        residual = np.sum((a @ c - x) ** 2)
        if best is None or residual < best[0]:
            best = (residual, f, float(np.hypot(c[0], c[1])))
    return best[1], best[2]


def test_demonstration_shakes_the_shoulders_and_the_bottle(run):
    r, motion = run.recording, run.motion
    names = list(r.metadata["joint_names"])
    start = r.metadata["phase_starts_s"]["shake"] + motion.ramp + 0.1  # past the amplitude ramp
    keep = r.time >= start
    t = r.time[keep]
    grid = np.linspace(0.8, 1.2, 201) * motion.frequency
    for joint in SHAKE_JOINTS:
        f, a = _sine_fit(t, r.q[keep, names.index(joint)], grid)
        assert f == pytest.approx(motion.frequency, rel=0.05)
        assert a == pytest.approx(motion.amplitude, rel=0.10)
    # the bottle moves with the palms: its height follows their mean height
    palms = 0.5 * (r.left_position[keep, 2] + r.right_position[keep, 2])
    bottle = run.bottle[keep, 2]
    assert np.ptp(bottle) > 0.1
    assert np.abs((bottle - bottle.mean()) - (palms - palms.mean())).max() < 0.03
    assert np.corrcoef(bottle, palms)[0, 1] > 0.95
    f_bottle, _ = _sine_fit(t, bottle, grid)
    assert f_bottle == pytest.approx(motion.frequency, rel=0.05)
    # the palms keep their grasp distance
    distance = np.linalg.norm(r.left_position[keep] - r.right_position[keep], axis=1)
    assert np.ptp(distance) < 0.01


def test_demonstration_recording(run):
    r, motion = run.recording, run.motion
    assert r.rate == pytest.approx(100.0)
    n = r.n_steps
    assert n == pytest.approx(motion.duration * 100, abs=2)
    assert r.q.shape == r.v.shape == (n, 29) and r.left_position.shape == (n, 3) and r.right_orientation.shape == (n, 4)
    assert run.bottle.shape == (n, 7)
    np.testing.assert_allclose(r.object_position, NOMINAL_BOTTLE.position)
    np.testing.assert_allclose(r.object_orientation, NOMINAL_BOTTLE.quaternion)
    m = r.metadata
    assert m["robot"] == "g1" and m["base"] == "fixed" and m["frames"] == HAND_FRAMES
    assert m["shake"]["joints"] == list(SHAKE_JOINTS) and m["shake"]["frequency_hz"] == motion.frequency
    assert set(m["phase_starts_s"]) == {"reach", "grasp", "bring", "shake", "end"}


def test_control_model_world_matches_mujoco(scene):
    sim, stack = scene.simulator(), scene.stack()
    q = scene.home.copy()
    q += np.random.default_rng(0).uniform(-0.2, 0.2, q.size)
    sim.reset(q)
    model = stack.controller.model
    model.update(q)
    for frame in HAND_FRAMES.values():
        pose = model.frame_pose(model.frame(frame))
        mj = sim.frame_pose(frame)
        np.testing.assert_allclose(pose[4:], mj.position, atol=1e-6)
        assert min(np.abs(pose[:4] - mj.quaternion).max(), np.abs(pose[:4] + mj.quaternion).max()) < 1e-6
