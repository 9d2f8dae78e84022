"""The shape of runtime/ and derive/, checked on their syntax trees (issue 20, item 6).

No module imports a private name of another, reaches into another object's private
attribute, or takes part in an import circle (imports inside functions count; those under
``if TYPE_CHECKING:`` do not); no function is longer than 100 lines, no class longer
than 250.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass, field
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCANNED = ("runtime", "derive")
MAX_FUNCTION_LINES = 100
MAX_CLASS_LINES = 250


def module_name(path: Path) -> str:
    """The dotted name a file of the source tree is imported as (runtime/api is `vehicle_eom` itself)."""
    parts = path.relative_to(ROOT).with_suffix("").parts
    if parts[:2] == ("runtime", "api"):
        names = ["vehicle_eom", *parts[2:]]
    else:
        names = ["vehicle_eom", *parts]
    if names[-1] == "__init__":
        names = names[:-1]
    return ".".join(names)


@dataclass
class Findings:
    private_imports: list[str] = field(default_factory=list)
    private_attributes: list[str] = field(default_factory=list)
    long_functions: list[str] = field(default_factory=list)
    long_classes: list[str] = field(default_factory=list)
    imports: dict[str, set[str]] = field(default_factory=dict)  # module -> internal modules it imports


#: Names with a leading underscore that their library documents as public.
#: os._exit: the process ends without running cleanup (library finalisers); super()._print: a
#: SymPy printer's dispatch, which a printer subclass wraps (derive/shared_trees.py: SharedPrinter)
DOCUMENTED = {"os._exit", "super()._print"}


def _private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    ids = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            ids.update(id(n) for n in ast.walk(node))
    return ids


def _import_target(node: ast.ImportFrom, package: str) -> str:
    if not node.level:
        return node.module or ""
    base = package.split(".")
    base = base[: len(base) - node.level + 1]
    return ".".join(base + ([node.module] if node.module else []))


def scan() -> Findings:
    files = [p for d in SCANNED for p in sorted((ROOT / d).rglob("*.py"))]
    modules = {module_name(p): p for p in files}
    found = Findings(imports={m: set() for m in modules})
    for name, path in modules.items():
        rel = path.relative_to(ROOT).as_posix()
        tree = ast.parse(path.read_text(encoding="utf-8"))
        package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
        skip = _type_checking_nodes(tree)
        edges = found.imports[name]
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                target = _import_target(node, package)
                private = [a.name for a in node.names if _private(a.name)]
                found.private_imports += [f"{rel}:{node.lineno} {target}.{n}" for n in private]
                if id(node) in skip:
                    continue
                if target in modules:
                    edges.add(target)
                edges.update(f"{target}.{a.name}" for a in node.names if f"{target}.{a.name}" in modules)
            elif isinstance(node, ast.Import) and id(node) not in skip:
                edges.update(a.name for a in node.names if a.name in modules)
            elif isinstance(node, ast.Attribute) and _private(node.attr):
                if ast.unparse(node) in DOCUMENTED:
                    pass
                elif not (isinstance(node.value, ast.Name) and node.value.id in ("self", "cls")):
                    found.private_attributes.append(f"{rel} {ast.unparse(node)}")
            elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                if node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES:
                    found.long_functions.append(f"{rel} {node.name}")
            elif isinstance(node, ast.ClassDef):
                if node.end_lineno - node.lineno + 1 > MAX_CLASS_LINES:
                    found.long_classes.append(f"{rel} {node.name}")
    return found


def import_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles = []
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            v, edges = work[-1]
            w = next(edges, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                elif w in on_stack:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                component = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    component.append(w)
                    if w == v:
                        break
                if len(component) > 1:
                    cycles.append(sorted(component))
    return cycles


@pytest.fixture(scope="module")
def findings() -> Findings:
    return scan()


def test_the_scan_sees_the_source_tree(findings):
    assert "vehicle_eom.runtime.integrate.simulator" in findings.imports
    assert "vehicle_eom.derive.elements.tyre" in findings.imports
    assert "vehicle_eom.runtime.integrate.plan" in findings.imports["vehicle_eom.runtime.integrate.simulator"]


def test_no_private_imports(findings):
    assert findings.private_imports == []


def test_no_private_attribute_reaches(findings):
    assert findings.private_attributes == []


def test_no_function_over_100_lines(findings):
    assert findings.long_functions == []


def test_no_class_over_250_lines(findings):
    assert findings.long_classes == []


def test_no_import_cycles(findings):
    assert import_cycles(findings.imports) == []


def test_the_cycle_finder_finds_a_circle():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": {"e"}}
    assert import_cycles(graph) == [["a", "b", "c"]]
