"""The layering of docs/design.md ("Layers"), checked on the source so it stays that way.

A module's layer is its folder's: ``io/`` is io, ``sim/`` models, ``experiments/`` experiments,
``plots/`` the application, ``commands/`` the command line, and every other package of
``mrrtool/`` is an analysis domain (``faults/``, ``friction/``, ``door/``, ``planning/``; a new
folder is one too). Only the flat modules of the top level are named here, by layer. A module
imports only the layers ``MAY_IMPORT`` gives it, at any depth of its file (lazy imports too);
``faults/`` runs no simulation; library text never names a command-line flag (errors name Python
parameters; the commands translate), and nothing cites documents outside the repository or issue
numbers.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "mrrtool"
LAYERS = ("core", "io", "models", "analyses", "experiments", "application", "cli")
# io and models are side by side: an analysis never reads a file, a reader never models the robot
MAY_IMPORT = {
    "core": {"core"},
    "io": {"core", "io"},
    "models": {"core", "models"},
    "analyses": {"core", "models", "analyses"},
    "experiments": {"core", "io", "models", "analyses", "experiments"},
    "application": set(LAYERS) - {"cli"},
    "cli": set(LAYERS),
}
FOLDERS = {"io": "io", "sim": "models", "experiments": "experiments", "plots": "application", "commands": "cli",
           "robots": "core", "profiles": "core"}
FLAT = {
    "core": ("__init__", "errors", "log", "robot", "results", "digests", "output", "options", "validate", "progress",
             "schema", "profiles", "urdf", "jit", "chain", "display", "lazy", "robot_keys"),
    "models": ("control", "control_kernels", "kinematics"),
    "analyses": ("replay", "replay_options"),
    "application": ("analyses", "api", "batch", "ci", "demo", "door_source", "follow", "report", "summary"),
    "cli": ("cli", "__main__"),
}
MODULES = sorted(PACKAGE.rglob("*.py"))
# the command line's layer: commands/ and cli.py (the Python API, api.py, is the library's)
LIBRARY = [p for p in MODULES if "commands" not in p.parts and p.name != "cli.py"]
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


def layer(name: str) -> str:
    """The layer of module ``name`` (``mrrtool.faults.detector`` → ``analyses``)."""
    parts = name.split(".")
    top = parts[1] if len(parts) > 1 else "__init__"
    if (PACKAGE / top).is_dir():
        return FOLDERS.get(top, "analyses")
    found = [lay for lay, names in FLAT.items() if top in names]
    assert found, f"mrrtool.{top} is a flat module of no layer: give it one in FLAT (or a folder)"
    return found[0]


def _is_module(name: str) -> bool:
    parts = name.split(".")[1:]
    return not parts or (PACKAGE.joinpath(*parts).with_suffix(".py").is_file() or PACKAGE.joinpath(*parts).is_dir())


@pytest.mark.parametrize("path", MODULES, ids=_module)
def test_a_module_imports_only_the_layers_it_may(path):
    mine = layer(_module(path))
    bad = sorted(n for n in _imports(path) if _is_module(n) and layer(n) not in MAY_IMPORT[mine])
    assert not bad, f"{_module(path)} ({mine}) may import {sorted(MAY_IMPORT[mine])}, but imports {bad}"


def test_every_flat_module_has_a_layer():
    flat = {p.stem for p in PACKAGE.glob("*.py")}
    named = {n for names in FLAT.values() for n in names}
    assert flat == named, f"flat modules without a layer: {sorted(flat - named)}; named but gone: {sorted(named - flat)}"


@pytest.mark.parametrize("path", [p for p in MODULES if "faults" in p.parts], ids=_module)
def test_fault_detection_runs_no_simulation(path):
    bad = sorted(n for n in _imports(path) if n.split(".")[1:2] == ["sim"])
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
