"""The import contract: one-way dependencies between the packages (docs/architecture.md).

The package rules live in pyproject.toml ([tool.importlinter]) and are checked with
import-linter; what it cannot see (tests/ is not a package, sys.path tricks) is checked here
with the ast of every module.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("spacerobot", "fmus", "cosim", "campaigns", "verification", "viewer", "study", "native")
TEST_MODULES = {p.stem for p in (ROOT / "tests").glob("*.py")}


def _modules():
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            yield path, ast.parse(path.read_text(), str(path))


def _is_sys_path(node) -> bool:
    return (isinstance(node, ast.Attribute) and node.attr == "path"
            and isinstance(node.value, ast.Name) and node.value.id == "sys")


def _edits_sys_path(node) -> bool:
    """sys.path.insert/append/extend/remove(...), or an assignment to sys.path (reading it,
    e.g. for an error message, is fine)."""
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute):
        return node.func.attr in ("insert", "append", "extend", "remove") and \
            _is_sys_path(node.func.value)
    if isinstance(node, (ast.Assign, ast.AugAssign)):
        targets = node.targets if isinstance(node, ast.Assign) else [node.target]
        return any(_is_sys_path(t) for t in targets)
    return False


def test_import_linter_contracts_are_kept():
    importlinter = pytest.importorskip("importlinter", reason="import-linter not installed")
    from importlinter.cli import lint_imports

    assert importlinter and lint_imports(config_filename=str(ROOT / "pyproject.toml")) == 0, \
        "an import contract is broken: run `.venv/bin/lint-imports` for the import chain"


def test_nothing_imports_tests_or_edits_sys_path():
    problems = []
    for path, tree in _modules():
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name.split(".")[0] for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module.split(".")[0]]
            problems += [f"{path.relative_to(ROOT)}:{node.lineno} imports {n}"
                         for n in names if n in TEST_MODULES or n == "tests"]
            if _edits_sys_path(node):
                problems.append(f"{path.relative_to(ROOT)}:{node.lineno} edits sys.path")
    assert problems == []


def test_no_robot_size_literal_outside_the_paper_data():
    """Sizes derive from the robot description: no np.zeros(9), np.full(9, ...), [:9] in the
    core or the FMU wrappers."""
    bad = []
    for path, tree in _modules():
        if path.parts[-2] not in ("spacerobot", "plant", "controller", "trajectory",
                                  "disturbance", "common"):
            continue
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and node.value in (9, 18) and not isinstance(
                    node.value, bool):
                bad.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert bad == []
