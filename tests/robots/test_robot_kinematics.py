"""Pinocchio and MuJoCo agree on the kinematics of G1 and Talos; Jacobians match finite
differences; the planar arm matches its closed form."""

import numpy as np
import pytest

from tpgmm_wbc.robots import load_robot

CASES = [("g1", "fixed"), ("g1", "floating"), ("talos", "fixed"), ("talos", "floating")]
N_CONFIGURATIONS = 100
AGREEMENT = 1e-9


@pytest.fixture(scope="module")
def robots():
    return {case: load_robot(case[0], base=case[1]) for case in CASES}


def _task_frames(robot):
    return robot.frames_with_role("hand") + robot.frames_with_role("foot") + robot.frames_with_role("tool")


@pytest.mark.parametrize("case", CASES, ids=["-".join(c) for c in CASES])
def test_backends_agree_on_poses_jacobians_and_com(robots, case):
    robot = robots[case]
    pin_kin, mj_kin = robot.kinematics("pinocchio"), robot.kinematics("mujoco")
    rng = np.random.default_rng(7)
    frames = _task_frames(robot)
    assert len(frames) == 6
    worst = 0.0
    for _ in range(N_CONFIGURATIONS):
        q = robot.random_configuration(rng)
        pin_kin.update(q)
        mj_kin.update(q)
        for frame in frames:
            a, b = pin_kin.frame_pose(frame), mj_kin.frame_pose(frame)
            worst = max(worst, np.abs(a.position - b.position).max(), np.abs(a.rotation - b.rotation).max())
            worst = max(worst, np.abs(pin_kin.frame_jacobian(frame) - mj_kin.frame_jacobian(frame)).max())
        worst = max(worst, np.abs(pin_kin.com() - mj_kin.com()).max())
        worst = max(worst, np.abs(pin_kin.com_jacobian() - mj_kin.com_jacobian()).max())
    assert worst < AGREEMENT


@pytest.mark.parametrize("case", CASES, ids=["-".join(c) for c in CASES])
def test_every_link_agrees(robots, case):
    robot = robots[case]
    pin_kin, mj_kin = robot.kinematics("pinocchio"), robot.kinematics("mujoco")
    q = robot.random_configuration(np.random.default_rng(3))
    pin_kin.update(q)
    mj_kin.update(q)
    for link in robot.link_names:  # fixed links (grippers, soles, cameras) exist on both sides
        a, b = pin_kin.frame_pose(link), mj_kin.frame_pose(link)
        assert np.abs(a.position - b.position).max() < AGREEMENT, link
        assert np.abs(a.rotation - b.rotation).max() < AGREEMENT, link


def _rotation_log(rotation):
    """Rotation vector (3,) of a rotation matrix (small angles are enough here)."""
    angle = np.arccos(np.clip((np.trace(rotation) - 1) / 2, -1, 1))
    axis = np.array([rotation[2, 1] - rotation[1, 2], rotation[0, 2] - rotation[2, 0], rotation[1, 0] - rotation[0, 1]])
    return axis / 2 if angle < 1e-12 else axis * angle / (2 * np.sin(angle))


#: Link frames checked besides the definition frames (the elbows of the Table 5.1 tests).
ELBOWS = {"g1": ["left_elbow_link", "right_elbow_link"], "talos": ["arm_left_4_link", "arm_right_4_link"]}
FD_CASES = [("talos", "floating"), ("talos", "fixed"), ("g1", "fixed")]


@pytest.mark.parametrize("backend", ["pinocchio", "mujoco"])
@pytest.mark.parametrize("case", FD_CASES, ids=["-".join(c) for c in FD_CASES])
def test_jacobians_match_finite_differences(robots, case, backend):
    """Hands, feet, tools and elbow links: world-aligned ``[linear; angular]`` Jacobians
    against central differences of the pose (rotation through its log) to 1e-6."""
    robot = robots[case]
    kin = robot.kinematics(backend)
    rng = np.random.default_rng(11)
    eps = 1e-6
    for _ in range(3):
        q = robot.random_configuration(rng)
        kin.update(q)
        analytic = {f: kin.frame_jacobian(f) for f in _task_frames(robot) + ELBOWS[robot.name]}
        com_analytic = kin.com_jacobian()
        numeric = {f: np.zeros((6, kin.nv)) for f in analytic}
        com_numeric = np.zeros((3, kin.nv))
        for i in range(kin.nv):
            step = np.zeros(kin.nv)
            step[i] = eps
            kin.update(robot.integrate(q, step))
            plus = {f: kin.frame_pose(f) for f in analytic}
            com_plus = kin.com()
            kin.update(robot.integrate(q, -step))
            for f in analytic:
                minus = kin.frame_pose(f)
                numeric[f][:3, i] = (plus[f].position - minus.position) / (2 * eps)
                numeric[f][3:, i] = _rotation_log(plus[f].rotation @ minus.rotation.T) / (2 * eps)
            com_numeric[:, i] = (com_plus - kin.com()) / (2 * eps)
        for f in analytic:
            assert np.abs(analytic[f] - numeric[f]).max() < 1e-6, f
        assert np.abs(com_analytic - com_numeric).max() < 1e-6


