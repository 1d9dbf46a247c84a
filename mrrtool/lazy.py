"""Names a module exports but imports on first use (PEP 562), so that importing it stays light:
the packages whose exports need the compiled kernels (numba) give them this way."""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping
from typing import Any


def lazy_exports(module: str, exports: Mapping[str, str]) -> Callable[[str], Any]:
    """The ``__getattr__`` of ``module`` giving each name of ``exports`` (name → the module holding
    it, relative to ``module``'s package) from there, imported at the first access and kept."""
    package = module if hasattr(sys.modules[module], "__path__") else module.rpartition(".")[0]

    def __getattr__(name: str) -> Any:
        if name not in exports:
            raise AttributeError(f"module {module!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(exports[name], package), name)
        setattr(sys.modules[module], name, value)
        return value

    return __getattr__
