"""Architecture rules: dependencies point down.

Every module of ``tpgmm_wbc`` is parsed (not imported), including the imports inside
functions, and checked for

(a) layering: a module of one *room* (``tpgmm_wbc.<room>...``, or a root module such as
    ``errors``) imports only from the rooms :data:`LAYERS` lists for it;
(b) private names of other ``tpgmm_wbc`` modules: ``from .x import _y``, ``x._y`` (a private
    module ``pkg._m`` may be used inside ``pkg`` only);
(c) import cycles among ``tpgmm_wbc`` modules (imports under ``if TYPE_CHECKING:`` are not
    executed and do not count);
(d) private modules or names of other packages: ``from mink.lie import _lie_ops_c``,
    ``pkg._x``.

The checkers are plain functions of ``{path: source}`` (paths like
``"tpgmm_wbc/control/model.py"``), so the last tests run them on small in-memory packages to
show that each one reports what it should.
"""

from __future__ import annotations

import ast
import importlib.util
from dataclasses import dataclass, field
from functools import cache, lru_cache
from pathlib import Path

PACKAGE = "tpgmm_wbc"
SOURCE_ROOT = Path(__file__).resolve().parents[1]

# Room -> the rooms its modules may import (a room may always import itself). A room is the
# first component after ``tpgmm_wbc``: a sub-package (``control``) or a root module
# (``errors``); ``__init__`` is the package's own ``tpgmm_wbc/__init__.py``.
_BASE = frozenset({"errors", "checks", "compiled"})
LAYERS: dict[str, frozenset[str]] = {
    "errors": frozenset(),
    "checks": frozenset({"errors"}),
    "compiled": frozenset(),  # the kernels' decorator (numba)
    "resources": _BASE,
    "geometry": _BASE,
    "learning": _BASE | {"geometry"},
    "robots": _BASE | {"geometry", "resources"},
    "simulation": _BASE | {"geometry", "robots", "resources"},
    "control": _BASE | {"geometry", "robots", "resources"},
    "skills": _BASE | {"geometry", "learning", "robots", "control", "resources"},
    "runtime": _BASE | {"geometry", "learning", "robots", "control", "skills", "simulation", "resources"},
    "scenarios": _BASE
    | {"geometry", "learning", "robots", "control", "skills", "simulation", "runtime", "resources", "__init__"},
    # Sweeps run the scenarios' sweep modules (scenarios.sweepable) many times.
    "sweeps": _BASE
    | {"geometry", "learning", "robots", "control", "skills", "simulation", "runtime", "scenarios", "resources"},
    # The viewer replays the scenarios' run files (scenarios.run_files) on their robots.
    "viewer": _BASE | {"geometry", "robots", "scenarios", "resources"},
    "cli": _BASE
    | {
        "geometry",
        "learning",
        "robots",
        "control",
        "skills",
        "simulation",
        "runtime",
        "scenarios",
        "sweeps",
        "viewer",
        "resources",
        "__init__",
    },
    "__init__": _BASE | {"geometry", "learning", "robots", "control", "skills", "simulation", "runtime", "resources"},
}


# --------------------------------------------------------------------------- parsing


@dataclass(frozen=True)
class Module:
    name: str  # dotted, e.g. "tpgmm_wbc.control.model"
    path: str  # e.g. "tpgmm_wbc/control/model.py"
    is_package: bool  # an __init__.py
    tree: ast.Module


@dataclass(frozen=True)
class Import:
    """One imported module or name, as written in ``module`` at ``line``."""

    module: str  # the importing module
    line: int
    statement: str  # the source text of the import statement
    base: str  # the absolute module imported from (``from base import name``) or imported
    name: str | None  # the imported name, None for ``import base``
    target: str  # the module this import executes: ``base.name`` if that is a module, else ``base``
    runtime: bool  # False under ``if TYPE_CHECKING:``


