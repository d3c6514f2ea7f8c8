"""Task-stack files, the builder: a validated file becomes tasks, limits, levels and a controller.

A stack file names the robot, the control tick, the QP solver, the tasks (type, frames,
gain, constant weight), the limits, and optionally strict priority levels and candidate
hierarchies for the soft weighting of hierarchies (6.6). :class:`StackBuilder` validates it
completely before anything runs and builds the controller core's Python objects
(:mod:`tpgmm_wbc.control.tasks`, :mod:`tpgmm_wbc.control.limits`,
:class:`tpgmm_wbc.control.Controller`); the same stack can be built from Python with those
classes directly.

What is learned stays out of this room: a weight given as a mapping (``{model: ...,
output: ...}``) and the top-level ``skills`` list are handed to the builder's
:class:`StackExtensions` (the runtime's :func:`tpgmm_wbc.runtime.load_stack` gives the
skills' one, :mod:`tpgmm_wbc.skills.stack_entries`); without one, such entries are refused.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from ...errors import InputError, TpgmmWbcError
from ...resources import robots_dir, tasks_dir
from ...robots import Robot, UnknownFrameError, UnknownRobotError, available_robots, load_robot
from .. import limits as lim
from .. import tasks as tk
from ..controller import Controller
from ..errors import LimitDefinitionError
from ..priorities import HierarchyBlend, Priority, SoftPriority, StrictPriority
from ..solvers import available_solvers
from ..tasks.hierarchy import FORMS as HIERARCHY_FORMS
from .schema import (
    COMMON_TASK_KEYS,
    LIMIT_KEYS,
    MAX_FILE_BYTES,
    TASK_TYPES,
    TOP_KEYS,
    TYPE_KEYS,
    Node,
    StackFileError,
    check_size,
    load_yaml,
)


class StackExtensions(Protocol):
    """What a stack file may hold beyond the QP: learned weights and skills.

        The builder calls ``learned_weight`` for each weight given as a mapping (after the task
        is built) and ``skills`` once for the top-level ``skills`` list (after all tasks are
        built; ``node`` is None when the file has no such list, and the result is every skill of
    the file, those behind learned weights included); each raises :class:`StackFileError`
    for a bad node.
    """

    def learned_weight(self, builder: StackBuilder, task: tk.Task, kind: str, node: Node) -> None: ...

    def skills(self, builder: StackBuilder, node: Node | None, tasks: Mapping[str, tk.Task]) -> list[Any]: ...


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
        skills: what the control loop evaluates each tick to feed tasks (skills from
            :mod:`tpgmm_wbc.skills`; the controller itself never reads them).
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
    skills: list[Any] = field(default_factory=list)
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
def available_stacks() -> list[str]:
    """Names of the stack files in :func:`tpgmm_wbc.resources.tasks_dir`."""
    return sorted(p.stem for p in tasks_dir().glob("*.yaml"))


def read_stack(source: str | Path | Mapping[str, Any]) -> tuple[object, Path, Any]:
    """``(path, folder, content)`` of a stack: a YAML file, the name of a shipped one
    (e.g. ``"talos_standing"``), or the content as a mapping (path ``"<dict>"``, folder the
    current directory)."""
    if isinstance(source, Mapping):
        check_size(source, "<dict>")
        return "<dict>", Path.cwd(), dict(source)
    path = Path(source)
    if not path.is_file() and path.suffix == "" and (tasks_dir() / f"{path}.yaml").is_file():
        path = tasks_dir() / f"{path}.yaml"
    if not path.is_file():
        raise StackFileError(
            path, "(file)", f"an existing task-stack file or one of {', '.join(available_stacks())}", "no such file"
        )
    size = path.stat().st_size
    if size > MAX_FILE_BYTES:
        raise StackFileError(path, "(file)", f"a stack file of at most {MAX_FILE_BYTES} bytes", f"{size} bytes")
    try:
        text = path.read_text()
    except UnicodeDecodeError as exc:
        raise StackFileError(path, "(file)", "a UTF-8 text file", str(exc)) from None
    return path, path.resolve().parent, load_yaml(text, path)


def build_stack(
    source: str | Path | Mapping[str, Any],
    robot: Robot | None = None,
    build_controller: bool = True,
    extensions: StackExtensions | None = None,
) -> TaskStack:
    """Read, validate and build a task-stack file (the QP part; see the module docstring).

    Args:
        source: see :func:`read_stack`.
        robot: an already loaded robot to use (its name and base must match the file's).
        build_controller: also build the core's controller (False: tasks and limits only).
        extensions: what reads learned weights and skills (None: such entries are refused).

    Raises:
        StackFileError: anything malformed, naming the file, the key and the expected form.
    """
    path, folder, content = read_stack(source)
    return StackBuilder(path, folder, robot, extensions).build(Node(path, "", content), build_controller)


def _robot_choices() -> str:
    """The robots a file may name, in words (and where they are looked for, when there are none)."""
    names = available_robots()
    if names:
        return f"one of {', '.join(names)}"
    return f"a robot defined in {robots_dir()} (it holds no robot definitions)"


class StackBuilder:
    """Validates the nodes of one file and builds the stack's objects.

    Attributes:
        path: the file (``"<dict>"`` for a mapping); folder: where relative paths in it start.
        robot: the stack's robot (set by :meth:`build` when not given).
    """

    def __init__(self, path: object, folder: Path, robot: Robot | None, extensions: StackExtensions | None = None):
        self.path = path
        self.folder = folder
        self.robot = robot
        self.extensions = extensions
        self.current: list[str] = []

    # -- top level -----------------------------------------------------------------------
    def build(self, root: Node, build_controller: bool) -> TaskStack:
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
        saturating: list[str] = []  # hierarchies whose candidates saturate at the joint limits
        for name, kind, node in specs:
            if kind != "hierarchy":
                tasks[name] = self._task(name, kind, node)
                if node.value.get("hard", False):
                    hard.append(name)
        for name, kind, node in specs:
            if kind == "hierarchy":
                tasks[name], used, saturates = self._hierarchy(name, node, tasks, hard)
                components.update(used)
                if saturates:
                    saturating.append(name)
        order = [n for n in names if n not in hard and n not in components]
        if not order:
            raise entries["tasks"].error("at least one task that is an objective (not hard, not only in a hierarchy)")

        levels = self._levels(entries["levels"], order, tasks) if "levels" in entries else [[tasks[n] for n in order]]
        limits = self._limits(entries["limits"]) if "limits" in entries else [lim.ConfigurationLimit()]
        # saturating candidates respect the joints' position limits (a velocity limit does not
        # block a joint: the QP slows the tasks instead)
        for name in saturating:
            tasks[name].set_saturation([limit for limit in limits if isinstance(limit, lim.ConfigurationLimit)])
        constraints = [lim.EqualityConstraint(tasks[n]) for n in hard]
        skills = self._skills(entries.get("skills"), tasks)
        stack = TaskStack(
            self.robot,
            dt,
            solver,
            damping,
            tasks,
            levels,
            constraints,
            limits,
            skills,
            self.current,
            path=None if self.path == "<dict>" else Path(self.path),
        )
        if build_controller:
            stack.controller = self._controller(stack, backend, root)
        return stack

    def _robot(self, node: Node, base_node: Node | None) -> Robot:
        name = node.string()
        base = base_node.string(("fixed", "floating")) if base_node is not None else None
        if self.robot is not None:
            if self.robot.name != name or (base is not None and self.robot.base_mode != base):
                raise node.error(
                    f"the given robot ({self.robot.name}, {self.robot.base_mode} base)",
                    f"{name!r}" + (f", {base} base" if base else ""),
                )
            return self.robot
        if name not in available_robots():
            raise node.error(_robot_choices())
        try:
            return load_robot(name, base=base)
        except UnknownRobotError:
            raise node.error(_robot_choices()) from None
        except InputError as exc:  # e.g. a base mode the robot does not allow
            raise (base_node or node).error(exc.expected, exc.got) from None

    def _solver(self, node: Node) -> str:
        return node.string(available_solvers())

    # -- tasks ---------------------------------------------------------------------------
    def _task_header(self, node: Node) -> tuple[str, str, Node]:
        if not isinstance(node.value, Mapping):
            raise node.error("a task mapping with at least name and type")
        if "type" not in node.value:
            raise node.child("type", None).error(f"a task type (one of {', '.join(TASK_TYPES)})", "nothing")
        kind = node.child("type", node.value["type"]).string(TASK_TYPES)
        node.mapping(COMMON_TASK_KEYS + TYPE_KEYS[kind], required=("name", "type"))
        name = node.child("name", node.value["name"]).string()
        return name, kind, node

    def _frame(self, node: Node) -> str:
        name = node.string()
        try:
            return self.robot.check_frame(name)
        except UnknownFrameError as exc:
            raise node.error(f"a frame or link of {self.robot.name}: {exc.expected}") from None

    def _task(self, name: str, kind: str, node: Node) -> tk.Task:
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
                raise node.child("root", None).error(
                    f"a frame of {self.robot.name} (required by relative_pose)", "nothing"
                )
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

    def _selection(self, task: tk.Task, node: Node, lm: float) -> tk.SelectionTask:
        rows = [item.integer() for item in node.items(minimum=1)]
        if len(set(rows)) != len(rows) or max(rows) >= task.dim:
            raise node.error(f"distinct coordinates of the task, each in [0, {task.dim})", str(rows))
        return tk.SelectionTask(task, rows, lm_damping=lm, name=task.name)

    def _gain(self, node: Node | None) -> float | None:
        if node is None or node.value == "deadbeat":
            return None
        return node.number(minimum=0.0)

    def _joints(self, node: Node) -> list[str]:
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
                raise item.error(
                    f"a joint or joint group of {robot.name} (groups: {', '.join(groups)}; "
                    f"joints: {', '.join(robot.joint_names)})"
                )
        return out

    def _weight(self, task: tk.Task, kind: str, node: Node) -> None:
        if isinstance(node.value, Mapping):
            if self.extensions is None:
                raise node.error(
                    "a constant weight (learned weights are read by tpgmm_wbc.load_stack)", "a learned weight"
                )
            self.extensions.learned_weight(self, task, kind, node)
            return
        value = node.array()
        m = task.dim
        try:
            task.set_weight(value)  # validated there; the error is located here
        except InputError as exc:
            if exc.expected.startswith("a scalar"):  # the shape
                raise node.error(
                    f"a non-negative scalar, a non-negative ({m},) vector or a symmetric positive "
                    f"semi-definite ({m}, {m}) matrix (the task's dimension is {m})",
                    exc.got,
                ) from None
            raise node.error(exc.expected, exc.got) from None  # sign, symmetry, bounds (named)

    def _target(self, task: tk.Task, kind: str, node: Node | None) -> None:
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

    # -- hierarchies and levels ----------------------------------------------------------
    def _hierarchy(
        self, name: str, node: Node, tasks: dict[str, tk.Task], hard: list[str]
    ) -> tuple[tk.Task, list[str], bool]:
        """A hierarchy task, the names of its ordered tasks and whether it saturates."""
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
        form = entries["form"].string(HIERARCHY_FORMS) if "form" in entries else "joint"
        compensated = entries["compensated"].boolean() if "compensated" in entries else False
        damping = entries["pinv_damping"].number(minimum=0.0) if "pinv_damping" in entries else 0.0
        saturates = entries["saturation"].boolean() if "saturation" in entries else False  # set once limits exist
        task = tk.HierarchyTask(
            [tasks[m] for m in order],
            form=form,
            compensated=compensated,
            damping=damping,
            constraints=[tasks[h] for h in hard],  # the candidates respect the stack's hard tasks
            joints=self._joints(entries["joints"]) if "joints" in entries else None,
            name=name,
        )
        if "weight" in entries:
            self._weight(task, "hierarchy", entries["weight"])
        return task, order, saturates

    def _levels(self, node: Node, order: list[str], tasks: dict[str, tk.Task]) -> list[list[tk.Task]]:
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

    # -- skills --------------------------------------------------------------------------
    def _skills(self, node: Node | None, tasks: Mapping[str, tk.Task]) -> list[Any]:
        if self.extensions is None:
            if node is not None:
                raise node.error("no skills here (skills are read by tpgmm_wbc.load_stack)", "a skills list")
            return []
        return self.extensions.skills(self, node, tasks)

    # -- limits --------------------------------------------------------------------------
    def _limits(self, node: Node) -> list[lim.Limit]:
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

    def _limit(self, kind: str, o: dict[str, Node]) -> lim.Limit:
        if kind == "configuration":
            return lim.ConfigurationLimit(
                gain=o["gain"].number(minimum=0.0, maximum=1.0, strict=True) if "gain" in o else 0.95,
                margin=o["margin"].number(minimum=0.0) if "margin" in o else 0.0,
                joints=self._joints(o["joints"]) if "joints" in o else None,
            )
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
            pairs,
            gain=o["gain"].number(minimum=0.0, maximum=1.0, strict=True) if "gain" in o else 0.85,
            minimum_distance=o["minimum_distance"].number(minimum=0.0) if "minimum_distance" in o else 0.005,
            detection_distance=o["detection_distance"].number(minimum=0.0) if "detection_distance" in o else 0.05,
        )

    # -- the controller ------------------------------------------------------------------
    def _controller(self, stack: TaskStack, backend: str, root: Node) -> Controller:
        try:
            return build_controller(stack, backend)
        except (InputError, TpgmmWbcError) as exc:  # what only the core can check (e.g. collision geoms)
            key = "limits" if isinstance(exc, LimitDefinitionError) else "tasks"
            raise StackFileError(self.path, key, "a stack the controller accepts", str(exc)) from None


def build_controller(stack: TaskStack, backend: str = "pinocchio") -> Controller:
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
    return Controller(
        stack.robot,
        priority,
        list(stack.limits) + list(stack.constraints),
        dt=stack.dt,
        solver=stack.solver,
        damping=stack.damping,
        backend=backend,
    )
