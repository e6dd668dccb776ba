"""The layers of the package: each imports only those below it (issue: sim/ imports nothing above it)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "gaitgen"
# bottom to top; a package may import its own layer and any layer before it
LAYERS = [
    {"errors", "storage", "plotting", "options", "progress", "cpg"},
    {"robots"},
    {"gaits"},
    {"sensing"},
    {"control"},
    {"sim"},
    {"engines"},
    {"results"},
    {"evolve"},
    {"playback", "drive", "checks", "robot", "bench"},
    {"report", "experiments"},
    {"cli"},
]


def _layer(name: str) -> int:
    for index, layer in enumerate(LAYERS):
        if name in layer:
            return index
    raise AssertionError(f"gaitgen.{name} is in no layer of this test")


def _imports(path: Path) -> set[str]:
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("gaitgen."):
            found.add(node.module.split(".")[1])
        elif isinstance(node, ast.Import):
            found |= {a.name.split(".")[1] for a in node.names if a.name.startswith("gaitgen.")}
    return found


@pytest.mark.parametrize("path", sorted(SRC.rglob("*.py")), ids=lambda p: str(p.relative_to(SRC)))
def test_each_module_imports_only_layers_below_it(path: Path) -> None:
    relative = path.relative_to(SRC)
    own = relative.parts[0].removesuffix(".py")
    if own == "__init__":
        return
    above = {name for name in _imports(path) if name != "__version__" and _layer(name) > _layer(own)}
    assert not above, f"{relative} imports {sorted(above)}, above its layer"


def test_no_module_is_over_300_lines() -> None:
    long = {str(p.relative_to(SRC)): n for p in SRC.rglob("*.py") if (n := len(p.read_text().splitlines())) > 300}
    assert not long


def test_docstrings_cite_only_what_ships() -> None:
    for path in SRC.rglob("*.py"):
        text = path.read_text()
        assert "DESIGN.md" not in text and "shared/reference" not in text, path
