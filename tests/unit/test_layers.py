"""The packages' layers, read from every module's imports (also those inside functions):

- ``runtime``, the ground floor (messages, keys, bus, config, clock, launcher), imports none of ours;
- ``game``, ``devices``, ``predictor``, ``recorder``, ``assist`` and ``viewer`` import ``runtime``
  and themselves only;
- ``blockcopy``, the composition layer on top (command line, batch simulator, replay session,
  auto model), may import any of them, and nothing imports it.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
LAYER = {
    "runtime": 0,
    "game": 1,
    "devices": 1,
    "predictor": 1,
    "recorder": 1,
    "assist": 1,
    "viewer": 1,
    "blockcopy": 2,
}


def imported_packages(path: Path) -> list[tuple[int, str]]:
    """(line, top-level package) of every absolute import of one of our packages in ``path``."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name.split(".")[0]) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.append((node.lineno, node.module.split(".")[0]))
    return [(line, name) for line, name in found if name in LAYER]


def modules() -> list[Path]:
    return sorted(p for package in LAYER for p in (REPO / package).rglob("*.py"))


def test_every_package_is_read() -> None:
    assert {p.relative_to(REPO).parts[0] for p in modules()} == set(LAYER)


@pytest.mark.parametrize("path", modules(), ids=lambda p: str(p.relative_to(REPO)))
def test_no_module_imports_a_package_above_its_own_or_beside_it(path: Path) -> None:
    own = path.relative_to(REPO).parts[0]
    wrong = [
        f"{path.relative_to(REPO)}:{line} imports {name}"
        for line, name in imported_packages(path)
        if name != own and LAYER[name] >= LAYER[own] and LAYER[own] < 2
    ]
    assert not wrong, "; ".join(wrong)


def test_the_check_sees_imports_inside_functions(tmp_path: Path) -> None:
    module = tmp_path / "m.py"
    module.write_text("def f():\n    from blockcopy.simulate import run_study\n    import predictor.cli\n")
    assert imported_packages(module) == [(2, "blockcopy"), (3, "predictor")]
