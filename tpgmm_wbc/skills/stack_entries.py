"""What a task-stack file says about skills: learned weights and the ``skills`` list.

The control room's builder (:mod:`tpgmm_wbc.control.stack.builder`) hands these entries to
:class:`SkillEntries`; :func:`tpgmm_wbc.runtime.load_stack` connects the two.

* A task's ``weight: {model: file.npz, output: name | [dims], scale: s}`` binds the task to
  an output of a TP-GMM file (:class:`~tpgmm_wbc.skills.learned_model.LearnedModel`, one per
  file).
* ``skills: [{type: bimanual, model: file.npz, ...}]`` builds a skill of a registered type
  (:data:`SKILL_TYPES`) over tasks of the file; see ``docs/task_stacks.md`` for the keys.

Relative model paths are relative to the stack file's folder. Every problem raises
:class:`~tpgmm_wbc.control.stack.StackFileError` naming the key.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..control.stack import Node, StackBuilder
from ..control.stack.schema import LEARNED_KEYS, LEARNED_TYPES
from ..control.tasks import HierarchyTask, OrientationTask, PositionTask, PostureTask, Task
from ..errors import FileFormatError, InputError
from ..learning.storage import read_model
from ..learning.tpgmm import TPGMM
from .bimanual.skill import BimanualSkill
from .configuration import ConfigurationModel, ConfigurationSkill
from .learned_model import LearnedModel
from .priorities import COVARIANCES, PriorityModel, PrioritySkill
from .skill import Skill


def _model_path(builder: StackBuilder, node: Node) -> Path:
    path = Path(node.string())
    return path if path.is_absolute() else (builder.folder / path).resolve()


def _read_model(node: Node, path: Path) -> tuple[TPGMM, dict[str, Any]]:
    """A TP-GMM file and its metadata (a mapping: the storage checks it), or a located error."""
    try:
        model, metadata = read_model(path, "tpgmm")
    except FileFormatError as exc:
        raise node.error("an existing tpgmm-wbc TP-GMM file (storage.save_model)", exc.problem) from None
    return model, metadata


def _is_dimensions(value: object) -> bool:
    """A non-empty list of integers (JSON ``true`` is not an integer)."""
    return (
        isinstance(value, list)
        and len(value) > 0
        and all(isinstance(d, int) and not isinstance(d, bool) and d >= 0 for d in value)
    )


def _model_io(node: Node, path: Path, metadata: Mapping[str, Any]) -> tuple[list[int], dict[str, list[int]]]:
    """The metadata's ``inputs`` (default ``[0]``) and ``outputs`` (default none), checked."""
    inputs = metadata.get("inputs", [0])
    if not _is_dimensions(inputs):
        raise node.error(
            f"a TP-GMM file whose metadata 'inputs' is a list of dimensions (integers >= 0) ({path.name})",
            f"inputs {json.dumps(inputs)}",
        )
    outputs = metadata.get("outputs", {})
    if not isinstance(outputs, Mapping) or not all(_is_dimensions(dims) for dims in outputs.values()):
        raise node.error(
            f"a TP-GMM file whose metadata 'outputs' maps names to lists of dimensions (integers >= 0) ({path.name})",
            f"outputs {json.dumps(outputs)}",
        )
    return inputs, dict(outputs)


# ----------------------------------------------------------------------- skill types
def _delay(entries: dict[str, Node]) -> float:
    """The entry's ``delay`` (s, default 0)."""
    return entries["delay"].number(minimum=0.0) if "delay" in entries else 0.0


def _located(node: Node, build: Callable[[], Any]) -> Any:
    """``build()``, its InputError located at ``node``."""
    try:
        return build()
    except InputError as exc:
        raise node.error(exc.expected, exc.got) from None


def _pose(node: Node) -> tuple[np.ndarray, np.ndarray]:
    """An ``object`` entry: ``position`` (3,) m and ``orientation`` (4,) quaternion."""
    pose = node.mapping(("position", "orientation"), required=("position", "orientation"))
    return pose["position"].array((3,)), pose["orientation"].array((4,))


def _bimanual(
    builder: StackBuilder,
    node: Node,
    entries: dict[str, Node],
    model: TPGMM,
    metadata: Mapping[str, Any],
    tasks: Mapping[str, Task],
) -> Skill:
    """``type: bimanual``: :class:`~tpgmm_wbc.skills.bimanual.skill.BimanualSkill`."""
    object_position, object_orientation = _pose(entries["object"])
    names = dict(BimanualSkill.TASKS)
    if "tasks" in entries:
        for side, item in entries["tasks"].mapping(("left", "right")).items():
            pair = item.strings()
            if len(pair) != 2:
                raise item.error("[position task, orientation task]")
            names[side] = (pair[0], pair[1])
    for side, (position, orientation) in names.items():
        for name, kind in ((position, "position"), (orientation, "orientation")):
            if not isinstance(tasks.get(name), PositionTask if kind == "position" else OrientationTask):
                raise node.child("tasks", names).error(
                    f"the name of a {kind} task of this file for the {side} hand", repr(name)
                )
    delay = _delay(entries)
    return _located(
        node,
        lambda: BimanualSkill(model, object_position, object_orientation, tasks=names, delay=delay),
    )


