"""The shaking scenario end to end (short), its inputs, and the shipped stack file that runs
the learned skill without the scenario."""

import json

import numpy as np
import pytest

from tpgmm_wbc.errors import InputError
from tpgmm_wbc.runtime.loop import ControlLoop, KinematicPlant
from tpgmm_wbc.runtime.stack_file import load_stack
from tpgmm_wbc.scenarios import shaking
from tpgmm_wbc.scenarios.run_files import load_run
from tpgmm_wbc.skills.configuration import ConfigurationModel, ConfigurationSkill


@pytest.mark.slow
def test_a_short_run_writes_models_runs_figures_and_metrics(tmp_path):
    out = tmp_path / "shaking"
    metrics = shaking.run(out, n_demonstrations=2, duration=1.5, bic=False, frequency_table=False, progress=False)
    assert json.loads((out / "metrics.json").read_text())["demonstrations"] == 2
    poses = metrics["reproduce"]["poses"]
    assert len(poses) == 3
    for m in poses:
        assert {
            "grasp_position_error_m",
            "grasp_orientation_error_deg",
            "bottle_grasped",
            "shoulder_amplitude_ratio",
            "shoulder_frequency_ratio",
            "frame_dominance",
        } <= set(m)
        assert set(m["frame_dominance"]) == {"reach_grasp", "shaking"}
        assert m["ticks"] == {"ok": 750}  # 1.5 s of 2 ms ticks, none held
    assert {"joint_frame_only", "bottle_frame_only"} <= set(metrics["ablation"])
    assert {"null_space", "bottle_frame_only", "palm_gap_max_m"} <= set(metrics["null_space"])
    frames = {"P2": 2, "joint_frame_only": 1, "bottle_frame_only": 1, "null_space": 2}
    for name, count in frames.items():
        model = ConfigurationModel.load(out / "model" / f"{name}.npz")
        assert len(model.frames) == count and len(model.joints) == 17
    arrays, metadata = load_run(out / "runs" / "reproduce_0.npz")
    assert arrays["q"].shape[1] == 17 and arrays["candidates"].shape[1:] == (2, 17)
    assert np.all(np.diff(arrays["time"]) > 0) and metadata["frames"] == ["bottle", "joints"]
    for figure in metrics["figures"]:
        assert (out / figure).stat().st_size > 10_000
    assert sorted(metrics["files"]) == sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file())


def test_bad_options_are_refused_before_anything_runs(tmp_path):
    with pytest.raises(InputError, match="experiment"):
        shaking.run(tmp_path / "a", experiment="shake_it")
    with pytest.raises(InputError, match="n_demonstrations"):
        shaking.run(tmp_path / "b", n_demonstrations=1)
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_the_shipped_stack_runs_the_learned_skill_without_the_scenario():
    """tasks/g1_shaking_skill.yaml names the skill and its model file: loaded by the library
    alone, the skill moves the upper body towards the product of its frames."""
    stack = load_stack("g1_shaking_skill")
    skill = next(s for s in stack.skills if isinstance(s, ConfigurationSkill))
    assert [f.name for f in skill.model.frames] == ["bottle", "joints"]
    task = stack.task("configuration")
    assert list(task.joints) == skill.model.joints
    plant = KinematicPlant(stack)
    loop = ControlLoop(stack, plant)
    reports = loop.run(int(2.0 / stack.dt))
    assert not reports  # every tick solved
    columns = [stack.robot.joint_names.index(j) for j in skill.model.joints]
    reached = plant.q[stack.controller.model.n_base_q + np.array(columns)]
    assert np.abs(reached - skill.last.mean).max() < 0.02  # tracking the product (rad)
    assert np.abs(reached - stack.robot.home[columns]).max() > 0.05  # and it moved
