"""The layers of the package, checked from the ASTs: each package imports only packages below it
(never one of its own layer), no gaitgen import hides inside a function below cli/ and
experiments/ (where a lazy import keeps `--help` fast), no import circle between modules
(type-only imports included), no public class name defined twice, no module over 300 lines."""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "gaitgen"
# bottom to top; a module may import its own package and any package of a layer before its own
LAYERS = [
    {"errors"},
    {"schemas"},
    {"storage", "options", "progress"},
    {"plotting"},
    {"cpg"},
    {"robots"},
    {"gaits"},
    {"sensing"},
    {"control"},
    {"sim"},
    {"engines"},
    {"results"},
    {"evolve"},
    {"playback", "envs"},
    {"drive", "checks", "bench"},
    {"naoqi", "rcss"},
    {"report", "experiments"},
    {"cli"},
]
LAZY_ALLOWED = {"cli", "experiments"}
MODULES = sorted(p for p in SRC.rglob("*.py"))


def _package(path: Path) -> str:
    return path.relative_to(SRC).parts[0].removesuffix(".py")


def _layer(name: str) -> int:
    for index, layer in enumerate(LAYERS):
        if name in layer:
            return index
    raise AssertionError(f"gaitgen.{name} is in no layer of this test")


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(["gaitgen", *parts])


def _imports(path: Path) -> list[tuple[str, bool]]:
    """(imported gaitgen module, inside a function) for every import in the file."""
    tree = ast.parse(path.read_text())
    found: list[tuple[str, bool]] = []

    def visit(node: ast.AST, nested: bool) -> None:
        for child in ast.iter_child_nodes(node):
            inner = nested or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            if isinstance(child, ast.ImportFrom) and child.module and child.module.startswith("gaitgen"):
                found.append((child.module, inner))
                found.extend((f"{child.module}.{a.name}", inner) for a in child.names)
            elif isinstance(child, ast.Import):
                found.extend((a.name, inner) for a in child.names if a.name.startswith("gaitgen"))
            visit(child, inner)

    visit(tree, False)
    return found


def _known(name: str, modules: set[str]) -> str | None:
    """The module a dotted import names (a `from pkg import name` may name a module or an attribute)."""
    while name and name not in modules:
        name = name.rpartition(".")[0]
    return name or None


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(SRC)))
def test_each_module_imports_only_packages_of_layers_below_its_own(path: Path) -> None:
    own = _package(path)
    if own == "__init__":
        return
    others = {m.split(".")[1] for m, _ in _imports(path) if m.count(".") >= 1} - {own, "__version__"}
    wrong = sorted(p for p in others if _layer(p) >= _layer(own))
    assert not wrong, f"{path.relative_to(SRC)} imports {wrong}: its own layer or above"


@pytest.mark.parametrize("path", [p for p in MODULES if _package(p) not in LAZY_ALLOWED],
                         ids=lambda p: str(p.relative_to(SRC)))
def test_no_gaitgen_import_hides_inside_a_function(path: Path) -> None:
    hidden = sorted({m for m, nested in _imports(path) if nested})
    assert not hidden, f"{path.relative_to(SRC)} imports {hidden} inside a function"


def test_no_import_circle_between_modules() -> None:
    names = {_module_name(p): p for p in MODULES}
    graph: dict[str, set[str]] = defaultdict(set)
    for name, path in names.items():
        for imported, _ in _imports(path):
            target = _known(imported, set(names))
            if target and target != name and not name.startswith(target + ".") and target != "gaitgen":
                graph[name].add(target)
    state: dict[str, int] = {}
    stack: list[str] = []

    def walk(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state and (circle := walk(nxt)):
                return circle
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(names):
        if node not in state and (circle := walk(node)):
            pytest.fail(" -> ".join(circle))


def test_no_public_class_name_is_defined_twice() -> None:
    where: dict[str, list[str]] = defaultdict(list)
    for path in MODULES:
        for node in ast.parse(path.read_text()).body:
            if isinstance(node, ast.ClassDef) and not node.name.startswith("_"):
                where[node.name].append(str(path.relative_to(SRC)))
    twice = {name: files for name, files in where.items() if len(files) > 1}
    assert not twice


def test_no_module_is_over_300_lines() -> None:
    long = {str(p.relative_to(SRC)): n for p in MODULES if (n := len(p.read_text().splitlines())) > 300}
    assert not long


def test_docstrings_cite_only_what_ships() -> None:
    for path in MODULES:
        text = path.read_text()
        assert "DESIGN.md" not in text and "shared/reference" not in text, path