def _configuration(
    builder: StackBuilder,
    node: Node,
    entries: dict[str, Node],
    model: TPGMM,
    metadata: Mapping[str, Any],
    tasks: Mapping[str, Task],
) -> Skill:
    """``type: configuration``: :class:`~tpgmm_wbc.skills.configuration.ConfigurationSkill`
    over a posture task of the file on the model's joints."""
    where = entries["model"].string()
    learned = _located(entries["model"], lambda: ConfigurationModel.from_file_contents(model, dict(metadata), where))
    name = entries["task"].string() if "task" in entries else "configuration"
    task = tasks.get(name)
    if not isinstance(task, PostureTask):
        raise node.child("task", name).error("the name of a posture task of this file", repr(name))
    if list(task.joints or []) != learned.joints:
        raise node.child("task", name).error(
            f"a posture task over the model's joints ({', '.join(learned.joints)})", f"joints {task.joints}"
        )
    position, orientation = _pose(entries["object"]) if "object" in entries else ((0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0))
    delay = _delay(entries)
    return _located(node, lambda: ConfigurationSkill(learned, position, orientation, task=name, delay=delay))


def _priorities(
    builder: StackBuilder,
    node: Node,
    entries: dict[str, Node],
    model: TPGMM,
    metadata: Mapping[str, Any],
    tasks: Mapping[str, Task],
) -> Skill:
    """``type: priorities``: :class:`~tpgmm_wbc.skills.priorities.PrioritySkill` over the
    file's candidate hierarchy tasks (``candidates``, one per order of the model)."""
    where = entries["model"].string()
    learned = _located(entries["model"], lambda: PriorityModel.from_file_contents(model, dict(metadata), where))
    names = entries["candidates"].strings()
    for name in names:
        if not isinstance(tasks.get(name), HierarchyTask):
            raise node.child("candidates", names).error("the names of hierarchy tasks of this file", repr(name))
    delay = _delay(entries)
    covariance = entries["covariance"].string(COVARIANCES) if "covariance" in entries else "full"
    return _located(node, lambda: PrioritySkill(learned, names, delay=delay, covariance=covariance))


#: Skill types a stack file may name: type -> (extra keys, required keys, builder).
SKILL_TYPES: dict[str, tuple[tuple[str, ...], tuple[str, ...], Callable[..., Skill]]] = {
    "bimanual": (("object", "tasks", "delay"), ("object",), _bimanual),
    "configuration": (("object", "task", "delay"), (), _configuration),
    "priorities": (("candidates", "delay", "covariance"), ("candidates",), _priorities),
}


class SkillEntries:
    """The :class:`~tpgmm_wbc.control.stack.StackExtensions` of the skills room."""

    def __init__(self) -> None:
        self.models: dict[Path, LearnedModel] = {}

    # -- learned weights -----------------------------------------------------------------
    def learned_weight(self, builder: StackBuilder, task: Task, kind: str, node: Node) -> None:
        entries = node.mapping(LEARNED_KEYS, required=("model", "output"))
        if kind not in LEARNED_TYPES:
            raise node.error(
                f"a constant weight: learned weights are for {', '.join(LEARNED_TYPES)} tasks", "a learned weight"
            )
        model = self._learned_model(builder, entries["model"])
        out_node = entries["output"]
        if isinstance(out_node.value, str):
            if out_node.value not in model.outputs:
                names = ", ".join(model.outputs) or "none: the model's metadata names no outputs, give dimensions"
                raise out_node.error(f"an output named in {model.path.name} ({names})")
            dims, label = model.outputs[out_node.value], out_node.value
        else:
            dims = np.array([item.integer() for item in out_node.items(minimum=1)], dtype=int)
            label = str(dims.tolist())
        free = set(model.regressor.out_idx.tolist())
        if not set(dims.tolist()) <= free or len(set(dims.tolist())) != len(dims):
            raise out_node.error(
                f"distinct output dimensions of the model (not its inputs {model.inputs.tolist()}): "
                f"a subset of {sorted(free)}",
                str(dims.tolist()),
            )
        size = 4 if kind == "orientation" else task.dim  # orientation: a quaternion [w, x, y, z]
        if len(dims) != size:
            what = " (a quaternion)" if kind == "orientation" else " (the task's)"
            raise out_node.error(
                f"an output of dimension {size}{what}", f"{label} of dimension {len(dims)} in {model.path.name}"
            )
        scale = entries["scale"].number(minimum=0.0, strict=True) if "scale" in entries else 1.0
        model.bind(task, label, dims, scale, node.key)

    def _learned_model(self, builder: StackBuilder, node: Node) -> LearnedModel:
        path = _model_path(builder, node)
        if path in self.models:
            return self.models[path]
        model, metadata = _read_model(node, path)
        inputs, outputs = _model_io(node, path, metadata)
        try:
            learned = LearnedModel(path, model, inputs, outputs)
        except (InputError, TypeError, ValueError) as exc:
            raise node.error(
                "a TP-GMM whose frames share one local dimension and whose metadata 'inputs' are dimensions of it",
                str(exc),
            ) from None
        self.models[path] = learned
        return learned

    # -- skills --------------------------------------------------------------------------
    def skills(self, builder: StackBuilder, node: Node | None, tasks: Mapping[str, Task]) -> list[Skill]:
        """The learned models of the file's weights, then the skills of its ``skills`` list."""
        out: list[Skill] = list(self.models.values())
        for item in [] if node is None else node.items():
            if not isinstance(item.value, Mapping) or "type" not in item.value:
                raise item.error(f"a skill mapping with a type (one of {', '.join(SKILL_TYPES)})")
            kind = item.child("type", item.value["type"]).string(tuple(SKILL_TYPES))
            extra, required, build = SKILL_TYPES[kind]
            entries = item.mapping(("type", "model", *extra), required=("type", "model", *required))
            model, metadata = _read_model(entries["model"], _model_path(builder, entries["model"]))
            out.append(build(builder, item, entries, model, metadata, tasks))
        return out
