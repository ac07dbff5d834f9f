"""The import graph of src/llmtamp against the layer table of docs/ARCHITECTURE.md: every arrow points down, and
no modules import each other in a circle. Every `llmtamp` import counts, at module level or inside a function;
only those under `if TYPE_CHECKING:` (type annotations) are left out."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "src" / "llmtamp"
DOC = ROOT / "docs" / "ARCHITECTURE.md"


def module_names() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def _type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def imports(module: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The project modules `module` imports (a `from P import name` of a submodule names the submodule)."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found: set[str] = set()

    def visit(node: ast.AST) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _type_checking(child.test):
                for stmt in child.orelse:
                    visit_one(stmt)
            else:
                visit_one(child)

    def visit_one(node: ast.AST) -> None:
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.split(".")[0] == "llmtamp")
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            if source.split(".")[0] == "llmtamp":
                found.update(f"{source}.{a.name}" if f"{source}.{a.name}" in modules else source for a in node.names)
        else:
            visit(node)

    visit(ast.parse(path.read_text(encoding="utf-8"), str(path)))
    return {_owner(name, modules) for name in found} - {module}


def _owner(name: str, modules: dict[str, Path]) -> str:
    while name not in modules:
        name = name.rpartition(".")[0]
    return name


def unit(module: str) -> str:
    """The top-level module or package a module belongs to (`llmtamp` for the package's own __init__)."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "llmtamp"


def layers() -> dict[str, int]:
    """`unit -> layer` from the table under "## Layers" in docs/ARCHITECTURE.md."""
    text = DOC.read_text(encoding="utf-8")
    section = text.split("## Layers", 1)[1].split("\n## ", 1)[0]
    out: dict[str, int] = {}
    for row in re.findall(r"^\|\s*(\d+)\s*\|([^|]*)\|", section, re.M):
        for name in re.findall(r"`([^`]+)`", row[1]):
            assert name not in out, f"ARCHITECTURE.md lists {name} in two layers"
            out[name] = int(row[0])
    assert out, "ARCHITECTURE.md has no layer table under '## Layers'"
    return out


def graph() -> dict[str, set[str]]:
    modules = module_names()
    return {m: imports(m, p, modules) for m, p in modules.items()}


def test_every_module_sits_in_one_documented_layer():
    table = layers()
    units = {unit(m) for m in module_names()}
    assert units - set(table) == set(), "modules of src/llmtamp missing from ARCHITECTURE.md's layer table"
    assert set(table) - units == set(), "ARCHITECTURE.md's layer table names modules that do not exist"


def test_every_import_points_to_a_lower_layer():
    table = layers()
    wrong = sorted(f"{a} (layer {table[unit(a)]}) imports {b} (layer {table[unit(b)]})"
                   for a, targets in graph().items() for b in targets
                   if unit(a) != unit(b) and table[unit(b)] >= table[unit(a)])
    assert wrong == []


def test_no_modules_import_each_other_in_a_circle():
    edges = graph()
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    circles: list[list[str]] = []

    def strongly_connected(v: str) -> None:  # Tarjan, iterative enough for this graph's depth
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in edges[v]:
            if w not in index:
                strongly_connected(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                circles.append(sorted(component))

    for v in sorted(edges):
        if v not in index:
            strongly_connected(v)
    assert circles == []


def test_the_checker_sees_arrows_inside_functions_and_skips_type_only_ones(tmp_path):
    source = tmp_path / "llmtamp" / "records.py"
    source.parent.mkdir()
    source.write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from llmtamp.runs import execute\n"
                      "def f():\n    from llmtamp import runs\n    import llmtamp.experiments.store\n")
    modules = {"llmtamp.records": source, "llmtamp.runs": source, "llmtamp.experiments": source,
               "llmtamp.experiments.store": source}
    assert imports("llmtamp.records", source, modules) == {"llmtamp.runs", "llmtamp.experiments.store"}
