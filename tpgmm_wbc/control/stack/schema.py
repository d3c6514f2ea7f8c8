"""Task-stack files, the format: key names and located validation of YAML values.

Every problem in a file raises :class:`StackFileError` naming the file, the key (a path such
as ``tasks[2].weight``) and the expected form, e.g.::

    tasks/bad.yaml: tasks[2].weight: expected a positive semi-definite (3, 3) matrix, got eigenvalue -1

:class:`Node` is a value of the file with its key path; its readers (``mapping``,
``number``, ``array``, ...) validate and raise such errors. The builder
(:mod:`tpgmm_wbc.control.stack.builder`) and the skills' entries
(:mod:`tpgmm_wbc.skills.stack_entries`) read files with it.

Files are read by :func:`load_yaml`: safe YAML where a key given twice in one mapping is an
error (key ``line N``) and a file of more than :data:`MAX_ELEMENTS` values (aliases counted
as what they stand for, on the parsed nodes before anything is built) is refused. The format, key by key, is in
``docs/task_stacks.md``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import yaml

from ...errors import InputError

TOP_KEYS = (
    "robot",
    "base",
    "tick",
    "solver",
    "damping",
    "kinematics",
    "tasks",
    "limits",
    "levels",
    "description",
    "skills",
)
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
    "hierarchy": ("order", "form", "compensated", "pinv_damping", "joints", "saturation"),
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


# ------------------------------------------------------------------ reading YAML
#: Largest number of values in a stack (scalars, list items, mapping keys and values, each
#: alias counted as the values it stands for). The largest array a stack holds is a linear
#: task's (dim, nv) matrix or a full weight (a few thousand values for a humanoid); 100 000
#: (a 300 x 300 matrix) is far above that and builds in milliseconds. Counted on the parsed
#: node graph, each distinct node once, before any value is built: an alias bomb (9 nested
#: anchors of 9 aliases: 9^9 values from a few hundred bytes) is refused at once.
MAX_ELEMENTS = 100_000
#: Largest stack file read, bytes.
MAX_FILE_BYTES = 4 * 1024 * 1024


def count_elements(
    root: object, children: Callable[[object], list | None], limit: int, error: Callable[[str, str], Exception]
) -> int:
    """Values under ``root`` with shared sub-trees expanded, without expanding them.

    ``children(x)`` lists the direct children of a container (None for a leaf). Each
    distinct container is visited once (memoised on identity), so the cost is that of the
    distinct nodes; ``error(expected, got)`` is raised for a count above ``limit`` or a
    cycle (a recursive alias).
    """
    sizes: dict[int, int] = {}
    open_nodes: set[int] = set()
    stack: list[tuple[object, list | None]] = [(root, None)]
    while stack:
        node, kids = stack.pop()
        key = id(node)
        if kids is None:  # first visit
            if key in sizes:
                continue
            kids = children(node)
            if kids is None:
                sizes[key] = 1
                continue
            open_nodes.add(key)
            stack.append((node, kids))
            for kid in kids:
                if id(kid) in open_nodes:
                    raise error("no recursive alias (a node that contains itself)", "a recursive structure")
                if id(kid) not in sizes:
                    stack.append((kid, None))
        else:  # every child sized
            open_nodes.discard(key)
            total = 1 + sum(sizes[id(kid)] for kid in kids)
            if total > limit:
                raise error(
                    f"at most {limit} values (schema.MAX_ELEMENTS; aliases count as what they stand for)",
                    f"{total} values or more",
                )
            sizes[key] = total
    return sizes[id(root)]


def _yaml_children(node: object) -> list | None:
    if isinstance(node, yaml.MappingNode):
        return [part for pair in node.value for part in pair]
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    return None


def _value_children(value: object) -> list | None:
    if isinstance(value, Mapping):
        return [part for pair in value.items() for part in pair]
    if isinstance(value, (list, tuple)):
        return list(value)
    return None


class StackLoader(yaml.SafeLoader):
    """PyYAML's safe loader that refuses a key given twice in one mapping (PyYAML keeps the
    last silently). Merge keys (``<<: *defaults``) may still be overridden."""

    def __init__(self, stream: str, path: object):
        super().__init__(stream)
        self.path = path
        self._checked: set[int] = set()

    def _check_unique(self, node: yaml.MappingNode) -> None:
        # Before PyYAML flattens merge keys into the node (only the file's own keys count).
        if id(node) in self._checked:
            return
        self._checked.add(id(node))
        seen: dict[object, int] = {}
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue
            key = self.construct_object(key_node, deep=True)
            try:
                first = seen.get(key)
            except TypeError:  # an unhashable key: PyYAML reports it
                continue
            line = key_node.start_mark.line + 1
            if first is not None:
                raise StackFileError(
                    self.path, f"line {line}", "each key once in a mapping", f"{key!r} again (first at line {first})"
                )
            seen[key] = line

    def flatten_mapping(self, node: yaml.MappingNode) -> None:
        self._check_unique(node)
        super().flatten_mapping(node)

    def construct_mapping(self, node: yaml.Node, deep: bool = False) -> dict:
        if isinstance(node, yaml.MappingNode):
            self._check_unique(node)
        return super().construct_mapping(node, deep=deep)


def load_yaml(text: str, path: object) -> Any:
    """The content of a stack file: safe YAML, no duplicate keys, at most
    :data:`MAX_ELEMENTS` values (counted before any is built).

    Raises:
        StackFileError: key ``(file)`` (or ``line N`` for a duplicate key).
    """

    def error(expected: str, got: str) -> StackFileError:
        return StackFileError(path, "(file)", expected, got)

    loader = StackLoader(text, path)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        count_elements(node, _yaml_children, MAX_ELEMENTS, error)
        return loader.construct_document(node)
    except yaml.YAMLError as exc:
        raise error("valid YAML", str(exc).replace("\n", " ")) from None
    except RecursionError:
        raise error("valid YAML of a reasonable nesting depth", "nesting too deep to read") from None
    finally:
        loader.dispose()


def check_size(content: object, path: object) -> None:
    """A stack given as Python values: at most :data:`MAX_ELEMENTS` values, no cycle."""
    count_elements(
        content, _value_children, MAX_ELEMENTS, lambda expected, got: StackFileError(path, "(file)", expected, got)
    )


def describe(value: object) -> str:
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
class Node:
    """A value of the file with its key path, for validation with located errors."""

    file: object
    key: str
    value: Any

    def error(self, expected: str, got: str | None = None) -> StackFileError:
        return StackFileError(self.file, self.key, expected, describe(self.value) if got is None else got)

    def child(self, name: str | int, value: Any) -> Node:
        key = f"{self.key}[{name}]" if isinstance(name, int) else (f"{self.key}.{name}" if self.key else name)
        return Node(self.file, key, value)

    def mapping(self, allowed: Iterable[str], required: Iterable[str] = ()) -> dict[str, Node]:
        """The entries of a mapping; unknown keys (typos) and missing required ones raise."""
        if not isinstance(self.value, Mapping):
            raise self.error("a mapping")
        allowed = tuple(allowed)
        for name in self.value:
            if name not in allowed:
                raise self.child(str(name), self.value[name]).error(
                    f"a known key here (one of {', '.join(allowed)})", f"unknown key {name!r}"
                )
        for name in required:
            if name not in self.value:
                raise self.child(name, None).error(f"a value (required key of {self.key or 'the file'})", "nothing")
        return {name: self.child(name, value) for name, value in self.value.items()}

    def items(self, minimum: int = 0) -> list[Node]:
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
