"""The layering of docs/design.md ("Layers"), checked on the source so it stays that way.

- models (``sim/``, ``control``, ``friction``, ``kinematics``, ``spline``) never import analyses,
  experiments or the command line;
- analyses never import ``experiments`` or the command line, and ``faults/`` runs no simulation;
- library text never names a command-line flag (errors name Python parameters; the commands
  translate), and nothing cites documents outside the repository or issue numbers.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "mrrtool"
# the command line's layer: commands/, cli.py and api.py (the Python API parses the commands' options)
LIBRARY = sorted(p for p in PACKAGE.rglob("*.py") if "commands" not in p.parts and p.name not in ("cli.py", "api.py"))

MODELS = ("sim", "control", "friction", "kinematics", "spline")
ANALYSES = ("friction_id", "friction_fit", "friction_data", "friction_excitation", "door", "door_pose",
            "door_direction", "planning", "replay", "faults")
CLI = ("commands", "cli")
# command-line arguments of a program mrrtool starts (the report's headless browser), not ours
FOREIGN_FLAGS = {ROOT / "mrrtool" / "report.py"}


def _module(path: Path) -> str:
    return ".".join(path.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")


def _imports(path: Path) -> set[str]:
    """Absolute names of the mrrtool modules ``path`` imports (at any depth of the file)."""
    package = _module(path).split(".") if path.name == "__init__.py" else _module(path).split(".")[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("mrrtool")}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                name = ".".join([*base, node.module] if node.module else base)
            else:
                name = node.module or ""
            if name.startswith("mrrtool"):
                found.add(name)
                found |= {f"{name}.{a.name}" for a in node.names}
    return found


def _top(name: str) -> str:
    parts = name.split(".")
    return parts[1] if len(parts) > 1 else ""


def _layer_of(path: Path) -> str:
    return _top(_module(path))


@pytest.mark.parametrize("path", [p for p in LIBRARY if _layer_of(p) in MODELS], ids=_module)
def test_models_import_only_models_and_core(path):
    bad = sorted(n for n in _imports(path) if _top(n) in (*ANALYSES, "experiments", *CLI, "analyses"))
    assert not bad, f"{_module(path)} is a model but imports {bad}"


@pytest.mark.parametrize("path", [p for p in LIBRARY if _layer_of(p) in ANALYSES], ids=_module)
def test_analyses_never_import_experiments_or_the_cli(path):
    bad = sorted(n for n in _imports(path) if _top(n) in ("experiments", *CLI))
    assert not bad, f"{_module(path)} is an analysis but imports {bad}"


@pytest.mark.parametrize("path", [p for p in LIBRARY if _layer_of(p) == "faults"], ids=_module)
def test_fault_detection_runs_no_simulation(path):
    bad = sorted(n for n in _imports(path) if _top(n) == "sim")
    assert not bad, f"{_module(path)} imports {bad}"


def _strings(tree: ast.AST) -> list[str]:
    """String constants of a module, docstrings left out."""
    docs = {id(node.body[0].value) for node in ast.walk(tree)
            if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef)
            and node.body and isinstance(node.body[0], ast.Expr) and isinstance(node.body[0].value, ast.Constant)}
    return [n.value for n in ast.walk(tree)
            if isinstance(n, ast.Constant) and isinstance(n.value, str) and id(n) not in docs]


@pytest.mark.parametrize("path", [p for p in LIBRARY if p not in FOREIGN_FLAGS], ids=_module)
def test_library_text_names_no_command_line_flags(path):
    flags = [s for s in _strings(ast.parse(path.read_text())) if re.search(r"(^|[\s(`'\"])--[a-z]", s)]
    assert not flags, f"{_module(path)}: library text names command-line flags: {flags}"


OUTSIDE = re.compile(r"\bSPEC\b|ARCHITECTURE\.md|\.\./shared|\bissue #?\d")


@pytest.mark.parametrize("path", sorted([*PACKAGE.rglob("*.py"), *PACKAGE.rglob("*.toml"), *(ROOT / "docs").glob("*.md"),
                                         ROOT / "README.md"]), ids=lambda p: str(p.relative_to(ROOT)))
def test_nothing_cites_documents_outside_the_repository(path):
    hits = [f"{k}: {line.strip()}" for k, line in enumerate(path.read_text().splitlines(), 1) if OUTSIDE.search(line)]
    assert not hits, f"{path.relative_to(ROOT)} cites what a reader of the repository does not have: {hits}"
