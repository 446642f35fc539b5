"""The package's layout bars (README, "Architecture"): small modules and functions, no private
names imported across modules, unique module names, each module with its own test file."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "designer"
TESTS = Path(__file__).resolve().parent
MODULES = sorted(p for p in PACKAGE.rglob("*.py") if p.name not in ("__init__.py", "__main__.py"))


def _tree(path: Path) -> ast.Module:
    return ast.parse(path.read_text(), filename=str(path))


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_module_and_its_functions_are_small(path):
    assert path.read_text().count("\n") <= 500
    long = [f"{node.name} ({node.end_lineno - node.lineno + 1} lines)" for node in ast.walk(_tree(path))
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.end_lineno - node.lineno + 1 > 80]
    assert long == []


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_no_private_name_is_imported_from_another_module(path):
    private = [f"{node.module}.{alias.name}" for node in ast.walk(_tree(path))
               if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("designer")
               for alias in node.names if alias.name.startswith("_") and not alias.name.startswith("__")]
    assert private == []


def test_module_names_are_unique_and_each_has_its_test_file():
    names = [p.stem for p in MODULES]
    assert sorted(n for n in set(names) if names.count(n) > 1) == []
    assert [n for n in names if not (TESTS / f"test_{n}.py").exists()] == []


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports() -> dict[str, set[str]]:
    """Every module of designer/ → the designer modules it imports, at its top or inside a function
    (``from designer.report import outputs`` is designer.report.outputs; a name of a package that is
    not a module, the package)."""
    paths = {_module_name(p): p for p in PACKAGE.rglob("*.py")}

    def module(name: str) -> str:
        while name not in paths:
            name = name.rpartition(".")[0]
        return name

    graph = {}
    for name, path in paths.items():
        targets = set()
        for node in ast.walk(_tree(path)):
            if isinstance(node, ast.Import):
                targets |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                targets |= {f"{node.module}.{a.name}" for a in node.names}
        graph[name] = {module(t) for t in targets if t.split(".")[0] == "designer"} - {name}
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm, iterative)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root), on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child), on_stack.add(child)
                    work.append((child, iter(sorted(graph[child]))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    top = stack.pop()
                    on_stack.discard(top)
                    component.append(top)
                    if top == node:
                        break
                if len(component) > 1:
                    found.append(sorted(component))
    return found


def test_the_cycle_finder_finds_cycles():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a", "e"}, "e": {"d"}, "f": {"a"}}
    assert sorted(_cycles(graph)) == [["a", "b", "c"], ["d", "e"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycle_counting_imports_inside_functions():
    assert _cycles(_imports()) == []


#: The floors of the house, lowest first: a module imports only from its own floor or those below.
#: The pipeline computes; report/ writes what it is given; campaign/ orchestrates both; the CLI
#: and the API sit on top. Every other module (mission, geometry, planning, prove, simulation,
#: mapping, …) is the ground floor.
FLOORS = (("designer.pipeline",), ("designer.report",), ("designer.campaign",), ("designer.api", "designer.cli", "designer.__main__"))


def _floor(module: str) -> int:
    return next((k + 1 for k, names in enumerate(FLOORS) if any(module == n or module.startswith(n + ".") for n in names)), 0)


def test_imports_run_down_the_floors_only():
    upward = sorted(f"{a} → {b}" for a, targets in _imports().items() for b in targets
                    if b != "designer" and _floor(b) > _floor(a))
    assert upward == []


def test_every_citation_of_the_design_notes_names_a_section_they_have():
    import re

    notes = (ROOT / "docs" / "design.md").read_text()
    sections = set(re.findall(r"^##+ (\d+[a-z]?)\.", notes, re.M))
    cited = {}
    for path in [*(ROOT / "designer").rglob("*.py"), *(ROOT / "tests").glob("*.py"), ROOT / "README.md"]:
        for section in re.findall(r"docs/design\.md §(\d+[a-z]?)", path.read_text()):
            cited.setdefault(section, path.name)
    assert cited and not set(cited) - sections, {s: cited[s] for s in set(cited) - sections}
    assert "DESIGN.md" not in (ROOT / "README.md").read_text()  # the shared notes are not in the repository
