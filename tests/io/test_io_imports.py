"""The import graph of ``mrrtool/io/``, read from the source: no cycle, and ``tf.py`` opens no file.

Every import of an ``mrrtool.io`` module counts, at module level and inside functions alike.
``from . import codec`` is an edge to ``mrrtool.io.codec``, ``from . import READER_KEYS`` (a name,
not a module) an edge to the package ``mrrtool.io`` (its ``__init__.py``).
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = "mrrtool.io"
IO = Path(__file__).resolve().parents[2] / "mrrtool" / "io"
MODULES = {PACKAGE if p.name == "__init__.py" else f"{PACKAGE}.{p.stem}": p for p in sorted(IO.glob("*.py"))}
# modules that open log files (the readers); the transform maths in tf.py uses none of them
READERS = {PACKAGE} | {f"{PACKAGE}.{name}" for name in (
    "container", "ros_read", "ros1bag", "rosbag2", "rosbags_container", "mcap_chunks", "mcap_json", "csvlog",
    "detect", "follow", "tf_read", "poses")}


def _target(name: str) -> str | None:
    """The io module that importing ``name`` runs: itself, else its package (``None``: not io)."""
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def imports(module: str) -> set[str]:
    """The io modules ``module`` imports, anywhere in its file."""
    package = module if MODULES[module].name == "__init__.py" else module.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(MODULES[module].read_text())):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*parts, base] if base else parts)
            names = [f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base for a in node.names]
        else:
            continue
        found |= {t for t in map(_target, names) if t is not None and t != module}
    return found


def find_cycle(graph: dict[str, set[str]]) -> list[str]:
    """One cycle of ``graph`` as [a, b, ..., a], or [] when there is none (depth-first search)."""
    state: dict[str, str] = {}  # "open" while on the stack, "done" when fully explored
    stack: list[str] = []

    def visit(node: str) -> list[str]:
        state[node] = "open"
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == "open":
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state and (cycle := visit(nxt)):
                return cycle
        state[node] = "done"
        stack.pop()
        return []

    for node in sorted(graph):
        if node not in state and (cycle := visit(node)):
            return cycle
    return []


def test_the_cycle_finder_finds_a_cycle_and_accepts_a_tree():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) == []


def test_imports_resolve_relative_names_to_modules_or_the_package():
    assert f"{PACKAGE}.codec" in imports(f"{PACKAGE}.signals")  # from . import codec
    assert f"{PACKAGE}.align" in imports(PACKAGE)  # from .align import ...


def test_io_modules_import_each_other_without_a_cycle():
    graph = {module: imports(module) for module in MODULES}
    cycle = find_cycle(graph)
    assert not cycle, "import cycle in mrrtool/io: " + " -> ".join(cycle)


def test_tf_computes_transforms_and_opens_no_file():
    tree = ast.parse(MODULES[f"{PACKAGE}.tf"].read_text())
    called = {getattr(n.func, "id", getattr(n.func, "attr", "")) for n in ast.walk(tree) if isinstance(n, ast.Call)}
    assert "open" not in called, "mrrtool.io.tf calls open()"
    readers = sorted(imports(f"{PACKAGE}.tf") & READERS)
    assert not readers, f"mrrtool.io.tf imports the reader modules {readers}"
