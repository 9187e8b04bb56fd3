"""The import structure: every import of a wbc module goes down the layers (README, "Layout"),
the controller side and the simulator never import each other, and no source file is over
600 lines."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "wbc"

#: layer of each top-level part of wbc (a part imports only parts of a lower layer, or itself)
LAYERS = {
    "kernel_cache": -1,
    "exceptions": 0, "plots": 0, "kernels": 0,
    "validation": 1, "interface": 1,
    "model": 2, "solver": 2, "sensing": 2,
    "tasks": 3, "walking": 3,
    "controller": 4, "sim": 4,
    "scenarios": 5,
    "bench": 6, "studies": 6, "cli": 7,
}


def _part(module: str) -> str:
    return module.split(".")[1] if module.count(".") else ""


def _imports(path: Path) -> set[str]:
    """Every wbc module this file imports, at any depth (functions, TYPE_CHECKING)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("wbc.")}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module == "wbc":
                out |= {f"wbc.{a.name}" for a in node.names}
            elif node.module.startswith("wbc."):
                out.add(node.module)
    return out


FILES = sorted(p for p in SRC.rglob("*.py") if p.name != "__init__.py" or p.parent != SRC)


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(SRC)))
def test_imports_go_down_the_layers(path):
    own = path.relative_to(SRC).parts[0].removesuffix(".py")
    assert own in LAYERS, f"{own} has no layer: add it to LAYERS and the README"
    for module in _imports(path):
        part = _part(module)
        if part == own:
            continue
        assert LAYERS[part] < LAYERS[own], f"{path.relative_to(SRC)} imports {module} (up or across)"


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(SRC)))
def test_no_source_file_over_600_lines(path):
    assert len(path.read_text().splitlines()) <= 600