@dataclass
class Package:
    modules: dict[str, Module]
    imports: list[Import] = field(default_factory=list)
    # module -> {local name: absolute module it is bound to} (module bindings only)
    bindings: dict[str, dict[str, str]] = field(default_factory=dict)

    def where(self, module: str, line: int) -> str:
        return f"{self.modules[module].path}:{line}"


def read_sources(root: Path = SOURCE_ROOT) -> dict[str, str]:
    """``{"tpgmm_wbc/x/y.py": source}`` of every module of the package."""
    return {
        path.relative_to(root).as_posix(): path.read_text(encoding="utf-8")
        for path in sorted((root / PACKAGE).rglob("*.py"))
        if "__pycache__" not in path.parts
    }


def _module_name(path: str) -> tuple[str, bool]:
    parts = path[: -len(".py")].split("/")
    if parts[-1] == "__init__":
        return ".".join(parts[:-1]), True
    return ".".join(parts), False


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _import_nodes(tree: ast.AST, runtime: bool = True):
    """``(node, runtime)`` for every import statement, at any depth."""
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node, runtime
        elif isinstance(node, ast.If) and _is_type_checking(node.test):
            for child in node.body:
                yield from _import_nodes(ast.Module(body=[child], type_ignores=[]), False)
            for child in node.orelse:
                yield from _import_nodes(ast.Module(body=[child], type_ignores=[]), runtime)
        else:
            yield from _import_nodes(node, runtime)