@pytest.mark.parametrize("case", CASES, ids=["-".join(c) for c in CASES])
def test_joint_map_round_trips_and_velocity_frames(robots, case):
    robot = robots[case]
    jm = robot.joint_map
    rng = np.random.default_rng(5)
    q = robot.random_configuration(rng)
    assert np.allclose(jm.from_pinocchio_q(jm.to_pinocchio_q(q)), q, atol=1e-15)
    v = rng.normal(size=jm.nv)
    v_pin = jm.to_pinocchio_v(q, v)
    assert np.allclose(jm.from_pinocchio_v(q, v_pin), v, atol=1e-12)
    # The same motion seen through Pinocchio's native Jacobian (its own v) and through ours.
    import pinocchio as pin

    model, data = robot.pin_model, robot.pin_model.createData()
    frame = model.getFrameId("left_hand")
    pin.computeJointJacobians(model, data, jm.to_pinocchio_q(q))
    pin.updateFramePlacements(model, data)
    native = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED) @ v_pin
    kin = robot.kinematics("mujoco")
    kin.update(q)
    assert np.allclose(kin.frame_jacobian("left_hand") @ v, native, atol=1e-10)
    if case[0] == "talos":  # Talos: Pinocchio puts the legs first, MuJoCo the torso
        assert not np.array_equal(jm.pin_q_index - jm.pin_q_index.min(), np.arange(len(jm.joint_names)))


@pytest.mark.parametrize("case", CASES, ids=["-".join(c) for c in CASES])
def test_limits_and_mass_agree(robots, case):
    robot = robots[case]
    a = robot.kinematics("pinocchio").joint_limits()
    b = robot.kinematics("mujoco").joint_limits()
    assert np.array_equal(a.lower, b.lower) and np.array_equal(a.upper, b.upper)
    assert np.allclose(a.effort, b.effort)
    assert np.all(a.velocity > 0) and np.all(a.lower < a.upper)
    pin_mass = sum(inertia.mass for inertia in robot.pin_model.inertias)
    mj_mass = robot.mj_model.body_mass[list(robot.mj_body_ids)].sum()
    assert abs(pin_mass - mj_mass) < 1e-9
    expected = {"g1": 33.34, "talos": 90.27}[case[0]]
    assert abs(mj_mass - expected) < 0.01


@pytest.fixture(scope="module")
def planar():
    return load_robot("planar_3link")


@pytest.mark.parametrize("backend", ["pinocchio", "mujoco"])
def test_planar_arm_matches_its_closed_form(planar, backend):
    lengths = np.array([0.5, 0.4, 0.3])
    base = np.array([0.0, 0.0, 1.3])
    kin = planar.kinematics(backend)
    rng = np.random.default_rng(2)
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, 3)
        kin.update(q)
        angles = np.cumsum(q)  # absolute link angles, from +x towards +z
        tip = base + np.array([lengths @ np.cos(angles), 0.0, lengths @ np.sin(angles)])
        assert np.allclose(kin.frame_pose("tool").position, tip, atol=1e-12)
        # d tip / d q_i: sum over links j >= i of l_j [-sin, 0, cos](angle_j)
        jac = np.zeros((3, 3))
        for i in range(3):
            jac[0, i] = -(lengths[i:] @ np.sin(angles[i:]))
            jac[2, i] = lengths[i:] @ np.cos(angles[i:])
        full = kin.frame_jacobian("tool")
        assert np.allclose(full[:3], jac, atol=1e-12)
        assert np.allclose(full[3:], [[0, 0, 0], [-1, -1, -1], [0, 0, 0]], atol=1e-12)  # about -y
        # the tool points along the last link
        assert np.allclose(kin.frame_pose("tool").rotation[:, 0], [np.cos(angles[2]), 0, np.sin(angles[2])], atol=1e-12)
