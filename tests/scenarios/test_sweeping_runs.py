"""The sweeping scenario's run files (``runs/<experiment>.npz``), from a short run (2
demonstrations, 0.5 s of each experiment): the documented keys, consistent with each other
and with the robot's kinematics."""

import numpy as np
import pytest

from tpgmm_wbc.geometry import quaternion as quat
from tpgmm_wbc.robots import load_robot
from tpgmm_wbc.scenarios import sweeping
from tpgmm_wbc.scenarios.run_files import load_run
from tpgmm_wbc.scenarios.sweeping.runs import KEYS
from tpgmm_wbc.scenarios.sweeping.scene import HAND_FRAMES

pytestmark = pytest.mark.slow

PUSHES = ("perturb", "perturb_impedance")
RUNS = (
    "reproduce",
    *(f"{push}_{run}" for push in PUSHES for run in ("P1", "P2", "P1_unpushed", "P2_unpushed")),
    "extrapolate",
)


class Hook:
    """A live hook (``observer(sim, skill)``, as ``tpgmm-wbc run sweeping --view`` passes)
    keeping every tick's joint state."""

    def __init__(self):
        self.states = []

    def __call__(self, sim, skill) -> None:
        self.states.append(sim.robot_state()[0].copy())


HOOK = Hook()


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweeping_runs")
    metrics = sweeping.run(out, "all", duration=0.5, n_demonstrations=2, progress=False, bic=False, live=HOOK)
    return out, metrics


def test_the_live_hook_sees_every_tick_of_every_run(result):
    """Each run file's q (every tick of the run) is a contiguous block of the hook's states:
    the reproduce, both push experiments (each model pushed and unpushed) and extrapolate."""
    out, metrics = result
    states = np.array(HOOK.states)
    for name in RUNS:
        q = load_run(out / "runs" / f"{name}.npz")[0]["q"]
        starts = np.flatnonzero((states == q[0]).all(axis=1))
        assert any(np.array_equal(states[i : i + len(q)], q) for i in starts), name


def test_every_run_has_its_file_with_the_documented_keys(result):
    out, metrics = result
    assert set(metrics["runs"]) == set(RUNS)
    for name in RUNS:
        assert f"runs/{name}.npz" in metrics["files"] and metrics["runs"][name] == str(out / "runs" / f"{name}.npz")
        arrays, meta = load_run(out / "runs" / f"{name}.npz")
        assert set(arrays) == set(KEYS) and meta["keys"] == KEYS, name
        assert (meta["scenario"], meta["experiment"], meta["robot"], meta["base"]) == (
            "sweeping",
            name,
            "talos",
            "fixed",
        )
        assert meta["dt_s"] == pytest.approx(metrics["control_tick_ms"] * 1e-3)
        n = len(arrays["time"])
        assert n == round(0.5 / meta["dt_s"]) and np.allclose(np.diff(arrays["time"]), meta["dt_s"])
        assert arrays["q"].shape == arrays["q_target"].shape == (n, arrays["q"].shape[1])
        experiment = name.rsplit("_P", 1)[0]
        pushed = experiment in PUSHES and not name.endswith("unpushed")
        assert (meta["push"] == metrics[experiment]["push"]) if pushed else meta["push"] is None, name
        assert np.abs(arrays["force"]).max() > 0 if pushed else not arrays["force"].any(), name
    assert load_run(out / "runs" / "extrapolate.npz")[1]["area"] == metrics["extrapolate"]["area"]


def _hand_errors(result) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per sampled tick and hand: |FK(q_k) - x_k| (m), the angle between FK's and the
    recorded orientation (rad), and one physics step's share of the hand's motion over the
    tick, |x_{k+1} - x_k| timestep / dt (m)."""
    from tpgmm_wbc.simulation import Simulator

    arrays, meta = load_run(result[0] / "runs" / "reproduce.npz")
    robot = load_robot(meta["robot"], base=meta["base"])
    kinematics, timestep = robot.kinematics("pinocchio"), Simulator(robot).timestep
    position, angle, step = [], [], []
    for k in range(0, len(arrays["time"]) - 1, 25):
        kinematics.update(arrays["q"][k])
        for side, frame in HAND_FRAMES.items():
            pose, x = kinematics.frame_pose(frame), arrays[f"{side}_position"]
            position.append(np.abs(pose.position - x[k]).max())
            angle.append(quat.angle_between(pose.quaternion, arrays[f"{side}_orientation"][k]))
            step.append(np.abs(x[k + 1] - x[k]).max() * timestep / meta["dt_s"])
    return np.array(position), np.array(angle), np.array(step)


def test_recorded_hand_poses_are_the_kinematics_of_the_recorded_joints(result):
    """The run file's hand poses are the forward kinematics of its joints (the simulator
    updates the frames after integrating, so pose and q are of the same instant)."""
    position, angle, _ = _hand_errors(result)
    assert position.max() < 1e-9 and angle.max() < 1e-8


def test_the_recorded_runs_are_what_the_metrics_were_computed_from(result):
    """The reproduction's RMSE against demonstration 0, recomputed from the run file."""
    from tpgmm_wbc.scenarios.sweeping import experiments
    from tpgmm_wbc.skills.bimanual.recording import BimanualRecording

    out, metrics = result
    arrays, meta = load_run(out / "runs" / "reproduce.npz")
    recording = BimanualRecording.load(out / "demonstrations" / "demonstration_0.npz")
    assert experiments.tracking_errors(arrays, recording, meta["dt_s"]) == metrics["reproduce"]["tracking"]
