"""The core's structure, read from its source (AST): no state kept between calls, no import cycle.

- no module of `horseleg_cli/core` keeps mutable state at module level (a dict, list or set, a
  thread-local, a weak-reference map, a memoising decorator, `global` rebinding, or a key made of
  an object's `id`): what a solver reuses lives in the caller's `Workspace`;
- the core's modules import one another without a cycle, imports inside functions included (those
  under `if TYPE_CHECKING:`, which never run, aside); in particular kinematics and dynamics do not
  import each other, and the kinematic run imports the closed form and Newton, neither of which
  imports it.
"""

from __future__ import annotations

import ast
from pathlib import Path

CORE = Path(__file__).resolve().parent.parent / "horseleg_cli" / "core"
PACKAGE = "horseleg_cli.core"

MUTABLE_CALLS = {"dict", "list", "set", "defaultdict", "OrderedDict", "Counter", "deque", "local",
                 "WeakValueDictionary", "WeakKeyDictionary", "WeakSet", "ref", "bytearray"}
MEMOISING = {"cache", "lru_cache", "cached_function"}
STATE_MODULES = {"threading", "weakref"}  # (functools: `cached_property` is per instance; @cache is caught)


def _modules() -> dict[str, ast.Module]:
    return {p.stem: ast.parse(p.read_text(), str(p)) for p in sorted(CORE.glob("*.py"))}


def _called_name(node: ast.AST) -> str | None:
    if isinstance(node, ast.Call):
        f = node.func
        return f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else None
    return None


def _state_problems(name: str, tree: ast.Module) -> list[str]:
    problems = []
    for node in tree.body:  # module level
        value = node.value if isinstance(node, ast.Assign | ast.AnnAssign) else None
        targets = node.targets if isinstance(node, ast.Assign) else [getattr(node, "target", None)]
        if value is None or all(isinstance(t, ast.Name) and t.id == "__all__" for t in targets):
            continue
        if isinstance(value, ast.Dict | ast.List | ast.Set | ast.DictComp | ast.ListComp | ast.SetComp):
            problems.append(f"{name}.py:{node.lineno}: a mutable {type(value).__name__} at module level")
        elif _called_name(value) in MUTABLE_CALLS:
            problems.append(f"{name}.py:{node.lineno}: {_called_name(value)}() at module level")
    for node in ast.walk(tree):
        if isinstance(node, ast.Global | ast.Nonlocal):
            problems.append(f"{name}.py:{node.lineno}: `{type(node).__name__.lower()}` rebinding")
        if isinstance(node, ast.FunctionDef):
            for d in node.decorator_list:
                target = d.func if isinstance(d, ast.Call) else d
                label = target.id if isinstance(target, ast.Name) else getattr(target, "attr", "")
                if label in MEMOISING:
                    problems.append(f"{name}.py:{node.lineno}: memoised by @{label}")
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "id":
            problems.append(f"{name}.py:{node.lineno}: a key made of id()")
        if isinstance(node, ast.Import | ast.ImportFrom):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
            for n in names:
                if n.split(".")[0] in STATE_MODULES:
                    problems.append(f"{name}.py:{node.lineno}: imports {n}")
    return problems


def test_the_core_keeps_no_state_between_calls():
    problems = [p for name, tree in _modules().items() for p in _state_problems(name, tree)]
    assert not problems, "\n".join(problems)


def _type_checking_blocks(tree: ast.Module) -> set[int]:
    """ids of the import nodes under `if TYPE_CHECKING:` (annotations only; never executed)."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING":
            out |= {id(n) for stmt in node.body for n in ast.walk(stmt)}
    return out


def _core_imports(tree: ast.Module) -> set[str]:
    """The core modules a module imports, anywhere in it (functions included)."""
    skip = _type_checking_blocks(tree)
    found = set()
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.ImportFrom) and node.module:
            if node.module == PACKAGE:
                found |= {a.name for a in node.names}
            elif node.module.startswith(PACKAGE + "."):
                found.add(node.module.split(".")[2])
        elif isinstance(node, ast.Import):
            found |= {a.name.split(".")[2] for a in node.names if a.name.startswith(PACKAGE + ".")}
    return found


def test_the_core_imports_without_a_cycle():
    modules = _modules()
    graph = {name: _core_imports(tree) & set(modules) - {name} for name, tree in modules.items()}
    assert "dynamics" not in graph["kinematics"] and "kinematics" not in graph["dynamics"]
    assert {"forces", "jacobian", "workspace"} <= graph["newton"] & graph["dynamics"]
    # the kinematic run chooses between the closed form and Newton, and the closed form's guard
    # polishes with Newton: newton <- constructive <- kinematics, never back
    assert {"constructive", "newton"} <= graph["kinematics"] and "newton" in graph["constructive"]
    assert not {"kinematics", "constructive"} & graph["newton"] and "kinematics" not in graph["constructive"]
    state: dict[str, str] = {}

    def visit(name: str, path: list[str]) -> None:
        state[name] = "open"
        for dep in sorted(graph[name]):
            assert state.get(dep) != "open", "import cycle: " + " -> ".join([*path, name, dep])
            if dep not in state:
                visit(dep, [*path, name])
        state[name] = "done"

    for name in sorted(graph):
        if name not in state:
            visit(name, [])