def _resolve(module: Module, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    parts = module.name.split(".")
    package = parts if module.is_package else parts[:-1]
    base = package[: len(package) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def parse_package(sources: dict[str, str]) -> Package:
    modules = {}
    for path, source in sources.items():
        name, is_package = _module_name(path)
        modules[name] = Module(name, path, is_package, ast.parse(source, filename=path))
    package = Package(modules)
    for module in modules.values():
        bound = package.bindings.setdefault(module.name, {})
        for node, runtime in _import_nodes(module.tree):
            statement = ast.unparse(node)
            if isinstance(node, ast.Import):
                for alias in node.names:
                    package.imports.append(
                        Import(module.name, node.lineno, statement, alias.name, None, alias.name, runtime)
                    )
                    if alias.asname:
                        bound[alias.asname] = alias.name
                    else:
                        top = alias.name.split(".")[0]
                        bound[top] = top
                continue
            base = _resolve(module, node)
            for alias in node.names:
                if alias.name == "*":
                    package.imports.append(Import(module.name, node.lineno, statement, base, None, base, runtime))
                    continue
                full = f"{base}.{alias.name}"
                is_module = full in modules if _internal(base) else _external_module(full)
                package.imports.append(
                    Import(module.name, node.lineno, statement, base, alias.name, full if is_module else base, runtime)
                )
                if is_module:
                    bound[alias.asname or alias.name] = full
    return package


def _internal(name: str) -> bool:
    return name == PACKAGE or name.startswith(PACKAGE + ".")


@cache
def _external_module(name: str) -> bool:
    """Whether ``name`` (dotted, outside the package) is an importable module."""
    try:
        return importlib.util.find_spec(name) is not None
    except (ImportError, ValueError):
        return False


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def room(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


# --------------------------------------------------------------------------- checkers


def layering_violations(package: Package, layers: dict[str, frozenset[str]] = LAYERS) -> list[str]:
    """(a) Imports of a room the importer's room may not use (per ``layers``)."""
    out = []
    for module in package.modules:
        if room(module) not in layers:
            out.append(
                f"{package.modules[module].path}: room {room(module)!r} of {module} is not in the layering "
                f"table; add it to LAYERS with the rooms it may import"
            )
    for imp in package.imports:
        if not _internal(imp.target):
            continue
        mine, theirs = room(imp.module), room(imp.target)
        if mine == theirs or mine not in layers or theirs in layers[mine]:
            continue
        allowed = ", ".join(sorted(layers[mine])) or "nothing"
        out.append(
            f"{package.where(imp.module, imp.line)}: {imp.module} (room {mine}) imports {imp.target} "
            f"(room {theirs}) in `{imp.statement}`; {mine} may import: {allowed}"
        )
    return out


def _attribute_uses(package: Package, module: str):
    """``(line, owner module, attribute, text)`` for ``m.attr`` with ``m`` an imported module."""
    bound = package.bindings.get(module, {})
    seen: set[int] = set()
    for node in ast.walk(package.modules[module].tree):  # breadth-first: outermost attribute first
        if not isinstance(node, ast.Attribute):
            continue
        chain, base = [node.attr], node.value
        while isinstance(base, ast.Attribute):
            chain.append(base.attr)
            base = base.value
        if not isinstance(base, ast.Name) or base.id not in bound or id(base) in seen:
            continue
        seen.add(id(base))
        chain.reverse()
        owner = bound[base.id]
        # Follow the dotted path while it names modules; the first attribute after it is a name.
        for depth, attr in enumerate(chain):
            sub = f"{owner}.{attr}"
            if _private(attr):
                yield node.lineno, owner, attr, ast.unparse(node)
                break
            known = sub in package.modules if _internal(owner) else _external_module(sub)
            if not known or depth == len(chain) - 1:
                break
            owner = sub


def _private_module_outside(name: str, importer: str) -> str | None:
    """The first private component of module ``name`` that ``importer`` may not use, if any."""
    parts = name.split(".")
    for i, part in enumerate(parts):
        if _private(part):
            parent = ".".join(parts[:i])
            if not (importer == parent or importer.startswith(parent + ".")):
                return ".".join(parts[: i + 1])
            break
    return None


def _private_uses(package: Package, internal: bool) -> list[str]:
    out = []
    for imp in package.imports:
        if _internal(imp.base) != internal or imp.base == imp.module:
            continue
        # A private module may be used inside its own package; nothing else private may.
        scope = imp.module if internal else ""
        private = _private_module_outside(imp.target, scope) or _private_module_outside(imp.base, scope)
        if private:
            out.append(
                f"{package.where(imp.module, imp.line)}: {imp.module} imports the private module "
                f"{private} in `{imp.statement}`"
            )
        elif imp.name and _private(imp.name) and imp.target == imp.base:
            out.append(
                f"{package.where(imp.module, imp.line)}: {imp.module} imports the private name "
                f"{imp.name} of {imp.base} in `{imp.statement}`"
            )
    for module in package.modules:
        for line, owner, attr, text in _attribute_uses(package, module):
            if _internal(owner) != internal or owner == module:
                continue
            sub = f"{owner}.{attr}"
            if internal and sub in package.modules and not _private_module_outside(sub, module):
                continue  # a private module of the importer's own package
            out.append(f"{package.where(module, line)}: {module} uses the private name {attr} of {owner} as `{text}`")
    return out


def private_name_violations(package: Package) -> list[str]:
    """(b) Private names (or modules) of other ``tpgmm_wbc`` modules, imported or used as attributes."""
    return _private_uses(package, internal=True)


def external_private_violations(package: Package) -> list[str]:
    """(d) Private modules or names of other packages, imported or used as attributes."""
    return _private_uses(package, internal=False)


def cycle_violations(package: Package) -> list[str]:
    """(c) Import cycles among the package's modules (module- and function-level imports)."""
    graph: dict[str, dict[str, Import]] = {m: {} for m in package.modules}
    for imp in package.imports:
        if imp.runtime and imp.target in package.modules:
            graph[imp.module].setdefault(imp.target, imp)
    out = []
    for component in _strongly_connected(graph):
        start = min(component)
        if len(component) == 1 and start not in graph[start]:
            continue
        path = _cycle_through(graph, component, start)
        steps = "\n".join(
            f"    {package.where(a, graph[a][b].line)}: {a} -> {b} (`{graph[a][b].statement}`)"
            for a, b in zip(path, path[1:])
        )
        out.append(f"import cycle {' -> '.join(path)}:\n{steps}")
    return out


def _strongly_connected(graph: dict[str, dict[str, Import]]) -> list[set[str]]:
    """Tarjan's algorithm, iterative."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components = []
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph[child]))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = set()
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.add(member)
                    if member == node:
                        break
                components.append(component)
    return components


def _cycle_through(graph: dict[str, dict[str, Import]], component: set[str], start: str) -> list[str]:
    """A shortest cycle ``[start, ..., start]`` inside ``component`` (breadth-first)."""
    previous: dict[str, str] = {}
    frontier = [start]
    while frontier:
        following = []
        for node in frontier:
            for child in sorted(graph[node]):
                if child not in component:
                    continue
                if child == start:
                    path = [start]
                    while node != start:
                        path.append(node)
                        node = previous[node]
                    return [start] + path[:0:-1] + [start]
                if child not in previous:
                    previous[child] = node
                    following.append(child)
        frontier = following
    raise AssertionError(f"no cycle through {start}")  # pragma: no cover - component is cyclic


def _report(kind: str, violations: list[str]) -> str:
    return f"{len(violations)} {kind}:\n" + "\n".join(violations)


@lru_cache(maxsize=1)
def _package() -> Package:
    return parse_package(read_sources())


# ------------------------------------------------------------------ the package's rules


def test_package_is_found():
    package = _package()
    assert f"{PACKAGE}.geometry.quaternion" in package.modules and len(package.modules) > 50
    assert any(not imp.runtime for imp in package.imports)  # TYPE_CHECKING blocks are seen


def test_layering():
    violations = layering_violations(_package())
    assert not violations, _report("imports against the layering", violations)


def test_no_private_names_of_other_modules():
    violations = private_name_violations(_package())
    assert not violations, _report("uses of other modules' private names", violations)


def test_no_import_cycles():
    violations = cycle_violations(_package())
    assert not violations, _report("import cycles", violations)


def test_no_private_names_of_other_packages():
    violations = external_private_violations(_package())
    assert not violations, _report("uses of other packages' private names", violations)


# --------------------------------------------------------- the checkers can fail


def _synthetic(modules: dict[str, str]) -> Package:
    sources = {"tpgmm_wbc/__init__.py": ""}
    for name, source in modules.items():
        sources[name] = source
        parts = name.split("/")[:-1]
        for i in range(2, len(parts) + 1):
            sources.setdefault("/".join(parts[:i]) + "/__init__.py", "")
    return parse_package(sources)


def test_layering_check_reports_an_upward_import():
    package = _synthetic(
        {
            "tpgmm_wbc/control/model.py": "def f():\n    from ..skills.skill import Skill\n    return Skill\n",
            "tpgmm_wbc/skills/skill.py": "from ..control.model import f\nclass Skill: pass\n",
            "tpgmm_wbc/geometry/se3.py": "from ..errors import InputError\nfrom ..robots import Robot\n",
            "tpgmm_wbc/errors.py": "class InputError(Exception): pass\n",
            "tpgmm_wbc/robots/__init__.py": "class Robot: pass\n",
            "tpgmm_wbc/runtime/loop.py": "import tpgmm_wbc.scenarios.sweeping\n",
            "tpgmm_wbc/scenarios/sweeping.py": "",
            "tpgmm_wbc/newroom.py": "",
        }
    )
    violations = sorted(layering_violations(package))
    assert len(violations) == 4, violations
    control, geometry, new_room, runtime = violations
    assert control.startswith(
        "tpgmm_wbc/control/model.py:2: tpgmm_wbc.control.model (room control) imports "
        "tpgmm_wbc.skills.skill (room skills) in `from ..skills.skill import Skill`"
    )
    assert geometry.startswith("tpgmm_wbc/geometry/se3.py:2:") and "(room robots)" in geometry
    assert new_room.startswith("tpgmm_wbc/newroom.py: room 'newroom'")
    assert runtime.startswith("tpgmm_wbc/runtime/loop.py:1:") and "(room scenarios)" in runtime


def test_private_name_check_reports_imports_and_attributes():
    package = _synthetic(
        {
            "tpgmm_wbc/geometry/quaternion.py": "def _mul(a, b): return a\ndef mul(a, b): return _mul(a, b)\n",
            "tpgmm_wbc/learning/attractor.py": (
                "from ..geometry import quaternion as quat\n"
                "from ..geometry.quaternion import _mul, mul\n"
                "def f(a):\n"
                "    import tpgmm_wbc.geometry.quaternion\n"
                "    return quat._mul(a, a), tpgmm_wbc.geometry.quaternion._mul(a, a), quat.mul(a, a)\n"
            ),
            "tpgmm_wbc/control/_helpers.py": "x = 1\n",
            "tpgmm_wbc/control/model.py": "from . import _helpers\nfrom ._helpers import x\n",  # same package: fine
            "tpgmm_wbc/skills/skill.py": "from ..control import _helpers\n",
        }
    )
    violations = sorted(private_name_violations(package))
    assert len(violations) == 4, violations
    assert violations[0].startswith(
        "tpgmm_wbc/learning/attractor.py:2: tpgmm_wbc.learning.attractor imports the "
        "private name _mul of tpgmm_wbc.geometry.quaternion"
    )
    assert violations[1].startswith("tpgmm_wbc/learning/attractor.py:5:") and "`quat._mul`" in violations[1]
    assert "`tpgmm_wbc.geometry.quaternion._mul`" in violations[2]
    assert violations[3].startswith(
        "tpgmm_wbc/skills/skill.py:1: tpgmm_wbc.skills.skill imports the private module tpgmm_wbc.control._helpers"
    )


def test_cycle_check_reports_the_cycle_with_function_level_imports():
    package = _synthetic(
        {
            "tpgmm_wbc/learning/em.py": "from .initialization import kmeans\n",
            "tpgmm_wbc/learning/initialization.py": "def kmeans():\n    from .em import maximization\n",
            "tpgmm_wbc/control/model.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
            "    from .tasks import Task\n",
            "tpgmm_wbc/control/tasks.py": "from .model import Model\n",
        }
    )
    violations = cycle_violations(package)
    assert len(violations) == 1, violations  # the TYPE_CHECKING import is no cycle
    assert violations[0].startswith(
        "import cycle tpgmm_wbc.learning.em -> tpgmm_wbc.learning.initialization -> tpgmm_wbc.learning.em"
    )
    assert "tpgmm_wbc/learning/initialization.py:2:" in violations[0]


def test_external_private_check_reports_modules_and_names():
    package = _synthetic(
        {
            "tpgmm_wbc/geometry/se3.py": (
                "from __future__ import annotations\n"
                "from mink.lie import _lie_ops_c as native\n"
                "from mink.lie import SE3\n"
                "import numpy as np\n"
                "import mink.lie._lie_ops_c\n"
                "log = np._core\n"
                "ok = np.linalg.norm, np.__version__\n"
            ),
        }
    )
    violations = external_private_violations(package)
    assert len(violations) == 3, violations
    # a private module if this mink has it, else a private name
    assert violations[0].startswith("tpgmm_wbc/geometry/se3.py:2: tpgmm_wbc.geometry.se3 imports the private ")
    assert "_lie_ops_c" in violations[0] and "`from mink.lie import _lie_ops_c as native`" in violations[0]
    assert violations[1].startswith("tpgmm_wbc/geometry/se3.py:5:") and "mink.lie._lie_ops_c" in violations[1]
    assert violations[2].startswith("tpgmm_wbc/geometry/se3.py:6:") and "`np._core`" in violations[2]
