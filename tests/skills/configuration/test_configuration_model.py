"""The configuration-space TP-GMM (thesis ch. 5) on G1: learning data, candidates, product.

Synthetic demonstrations (smooth joint trajectories of the upper body, an object pose per
demonstration) stand in for a teacher: the properties checked hold for any data."""

import numpy as np
import pytest

from tpgmm_wbc.control.model import ControlModel
from tpgmm_wbc.errors import InputError
from tpgmm_wbc.learning.task_parameters import TaskParameters
from tpgmm_wbc.skills.configuration import (
    ConfigurationModel,
    JointFrame,
    NullSpaceFrame,
    PointsFrame,
    frame_data,
)

HANDS = ["left_tool", "right_tool"]


def test_a_demonstrated_configuration_is_its_own_candidate(g1, make_demos):
    """Seen from any frame, a configuration's own local data maps back onto it: ``A X + b = q``
    (the Euler step from q to q's own pose is zero), for (5.13), (5.15) and (5.17)."""
    joints, demos = make_demos(g1, n=1, steps=5)
    frames = [PointsFrame(HANDS, relative=True), JointFrame(), NullSpaceFrame(HANDS, ["left_elbow_link"])]
    data = frame_data(g1, frames, joints, demos)[0]
    kin = ControlModel(g1)
    cols = [g1.joint_names.index(j) for j in joints]
    for frame in frames:
        frame.bind(kin, joints)
    for t in range(5):
        kin.update(demos[0].q[t])
        for j, frame in enumerate(frames):
            A, b = frame.parameters(kin, demos[0].object_pose)
            assert np.abs(A @ data[j][t, 1:] + b - demos[0].q[t, cols]).max() < 1e-10, frame.name


def test_two_step_reproduction_equals_regress_per_frame(g1, learned):
    """GMR per frame then the operators equals TPGMM.regress_per_frame with blkdiag(1, A_j)."""
    joints, demos, model = learned
    kin = ControlModel(g1)
    q = demos[1].q[20]
    kin.update(q)
    pose = demos[1].object_pose
    got = model.at(1.3, kin, pose)
    frames = []
    for frame in model.frames:
        A, b = frame.parameters(kin, pose)
        k, d = A.shape
        full = np.zeros((k + 1, d + 1))
        full[0, 0], full[1:, 1:] = 1.0, A
        frames.append(TaskParameters(full, np.r_[0.0, b]))
    ref = model.tpgmm.regress_per_frame(frames, [[1.3]])
    assert np.abs(got.mean - ref.mean[0]).max() < 1e-9
    assert np.abs(got.covariance - ref.covariance[0]).max() < 1e-9 * np.abs(ref.covariance[0]).max()
    for j in range(2):
        assert np.abs(got.means[j] - ref.frame_means[j][0]).max() < 1e-9
    # the pose frame's candidate covariance has the rank of the hands' 12 pose coordinates
    assert np.linalg.matrix_rank(got.covariances[0], tol=1e-14) == 12


def test_model_file_round_trip(g1, learned, tmp_path):
    joints, demos, model = learned
    path = model.save(tmp_path / "skill.npz", robot="g1")
    loaded = ConfigurationModel.load(path)
    kin = ControlModel(g1)
    kin.update(demos[0].q[10])
    a, b = model.at(0.7, kin, demos[0].object_pose), loaded.at(0.7, kin, demos[0].object_pose)
    assert np.array_equal(a.mean, b.mean) and np.array_equal(a.covariance, b.covariance)
    assert [f.describe() for f in loaded.frames] == [f.describe() for f in model.frames]


def test_a_model_file_of_another_skill_is_refused(tmp_path, learned):
    from tpgmm_wbc.learning.storage import save_model

    path = save_model(tmp_path / "other.npz", learned[2].tpgmm, {"skill": "bimanual"})
    with pytest.raises(InputError, match="skill"):
        ConfigurationModel.load(path)
