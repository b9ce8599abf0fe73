"""Imports point one way: the paper's mathematics is numpy only; only viz imports rerun/plotting."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "uuv_mujoco"


def _imports(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


@pytest.mark.parametrize("path", sorted((PKG / "paper").glob("*.py")), ids=lambda p: p.name)
def test_paper_mathematics_imports_numpy_only(path):
    assert _imports(path) <= {"numpy", "numba", "__future__", "dataclasses", "typing", "math"}, path


@pytest.mark.parametrize("path", sorted((PKG / "vehicle").glob("*.py")), ids=lambda p: p.name)
def test_vehicle_layer_imports_numpy_and_numba_only(path):
    """The vehicle's terms are read by the MuJoCo plant and the analytic model alike: no mujoco in them."""
    assert _imports(path) <= {"numpy", "numba", "__future__", "dataclasses", "typing", "math"}, path


@pytest.mark.parametrize("path", sorted(PKG.rglob("*.py")), ids=lambda p: str(p.relative_to(PKG)))
def test_only_viz_imports_rerun_or_plotting(path):
    assert not _imports(path) & {"rerun", "matplotlib"}, path


def test_pyarrow_only_writes_tables():
    """The study's table and a run's table (results.py); nothing else in the core needs it."""
    users = {str(p.relative_to(PKG)) for p in PKG.rglob("*.py") if "pyarrow" in _imports(p)}
    assert users <= {"study.py", "results.py"}, users


def test_mujoco_is_imported_only_by_the_plant_and_the_command_line():
    users = {p.relative_to(PKG).parts[0] for p in PKG.rglob("*.py") if "mujoco" in _imports(p)}
    assert users <= {"plant", "cli.py"}, users
