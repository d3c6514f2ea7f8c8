"""Task-stack files: a whole-body controller described in YAML (``tasks/*.yaml``).

A stack file names the robot, the control tick, the QP solver, the tasks (type, frames,
gain, constant or learned weight), the limits, and optionally strict priority levels and
candidate hierarchies for the soft weighting of hierarchies (6.6). :func:`load_stack`
validates it completely before anything runs and builds the controller core's Python
objects (:mod:`tpgmm_wbc.control.tasks`, :mod:`tpgmm_wbc.control.limits`,
:class:`tpgmm_wbc.control.Controller`); the same stack can be built from Python with those
classes directly. The format, key by key, is in ``docs/task_stacks.md``.

Every problem in a file raises :class:`StackFileError` naming the file, the key (a path such
as ``tasks[2].weight``) and the expected form, e.g.::

    tasks/bad.yaml: tasks[2].weight: expected a positive semi-definite (3, 3) matrix, got eigenvalue -1

A *learned* weight ``{model: file.npz, output: name, scale: s}`` takes a task's target and
weight from a TP-GMM (:func:`tpgmm_wbc.learning.storage.save_model`) at every tick: the GMR mean of
the output's dimensions becomes the target, ``scale * covariance^-1`` the weight
(:class:`LearnedModel`, :class:`LearnedWeight`; evaluated by the control loop).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
import yaml

from ..errors import FileFormatError, InputError, TpgmmWbcError
from ..learning.online import OnlineTPGMR
from ..robots import Robot, UnknownFrameError, UnknownRobotError, available_robots, load_robot
from ..learning.storage import read_archive
from ..learning.storage import load_model as _load_tpgmm
from ..learning.task_parameters import TaskParameters
from ..learning.tpgmm import TPGMM
from . import limits as lim
from . import tasks as tk
from .controller import Controller
from .errors import LimitDefinitionError
from .priorities import HierarchyBlend, Priority, SoftPriority, StrictPriority
from .solvers import available_solvers
from .weights import quaternion_covariance_to_tangent, weight_matrix

TOP_KEYS = ("robot", "base", "tick", "solver", "damping", "kinematics", "tasks", "limits", "levels", "description")
TASK_TYPES = ("frame_pose", "position", "orientation", "relative_pose", "posture", "com", "linear", "hierarchy")
LEARNED_TYPES = ("position", "orientation", "com", "posture", "linear", "hierarchy")
# Keys every task accepts, and the extra keys of each type.
COMMON_TASK_KEYS = ("name", "type", "gain", "weight", "lm_damping", "hard", "target", "rows")
TYPE_KEYS = {
    "frame_pose": ("frame", "weight_axes"),
    "position": ("frame",),
    "orientation": ("frame", "weight_axes"),
    "relative_pose": ("frame", "root", "weight_axes"),
    "posture": ("joints",),
    "com": (),
    "linear": ("dim", "matrix", "velocity"),
    "hierarchy": ("order", "form", "compensated", "pinv_damping"),
}
LIMIT_KEYS = {
    "configuration": ("gain", "margin", "joints"),
    "velocity": ("scale", "velocities"),
    "collision": ("pairs", "gain", "minimum_distance", "detection_distance"),
}
LEARNED_KEYS = ("model", "output", "scale")


class StackFileError(InputError):
    """A task-stack file is malformed.

    Args:
        path: the file (or ``"<dict>"`` for a stack given as a mapping).
        key: where in the file, e.g. ``"tasks[2].weight"`` (``"(file)"`` for the whole file).
        expected: the expected form, in words.
        got: what was found, in words.
    """

    def __init__(self, path: object, key: str, expected: str, got: str | None = None):
        self.path = path
        self.key = key
        super().__init__(f"{path}: {key}", expected, got)


def _describe(value: object) -> str:
    """A short description of a YAML value for error messages."""
    if value is None:
        return "nothing (null)"
    if isinstance(value, (bool, int, float)):
        return repr(value)
    if isinstance(value, str):
        return repr(value) if len(value) < 60 else repr(value[:57] + "...")
    if isinstance(value, Mapping):
        return "a mapping with keys " + ", ".join(map(str, value))
    if isinstance(value, (list, tuple)):
        try:
            array = np.asarray(value, dtype=float)
            return f"shape {array.shape}"
        except (TypeError, ValueError):
            return f"a list of {len(value)}"
    return type(value).__name__


@dataclass(frozen=True)
class _Node:
    """A value of the file with its key path, for validation with located errors."""

    file: object
    key: str
    value: Any

    def error(self, expected: str, got: str | None = None) -> StackFileError:
        return StackFileError(self.file, self.key, expected, _describe(self.value) if got is None else got)

    def child(self, name: str | int, value: Any) -> "_Node":
        key = f"{self.key}[{name}]" if isinstance(name, int) else (f"{self.key}.{name}" if self.key else name)
        return _Node(self.file, key, value)

    def mapping(self, allowed: Iterable[str], required: Iterable[str] = ()) -> dict[str, "_Node"]:
        """The entries of a mapping; unknown keys (typos) and missing required ones raise."""
        if not isinstance(self.value, Mapping):
            raise self.error("a mapping")
        allowed = tuple(allowed)
        for name in self.value:
            if name not in allowed:
                raise self.child(str(name), self.value[name]).error(
                    f"a known key here (one of {', '.join(allowed)})", f"unknown key {name!r}")
        for name in required:
            if name not in self.value:
                raise self.child(name, None).error(f"a value (required key of {self.key or 'the file'})", "nothing")
        return {name: self.child(name, value) for name, value in self.value.items()}

    def items(self, minimum: int = 0) -> list["_Node"]:
        if not isinstance(self.value, (list, tuple)) or len(self.value) < minimum:
            raise self.error(f"a list of at least {minimum}" if minimum else "a list")
        return [self.child(i, v) for i, v in enumerate(self.value)]

    def string(self, choices: Sequence[str] | None = None) -> str:
        if not isinstance(self.value, str) or (choices is not None and self.value not in choices):
            raise self.error(f"one of {', '.join(choices)}" if choices is not None else "a string")
        return self.value

    def strings(self) -> list[str]:
        return [item.string() for item in self.items(minimum=1)]

    def number(self, minimum: float | None = None, maximum: float | None = None, strict: bool = False) -> float:
        value = self.value
        ok = isinstance(value, (int, float)) and not isinstance(value, bool) and np.isfinite(value)
        if ok and minimum is not None:
            ok = value > minimum if strict else value >= minimum
        if ok and maximum is not None:
            ok = value <= maximum
        if not ok:
            bounds = ""
            if minimum is not None:
                bounds += f" {'>' if strict else '>='} {minimum}"
            if maximum is not None:
                bounds += f"{' and' if bounds else ''} <= {maximum}"
            raise self.error("a finite number" + bounds)
        return float(value)

    def integer(self, minimum: int = 0) -> int:
        if not isinstance(self.value, int) or isinstance(self.value, bool) or self.value < minimum:
            raise self.error(f"an integer >= {minimum}")
        return int(self.value)

    def boolean(self) -> bool:
        if not isinstance(self.value, bool):
            raise self.error("true or false")
        return self.value

    def array(self, shape: tuple[int, ...] | None = None) -> np.ndarray:
        try:
            array = np.asarray(self.value, dtype=float)
        except (TypeError, ValueError):
            raise self.error("numbers" if shape is None else f"numbers of shape {shape}") from None
        if isinstance(self.value, (str, bool)) or array.dtype == object:
            raise self.error("numbers")
        if shape is not None and array.shape != shape:
            raise self.error(f"numbers of shape {shape}", f"shape {array.shape}")
        if not np.isfinite(array).all():
            raise self.error("finite numbers", "NaN or infinity")
        return array


# ----------------------------------------------------------------------- learned models
class LearnedModel:
    """A TP-GMM of a stack file, reproduced once per tick for every task that uses it.

    The file's metadata may name output blocks, ``{"outputs": {"left_hand": [1, 2, 3]},
    "inputs": [0]}`` (global dimensions of the model's data); without ``inputs`` the input
    is dimension 0 (time, s, since the loop started). Task parameters default to identity
    frames (``A = I, b = 0``: the model's local coordinates are the world's); the loop's
    update callback sets the current ones with :meth:`set_frames` (the measured hand poses
    for the bimanual model, an object's pose, ...).

    Args:
        path: the model file (``.npz`` of kind ``tpgmm``).
        model: the loaded model.
        inputs: input dimensions.
        outputs: named output blocks (global dimensions).

    Attributes:
        time_input: whether the loop sets the input to its time each tick (default: a
            single input dimension; the update callback may still override it).
        mean: (D,) mean of the last evaluation over all global dimensions (inputs NaN).
        covariance: (D, D) likewise.
    """

    def __init__(self, path: Path, model: TPGMM, inputs: Sequence[int], outputs: Mapping[str, Sequence[int]]):
        self.path = path
        self.model = model
        self.inputs = np.asarray(inputs, dtype=int)
        self.outputs = {name: np.asarray(dims, dtype=int) for name, dims in outputs.items()}
        self.regressor = OnlineTPGMR(model, in_dims=self.inputs)
        self.dim = self.regressor.dim
        p = model.n_frames
        self.A_pinv = np.repeat(np.eye(self.dim)[None], p, axis=0)
        self.b = np.zeros((p, self.dim))
        self.input = np.zeros(self.inputs.size)
        self.time_input = self.inputs.size == 1
        self.mean = np.full(self.dim, np.nan)
        self.covariance = np.full((self.dim, self.dim), np.nan)
        self._out = self.regressor.out_idx
        self._position = np.full(self.dim, -1, dtype=int)  # global dim -> row of the GMR output
        self._position[self._out] = np.arange(self._out.size)

    @property
    def n_frames(self) -> int:
        return self.model.n_frames

    def set_frames(self, frames: Sequence[TaskParameters] | None = None, A_pinv: object | None = None,
                   b: object | None = None) -> None:
        """Current task parameters: a list of :class:`TaskParameters` (one per frame), or
        their arrays ``A_pinv (P, d, D)`` and ``b (P, D)`` (cheaper in a tick)."""
        if frames is not None:
            A_pinv = np.stack([f.A_pinv for f in frames])
            b = np.stack([f.b for f in frames])
        if A_pinv is not None:
            self.A_pinv = np.asarray(A_pinv, dtype=float)
        if b is not None:
            self.b = np.asarray(b, dtype=float)

    def set_input(self, value: object) -> None:
        """The regression input ``(|I|,)`` (overrides the loop's time for this tick)."""
        self.input = np.asarray(value, dtype=float).reshape(-1)

    def evaluate(self) -> None:
        """Product of the frames and GMR at the current input; fills ``mean``/``covariance``.

        Raises what :meth:`OnlineTPGMR.step` raises (non-finite or mis-shaped frames); the
        loop turns that, and a non-finite output, into a hold with a reason.
        """
        mean, covariance = self.regressor.step(self.A_pinv, self.b, self.input)
        out = self._out
        self.mean[out] = mean
        self.covariance[np.ix_(out, out)] = covariance

    def output(self, dims: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Mean (k,) and covariance (k, k) of some output dimensions at the last evaluation."""
        return self.mean[dims], self.covariance[np.ix_(dims, dims)]


@dataclass
class LearnedWeight:
    """One task fed by a model output each tick: target <- mean, weight <- scale Sigma^-1.

    Attributes:
        task: the task (a hierarchy task takes the mean as its offset and the inverse
            covariance as its precision Gamma).
        model: the :class:`LearnedModel`.
        output: the output's name (or its dimensions, written out).
        dims: (k,) global dimensions of the output.
        scale: importance factor (> 0) multiplying the learned precision.
        key: where the weight was given in the file.
    """

    task: tk.Task
    model: LearnedModel
    output: str
    dims: np.ndarray
    scale: float
    key: str = ""

    def apply(self) -> None:
        """Push the model's last output into the task (raises on a non-PD covariance)."""
        mean, covariance = self.model.output(self.dims)
        if isinstance(self.task, tk.OrientationTask):
            # a quaternion output (4,): its covariance mapped to rotation vectors in the
            # axes of the (normalised) mean, the target axes of the orientation task
            quaternion = mean / np.linalg.norm(mean)
            self.task.set_gaussian(quaternion, quaternion_covariance_to_tangent(mean, covariance), self.scale)
        elif isinstance(self.task, tk.HierarchyTask):
            self.task.set_offset(mean)
            self.task.set_weight_from_covariance(covariance, self.scale)
        else:
            self.task.set_gaussian(mean, covariance, self.scale)


# ------------------------------------------------------------------------ the stack
@dataclass
class TaskStack:
    """A controller described by a stack file (or built from Python), ready for the loop.

    Attributes:
        robot: the loaded robot.
        dt: control tick, s.
        solver: QP solver name.
        damping: lambda, Tikhonov damping of the joint velocity (added to the Hessian).
        tasks: every named task, by name (objectives, hierarchy components and hard tasks).
        levels: objectives by priority level, highest first (one level: a soft stack).
        constraints: hard equality constraints (e.g. feet).
        limits: box and inequality limits.
        learned: tasks fed by learned models each tick.
        models: the learned models, by file.
        current_targets: names of the tasks whose target is taken from the configuration
            when the loop starts (``target: current``, the default).
        controller: the core's controller built from the above.
        path: the file it came from (None when built from Python).
    """

    robot: Robot
    dt: float
    solver: str
    damping: float
    tasks: dict[str, tk.Task]
    levels: list[list[tk.Task]]
    constraints: list[lim.EqualityConstraint] = field(default_factory=list)
    limits: list[lim.Limit] = field(default_factory=list)
    learned: list[LearnedWeight] = field(default_factory=list)
    models: dict[Path, LearnedModel] = field(default_factory=dict)
    current_targets: list[str] = field(default_factory=list)
    controller: Controller | None = None
    path: Path | None = None

    def set_current_targets(self) -> None:
        """Targets of the ``current`` tasks from the controller model's configuration (the
        loop calls it once with the measured state; hard tasks then hold where they are)."""
        model = self.controller.model
        for name in self.current_targets:
            self.target_of(name).set_target_from_configuration(model)

    def target_of(self, name: str) -> tk.Task:
        """The task whose ``set_target`` sets task ``name``'s target: the task itself, or the
        task a selection (``rows``) takes its coordinates from."""
        task = self.task(name)
        return task.task if isinstance(task, tk.SelectionTask) else task

    def task(self, name: str) -> tk.Task:
        """A task by name (``InputError`` listing the names otherwise)."""
        if name not in self.tasks:
            raise InputError("task", f"one of {', '.join(self.tasks)}", repr(name))
        return self.tasks[name]


# ------------------------------------------------------------------------- loading
def tasks_dir() -> Path:
    """The repository's folder of task-stack files, ``tasks/``."""
    return Path(__file__).resolve().parents[2] / "tasks"


def available_stacks() -> list[str]:
    """Names of the stack files in :func:`tasks_dir`."""
    return sorted(p.stem for p in tasks_dir().glob("*.yaml"))


def load_stack(source: str | Path | Mapping[str, Any], robot: Robot | None = None,
               build_controller: bool = True) -> TaskStack:
    """Read, validate and build a task-stack file.

    Args:
        source: a YAML file, the name of one in ``tasks/`` (e.g. ``"talos_standing"``), or
            the same content as a mapping (relative model paths are then relative to the
            current directory).
        robot: an already loaded robot to use (its name and base must match the file's).
        build_controller: also build the core's controller (False: tasks and limits only).

    Raises:
        StackFileError: anything malformed, naming the file, the key and the expected form.
    """
    if isinstance(source, Mapping):
        path, folder, content = "<dict>", Path.cwd(), dict(source)
    else:
        path = Path(source)
        if not path.is_file() and path.suffix == "" and (tasks_dir() / f"{path}.yaml").is_file():
            path = tasks_dir() / f"{path}.yaml"
        folder = path.resolve().parent
        if not path.is_file():
            raise StackFileError(path, "(file)", f"an existing task-stack file or one of {', '.join(available_stacks())}",
                                 "no such file")
        try:
            content = yaml.safe_load(path.read_text())
        except yaml.YAMLError as exc:
            raise StackFileError(path, "(file)", "valid YAML", str(exc).replace("\n", " ")) from None
    return _Builder(path, folder, robot).build(_Node(path, "", content), build_controller)


class _Builder:
    """Validates the nodes of one file and builds the stack's objects."""

    def __init__(self, path: object, folder: Path, robot: Robot | None):
        self.path = path
        self.folder = folder
        self.robot = robot
        self.models: dict[Path, LearnedModel] = {}
        self.learned: list[LearnedWeight] = []
        self.current: list[str] = []

    # -- top level -----------------------------------------------------------------------
    def build(self, root: _Node, build_controller: bool) -> TaskStack:
        entries = root.mapping(TOP_KEYS, required=("robot", "tick", "tasks"))
        self.robot = self._robot(entries["robot"], entries.get("base"))
        dt = entries["tick"].number(minimum=0.0, maximum=1.0, strict=True)
        solver = self._solver(entries["solver"]) if "solver" in entries else "daqp"
        damping = entries["damping"].number(minimum=0.0) if "damping" in entries else 1e-12
        backend = entries["kinematics"].string(("pinocchio", "mujoco")) if "kinematics" in entries else "pinocchio"

        task_nodes = entries["tasks"].items(minimum=1)
        specs = [self._task_header(node) for node in task_nodes]
        names = [name for name, _, _ in specs]
        for i, (name, _, node) in enumerate(specs):
            if names.index(name) != i:
                raise node.child("name", name).error("a task name not used before", repr(name))
        # Hierarchy tasks refer to other tasks: build those first.
        tasks: dict[str, tk.Task] = {}
        hard: list[str] = []
        components: set[str] = set()
        for name, kind, node in specs:
            if kind != "hierarchy":
                tasks[name] = self._task(name, kind, node)
                if node.value.get("hard", False):
                    hard.append(name)
        for name, kind, node in specs:
            if kind == "hierarchy":
                tasks[name], used = self._hierarchy(name, node, tasks, hard)
                components.update(used)
        order = [n for n in names if n not in hard and n not in components]
        if not order:
            raise entries["tasks"].error("at least one task that is an objective (not hard, not only in a hierarchy)")

        levels = self._levels(entries["levels"], order, tasks) if "levels" in entries else [[tasks[n] for n in order]]
        limits = self._limits(entries["limits"]) if "limits" in entries else [lim.ConfigurationLimit()]
        constraints = [lim.EqualityConstraint(tasks[n]) for n in hard]
        stack = TaskStack(self.robot, dt, solver, damping, tasks, levels, constraints, limits, self.learned,
                          self.models, self.current, path=None if self.path == "<dict>" else Path(self.path))
        if build_controller:
            stack.controller = self._controller(stack, backend, root)
        return stack

    def _robot(self, node: _Node, base_node: _Node | None) -> Robot:
        name = node.string()
        base = base_node.string(("fixed", "floating")) if base_node is not None else None
        if self.robot is not None:
            if self.robot.name != name or (base is not None and self.robot.base_mode != base):
                raise node.error(f"the given robot ({self.robot.name}, {self.robot.base_mode} base)",
                                 f"{name!r}" + (f", {base} base" if base else ""))
            return self.robot
        if name not in available_robots():
            raise node.error(f"one of {', '.join(available_robots())}")
        try:
            return load_robot(name, base=base)
        except UnknownRobotError:
            raise node.error(f"one of {', '.join(available_robots())}") from None
        except InputError as exc:  # e.g. a base mode the robot does not allow
            raise (base_node or node).error(exc.expected, exc.got) from None

    def _solver(self, node: _Node) -> str:
        return node.string(available_solvers())

    # -- tasks ---------------------------------------------------------------------------
    def _task_header(self, node: _Node) -> tuple[str, str, _Node]:
        if not isinstance(node.value, Mapping):
            raise node.error("a task mapping with at least name and type")
        if "type" not in node.value:
            raise node.child("type", None).error(f"a task type (one of {', '.join(TASK_TYPES)})", "nothing")
        kind = node.child("type", node.value["type"]).string(TASK_TYPES)
        node.mapping(COMMON_TASK_KEYS + TYPE_KEYS[kind], required=("name", "type"))
        name = node.child("name", node.value["name"]).string()
        return name, kind, node

    def _frame(self, node: _Node) -> str:
        name = node.string()
        try:
            return self.robot.check_frame(name)
        except UnknownFrameError as exc:
            raise node.error(f"a frame or link of {self.robot.name}: {exc.expected}") from None

    def _task(self, name: str, kind: str, node: _Node) -> tk.Task:
        entries = node.mapping(COMMON_TASK_KEYS + TYPE_KEYS[kind], required=("name", "type"))
        hard = entries["hard"].boolean() if "hard" in entries else False
        gain = self._gain(entries.get("gain"))
        lm = entries["lm_damping"].number(minimum=0.0) if "lm_damping" in entries else 0.0
        extra: dict[str, Any] = {}
        if kind in ("frame_pose", "orientation", "relative_pose") and "weight_axes" in entries:
            axes = ("target", "world") if kind != "relative_pose" else ("target", "root")
            extra["weight_axes"] = entries["weight_axes"].string(axes)
        if kind in ("frame_pose", "position", "orientation", "relative_pose"):
            if "frame" not in entries:
                raise node.child("frame", None).error(f"a frame of {self.robot.name} (required by {kind})", "nothing")
            frame = self._frame(entries["frame"])
        if kind == "frame_pose":
            task: tk.Task = tk.FramePoseTask(frame, gain=gain, lm_damping=lm, name=name, **extra)
        elif kind == "position":
            task = tk.PositionTask(frame, gain=gain, lm_damping=lm, name=name)
        elif kind == "orientation":
            task = tk.OrientationTask(frame, gain=gain, lm_damping=lm, name=name, **extra)
        elif kind == "relative_pose":
            if "root" not in entries:
                raise node.child("root", None).error(f"a frame of {self.robot.name} (required by relative_pose)",
                                                     "nothing")
            root = self._frame(entries["root"])
            if root == frame:
                raise entries["root"].error(f"a frame other than frame ({frame!r})")
            task = tk.RelativePoseTask(frame, root, gain=gain, lm_damping=lm, name=name, **extra)
        elif kind == "posture":
            joints = self._joints(entries["joints"]) if "joints" in entries else list(self.robot.joint_names)
            task = tk.PostureTask(joints, gain=gain, lm_damping=lm, name=name)
        elif kind == "com":
            task = tk.ComTask(gain=gain, lm_damping=lm, name=name)
        else:  # linear
            if "dim" not in entries:
                raise node.child("dim", None).error("the task dimension m (an integer >= 1)", "nothing")
            dim = entries["dim"].integer(minimum=1)
            nv = self.robot.joint_map.nv
            matrix = entries["matrix"].array((dim, nv)) if "matrix" in entries else None
            task = tk.LinearTask(dim, matrix, gain=gain, lm_damping=lm, name=name)
            if "velocity" in entries:
                task.set(velocity=entries["velocity"].array((dim,)))
        self._target(task, kind, entries.get("target"))
        if "rows" in entries:  # some coordinates only (e.g. the height of a position task)
            task = self._selection(task, entries["rows"], lm)
        if hard:
            if "weight" in entries:
                raise entries["weight"].error("no weight on a hard task (it is an equality constraint)")
        elif "weight" in entries:
            if "rows" in entries and isinstance(entries["weight"].value, Mapping):
                raise entries["weight"].error("a constant weight on a task with rows", "a learned weight")
            self._weight(task, kind, entries["weight"])
        return task

    def _selection(self, task: tk.Task, node: _Node, lm: float) -> tk.SelectionTask:
        rows = [item.integer() for item in node.items(minimum=1)]
        if len(set(rows)) != len(rows) or max(rows) >= task.dim:
            raise node.error(f"distinct coordinates of the task, each in [0, {task.dim})", str(rows))
        return tk.SelectionTask(task, rows, lm_damping=lm, name=task.name)

    def _gain(self, node: _Node | None) -> float | None:
        if node is None or node.value == "deadbeat":
            return None
        return node.number(minimum=0.0)

    def _joints(self, node: _Node) -> list[str]:
        """Joint names from names and group names (or the word ``all``)."""
        robot = self.robot
        if node.value == "all":
            return list(robot.joint_names)
        groups = robot.definition.joint_groups
        out: list[str] = []
        for item in node.items(minimum=1):
            value = item.string()
            if value in groups:
                out += [j for j in groups[value] if j not in out]
            elif value in robot.joint_names:
                if value in out:
                    raise item.error("a joint not listed before")
                out.append(value)
            else:
                raise item.error(f"a joint or joint group of {robot.name} (groups: {', '.join(groups)}; "
                                 f"joints: {', '.join(robot.joint_names)})")
        return out

    def _weight(self, task: tk.Task, kind: str, node: _Node) -> None:
        if isinstance(node.value, Mapping):
            self._learned(task, kind, node)
            return
        value = node.array()
        m = task.dim
        try:
            task.set_weight(weight_matrix(value, m, node.key))
        except InputError as exc:
            raise node.error(f"a non-negative scalar, a non-negative ({m},) vector or a symmetric positive "
                             f"semi-definite ({m}, {m}) matrix (the task's dimension is {m})",
                             exc.got if exc.expected.startswith("a scalar") else f"{exc.got} (not {exc.expected})"
                             ) from None

    def _target(self, task: tk.Task, kind: str, node: _Node | None) -> None:
        """Constant targets; ``current`` (the default) is set when the loop starts."""
        if node is None or node.value == "current":
            if kind not in ("linear", "hierarchy"):
                self.current.append(task.name)
            return
        try:
            if kind == "position" or kind == "com":
                task.set_target(node.array((3,)))
            elif kind == "orientation":
                task.set_target(node.array((4,)))
            elif kind == "posture":
                task.set_target(node.array((task.dim,)))
            elif kind in ("frame_pose", "relative_pose"):
                parts = node.mapping(("position", "orientation"), required=("position", "orientation"))
                task.set_target(parts["position"].array((3,)), parts["orientation"].array((4,)))
            else:
                raise node.error(f"no target for a {kind} task (use velocity for a linear task)")
        except StackFileError:
            raise
        except InputError as exc:
            raise node.error(exc.expected, exc.got) from None

    # -- learned weights -----------------------------------------------------------------
    def _learned(self, task: tk.Task, kind: str, node: _Node) -> None:
        entries = node.mapping(LEARNED_KEYS, required=("model", "output"))
        if kind not in LEARNED_TYPES:
            raise node.error(f"a constant weight: learned weights are for {', '.join(LEARNED_TYPES)} tasks",
                             "a learned weight")
        model = self._model(entries["model"])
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
            raise out_node.error(f"distinct output dimensions of the model (not its inputs {model.inputs.tolist()}): "
                                 f"a subset of {sorted(free)}", str(dims.tolist()))
        size = 4 if kind == "orientation" else task.dim  # orientation: a quaternion [w, x, y, z]
        if len(dims) != size:
            raise out_node.error(f"an output of dimension {size}" + (" (a quaternion)" if kind == "orientation" else
                                                                     " (the task's)"),
                                 f"{label} of dimension {len(dims)} in {model.path.name}")
        scale = entries["scale"].number(minimum=0.0, strict=True) if "scale" in entries else 1.0
        self.learned.append(LearnedWeight(task, model, label, dims, scale, node.key))

    def _model(self, node: _Node) -> LearnedModel:
        path = Path(node.string())
        if not path.is_absolute():
            path = (self.folder / path).resolve()
        if path in self.models:
            return self.models[path]
        try:
            model = _load_tpgmm(path, "tpgmm")
            _, header = read_archive(path, "tpgmm")
        except FileFormatError as exc:
            raise node.error("an existing tpgmm-wbc TP-GMM file (storage.save_model)", exc.problem) from None
        metadata = header.get("metadata", {}) or {}
        inputs = metadata.get("inputs", [0])
        outputs = metadata.get("outputs", {})
        try:
            learned = LearnedModel(path, model, inputs, outputs if isinstance(outputs, Mapping) else {})
        except (InputError, TypeError, ValueError) as exc:
            raise node.error("a TP-GMM whose frames share one local dimension and whose metadata 'inputs' are "
                             "dimensions of it", str(exc)) from None
        self.models[path] = learned
        return learned

    # -- hierarchies and levels ----------------------------------------------------------
    def _hierarchy(self, name: str, node: _Node, tasks: dict[str, tk.Task], hard: list[str]
                   ) -> tuple[tk.Task, list[str]]:
        entries = node.mapping(COMMON_TASK_KEYS + TYPE_KEYS["hierarchy"], required=("name", "type", "order"))
        for key in ("hard", "target", "gain", "lm_damping"):
            if key in entries:
                raise entries[key].error("no such key on a hierarchy task (its tasks carry gains and targets)")
        order = []
        for item in entries["order"].items(minimum=1):
            member = item.string()
            if member not in tasks:
                raise item.error(f"the name of a non-hierarchy task of this file ({', '.join(tasks)})")
            if member in hard or member in order:
                raise item.error("a soft task listed once in this order")
            order.append(member)
        form = entries["form"].string(("thesis", "joint")) if "form" in entries else "joint"
        compensated = entries["compensated"].boolean() if "compensated" in entries else False
        damping = entries["pinv_damping"].number(minimum=0.0) if "pinv_damping" in entries else 0.0
        task = tk.HierarchyTask([tasks[m] for m in order], form=form, compensated=compensated, damping=damping,
                                name=name)
        if "weight" in entries:
            self._weight(task, "hierarchy", entries["weight"])
        return task, order

    def _levels(self, node: _Node, order: list[str], tasks: dict[str, tk.Task]) -> list[list[tk.Task]]:
        levels, seen = [], []
        for level in node.items(minimum=1):
            members = []
            for item in level.items(minimum=1):
                member = item.string()
                if member not in order:
                    raise item.error(f"the name of an objective task (one of {', '.join(order)})")
                if member in seen:
                    raise item.error("a task in one level only")
                seen.append(member)
                members.append(tasks[member])
            levels.append(members)
        missing = [n for n in order if n not in seen]
        if missing:
            raise node.error("every objective task in one level", f"{', '.join(missing)} in none")
        return levels

    # -- limits --------------------------------------------------------------------------
    def _limits(self, node: _Node) -> list[lim.Limit]:
        entries = node.mapping(tuple(LIMIT_KEYS))
        out: list[lim.Limit] = []
        for kind, item in entries.items():
            options = item.mapping(LIMIT_KEYS[kind], required=("pairs",) if kind == "collision" else ())
            try:
                out.append(self._limit(kind, options))
            except StackFileError:
                raise
            except InputError as exc:
                raise item.error(exc.expected, exc.got) from None
        return out

    def _limit(self, kind: str, o: dict[str, _Node]) -> lim.Limit:
        if kind == "configuration":
            return lim.ConfigurationLimit(
                gain=o["gain"].number(minimum=0.0, maximum=1.0, strict=True) if "gain" in o else 0.95,
                margin=o["margin"].number(minimum=0.0) if "margin" in o else 0.0,
                joints=self._joints(o["joints"]) if "joints" in o else None)
        if kind == "velocity":
            velocities: Any = None
            if "velocities" in o:
                v = o["velocities"]
                if isinstance(v.value, Mapping):
                    velocities = {}
                    for joint, value in v.value.items():
                        child = v.child(str(joint), value)
                        if joint not in self.robot.joint_names:
                            raise child.error(f"a joint of {self.robot.name}", repr(joint))
                        velocities[joint] = child.number(minimum=0.0, strict=True)
                else:
                    velocities = v.number(minimum=0.0, strict=True)
            scale = o["scale"].number(minimum=0.0, maximum=1.0, strict=True) if "scale" in o else 1.0
            return lim.VelocityLimit(velocities, scale)
        pairs = []
        for pair in o["pairs"].items(minimum=1):
            sides = pair.items(minimum=2)
            if len(sides) != 2:
                raise pair.error("a pair [[bodies...], [bodies...]]")
            groups = []
            for side in sides:
                bodies = side.strings() if isinstance(side.value, list) else [side.string()]
                for body in bodies:
                    if body not in self.robot.link_names:
                        raise side.error(f"links of {self.robot.name}", repr(body))
                groups.append(bodies)
            pairs.append((groups[0], groups[1]))
        return lim.CollisionAvoidanceLimit(
            pairs, gain=o["gain"].number(minimum=0.0, maximum=1.0, strict=True) if "gain" in o else 0.85,
            minimum_distance=o["minimum_distance"].number(minimum=0.0) if "minimum_distance" in o else 0.005,
            detection_distance=o["detection_distance"].number(minimum=0.0) if "detection_distance" in o else 0.05)

    # -- the controller ------------------------------------------------------------------
    def _controller(self, stack: TaskStack, backend: str, root: _Node) -> Controller:
        try:
            return build_controller(stack, backend)
        except (InputError, TpgmmWbcError) as exc:  # what only the core can check (e.g. collision geoms)
            key = "limits" if isinstance(exc, LimitDefinitionError) else "tasks"
            raise StackFileError(self.path, key, "a stack the controller accepts", str(exc)) from None


def build_controller(stack: TaskStack, backend: str = "pinocchio", profile: bool = False) -> Controller:
    """The core's :class:`Controller` for a stack: strict levels when there are several,
    a :class:`HierarchyBlend` when the single level holds candidate hierarchies, else a
    :class:`SoftPriority`; hard tasks become :class:`EqualityConstraint` limits."""
    if len(stack.levels) > 1:
        priority: Priority = StrictPriority(stack.levels)
    else:
        (level,) = stack.levels
        candidates = [t for t in level if isinstance(t, tk.HierarchyTask)]
        others = [t for t in level if not isinstance(t, tk.HierarchyTask)]
        priority = HierarchyBlend(candidates, others) if candidates else SoftPriority(level)
    return Controller(stack.robot, priority, list(stack.limits) + list(stack.constraints), dt=stack.dt,
                      solver=stack.solver, damping=stack.damping, backend=backend, profile=profile)
