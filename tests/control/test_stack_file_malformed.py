"""Hostile and careless stack files (issue 13, items 4 and 5): weights the QP cannot use,
duplicate keys, alias bombs and model files with broken headers are refused at load with a
located StackFileError; a weight whose rounding left a tiny negative entry is used."""

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from tpgmm_wbc.control import SolveStatus
from tpgmm_wbc.control.stack import StackFileError
from tpgmm_wbc.learning.storage import HEADER_KEY, read_archive, save_model
from tpgmm_wbc.learning.tpgmm import TPGMM
from tpgmm_wbc.robots import load_robot
from tpgmm_wbc.runtime import load_stack

HANDS = """\
robot: talos
base: fixed
tick: 0.002
solver: daqp
damping: 1.0e-12
tasks:
  - name: left_hand
    type: frame_pose
    frame: left_tool
    gain: 50.0
    weight: {weight}
  - name: posture
    type: posture
    gain: 5.0
    weight: 1.0e-3
"""


@pytest.fixture(scope="module")
def talos():
    return load_robot("talos", base="fixed")


def _write(tmp_path: Path, text: str, name: str = "stack.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


# ------------------------------------------------------------------------ weights
def test_tiny_negative_diagonal_weight_is_clipped_and_every_tick_solves(tmp_path, talos):
    weight = np.eye(6)
    weight[2, 2] = -1e-14  # rounding of a zero, within the PSD tolerance
    stack = load_stack(_write(tmp_path, HANDS.format(weight=json.dumps(weight.tolist()))), robot=talos)
    task = stack.task("left_hand")
    assert np.isfinite(task.factor).all() and task.weight[2, 2] == 0.0
    stack.set_current_targets()
    q = talos.home.copy()
    for _ in range(3):
        q, result = stack.controller.step(q)
        assert result.status == SolveStatus.SOLVED and not result.message, result.message


@pytest.mark.parametrize(
    "weight, bound",
    [
        ("1.0e+300", "MAX_WEIGHT"),
        ("[1.0, 1.0, 1.0, 1.0, 1.0, 2.0e+6]", "MAX_WEIGHT"),
        ("[1.0, 1.0, 1.0e-12, 1.0, 1.0, 1.0]", "MAX_CONDITION"),
    ],
)
def test_weights_the_qp_cannot_use_are_refused_naming_the_bound(tmp_path, talos, weight, bound):
    path = _write(tmp_path, HANDS.format(weight=weight))
    with pytest.raises(StackFileError) as info:
        load_stack(path, robot=talos)
    error = info.value
    assert error.key == "tasks[0].weight" and bound in error.expected, str(error)
    assert str(path) in str(error)


def test_huge_weight_in_a_mapping_source_is_refused(talos):
    content = {
        "robot": "talos",
        "base": "fixed",
        "tick": 0.002,
        "tasks": [{"name": "hand", "type": "position", "frame": "left_tool", "weight": 1e300}],
    }
    with pytest.raises(StackFileError, match="MAX_WEIGHT"):
        load_stack(content, robot=talos)


# ------------------------------------------------------------------- YAML itself
@pytest.mark.parametrize(
    "text, line, key",
    [
        (HANDS.format(weight="1.0").replace("tick: 0.002\n", "tick: 0.002\ntick: 0.004\n"), 4, "tick"),
        (HANDS.format(weight="1.0\n    weight: 5.0"), 12, "weight"),
        (HANDS.format(weight="1.0").replace("frame: left_tool", "frame: left_tool\n    gain: 10.0"), 11, "gain"),
    ],
)
def test_duplicate_keys_are_an_error_with_their_line(tmp_path, talos, text, line, key):
    path = _write(tmp_path, text)
    with pytest.raises(StackFileError) as info:
        load_stack(path, robot=talos)
    error = info.value
    assert error.key == f"line {line}" and repr(key) in error.got and "each key once" in error.expected, str(error)


def test_merge_keys_may_still_be_overridden(tmp_path, talos):
    text = HANDS.format(weight="1.0").replace(
        "  - name: posture\n    type: posture\n    gain: 5.0\n",
        "  - &hand {name: right_hand, type: position, frame: right_tool, gain: 5.0}\n"
        "  - <<: *hand\n    name: other_hand\n    gain: 7.0\n"
        "  - name: posture\n    type: posture\n    gain: 5.0\n",
    )
    stack = load_stack(_write(tmp_path, text), robot=talos)
    assert stack.task("other_hand").gain == 7.0 and stack.task("right_hand").gain == 5.0


def test_nesting_too_deep_is_a_stack_file_error(tmp_path):
    path = _write(tmp_path, "robot: talos\ntick: 0.002\ntasks: " + "[" * 5000 + "]" * 5000 + "\n")
    with pytest.raises(StackFileError) as info:
        load_stack(path)
    assert info.value.key == "(file)"


def _alias_bomb(levels: int = 9, width: int = 9) -> str:
    """``width ** levels`` numbers from nested anchors of ``width`` aliases each (~350 bytes)."""
    text = "&a0 [" + ", ".join(["1.0"] * width) + "]"
    for k in range(1, levels):
        text = f"&a{k} [{text}, " + ", ".join([f"*a{k - 1}"] * (width - 1)) + "]"
    return text


# Run in a child process with a time-out and an address-space cap: on a loader that builds
# the arrays this takes ~30 s and 3.5 GB, and must neither hang nor swap the test run.
_CHILD = textwrap.dedent(
    """
    import resource, sys, time
    from tpgmm_wbc.control.stack import StackFileError, build_stack
    from tpgmm_wbc.robots import load_robot
    robot = load_robot("planar_3link")
    source = sys.argv[1]
    if source == "mapping":  # the same bomb as Python lists sharing their items
        level = [1.0] * 9
        for _ in range(8):
            level = [level] * 9
        tasks = [{"name": "t", "type": "position", "frame": "tool", "weight": level}]
        source = {"robot": "planar_3link", "tick": 0.01, "tasks": tasks}
    with open("/proc/self/status") as status:
        vm = next(int(line.split()[1]) for line in status if line.startswith("VmSize:")) * 1024
    resource.setrlimit(resource.RLIMIT_AS, (vm + 1024**3, resource.RLIM_INFINITY))  # 1 GiB more
    start = time.perf_counter()
    try:
        build_stack(source, robot=robot)
        print("LOADED")
    except StackFileError as exc:
        print("REFUSED", exc.key, exc.expected)
    except MemoryError:
        print("MEMORY")
    print(f"SECONDS {time.perf_counter() - start:.3f}")
    """
)


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs Linux /proc for the memory cap")
@pytest.mark.parametrize("source", ["file", "mapping"])
def test_alias_bomb_is_refused_at_once_and_with_little_memory(tmp_path, source):
    if source == "file":
        task = f"{{name: t, type: position, frame: tool, weight: {_alias_bomb()}}}"
        text = f"robot: planar_3link\ntick: 0.01\ntasks:\n  - {task}\n"
        source = str(_write(tmp_path, text))
    try:
        child = subprocess.run(
            [sys.executable, "-c", _CHILD, source], capture_output=True, text=True, timeout=120, check=False
        )
    except subprocess.TimeoutExpired:
        pytest.fail("the alias bomb was still being read after 120 s")
    out = child.stdout
    assert child.returncode == 0, child.stderr[-2000:]
    assert "REFUSED (file)" in out and "MAX_ELEMENTS" in out, out + child.stderr[-2000:]
    seconds = float(out.split("SECONDS")[1])
    assert seconds < 5.0, out


def test_recursive_alias_is_refused(tmp_path):
    path = _write(tmp_path, "robot: talos\ntick: 0.002\ntasks: &loop [*loop]\n")
    with pytest.raises(StackFileError) as info:
        load_stack(path)
    assert info.value.key == "(file)" and "recursive" in info.value.expected


# ------------------------------------------------------------- learned model files
def _model(folder: Path, metadata: dict | None = None) -> Path:
    rng = np.random.default_rng(0)
    means = [rng.normal(size=(2, 4))]
    model = TPGMM(np.array([0.5, 0.5]), means, [np.stack([np.eye(4)] * 2)])
    return save_model(folder / "reach.npz", model, metadata or {"inputs": [0], "outputs": {"left_hand": [1, 2, 3]}})


def _with_header(path: Path, change) -> Path:
    arrays, header = read_archive(path, "tpgmm")
    change(header)
    arrays[HEADER_KEY] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    np.savez(path, **arrays)
    return path


LEARNED = HANDS.replace("type: frame_pose", "type: position").format(weight="{model: reach.npz, output: left_hand}")


@pytest.mark.parametrize("metadata", ["drop", [1, 2], None])
def test_model_file_without_a_metadata_mapping_is_a_stack_file_error(tmp_path, talos, metadata):
    def change(header):
        if metadata == "drop":
            del header["metadata"]
        else:
            header["metadata"] = metadata

    _with_header(_model(tmp_path), change)
    with pytest.raises(StackFileError) as info:
        load_stack(_write(tmp_path, LEARNED), robot=talos)
    assert info.value.key == "tasks[0].weight.model" and "metadata" in info.value.got, str(info.value)


@pytest.mark.parametrize(
    "metadata, what",
    [
        ({"inputs": [True], "outputs": {"left_hand": [1, 2, 3]}}, "inputs"),
        ({"inputs": [0.5], "outputs": {"left_hand": [1, 2, 3]}}, "inputs"),
        ({"inputs": [0], "outputs": {"left_hand": [1, True, 3]}}, "outputs"),
        ({"inputs": [0], "outputs": [[1, 2, 3]]}, "outputs"),
    ],
)
def test_model_metadata_of_the_wrong_types_is_a_stack_file_error(tmp_path, talos, metadata, what):
    _model(tmp_path, metadata)
    with pytest.raises(StackFileError) as info:
        load_stack(_write(tmp_path, LEARNED), robot=talos)
    error = info.value
    assert error.key == "tasks[0].weight.model" and f"'{what}'" in error.expected, str(error)


def test_an_empty_robots_folder_is_named_in_the_error(tmp_path, monkeypatch):
    """With no robot definitions found, the error says where it looked (not 'one of , ')."""
    from tpgmm_wbc.control.stack import StackFileError
    from tpgmm_wbc.runtime import load_stack

    monkeypatch.setenv("TPGMM_WBC_ROBOTS_DIR", str(tmp_path))
    with pytest.raises(StackFileError) as info:
        load_stack({"robot": "talos", "tick": 0.002, "tasks": [{"name": "p", "type": "posture"}]})
    assert info.value.key == "robot" and str(tmp_path) in info.value.expected and "one of ," not in str(info.value)
