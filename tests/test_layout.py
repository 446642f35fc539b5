"""The package's layout bars (README, "Architecture"): small modules and functions, no private
names imported across modules, unique module names, each module with its own test file."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "designer"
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
