"""The numba policy (mrrtool/jit.py) on a read-only install: caches in the user cache folder or
compiles on every run, never fails and never writes next to the sources."""

from __future__ import annotations

import json
import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np

import mrrtool

# a real kernel of the detector, small enough to compile in a second or two
PROBE = """\
import numpy as np, mrrtool
from mrrtool.faults.thresholds import innovation
print(mrrtool.__file__)
print(repr(float(innovation(np.array([0.0, 1.0, 3.0]), 0.001, 50.0, 2.0)[2])))
"""


def _read_only_install(tmp_path: Path) -> Path:
    """A copy of the package with every write permission removed; its parent folder."""
    root = tmp_path / "site"
    shutil.copytree(Path(mrrtool.__file__).parent, root / "mrrtool",
                    ignore=shutil.ignore_patterns("__pycache__"))
    for path in [*root.rglob("*"), root]:
        mode = path.stat().st_mode
        path.chmod(mode & ~(stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH))
    return root


def _files(root: Path) -> set[Path]:
    return {p for p in root.rglob("*")}


def _run(root: Path, **env: str) -> subprocess.CompletedProcess:
    environment = {k: v for k, v in os.environ.items()
                   if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME", "PYTHONDONTWRITEBYTECODE")}
    environment.update(env, PYTHONDONTWRITEBYTECODE="1")
    return subprocess.run([sys.executable, "-c", PROBE], cwd=root, env=environment,
                          capture_output=True, text=True, timeout=600)


def test_unwritable_home_compiles_without_cache(tmp_path):
    root = _read_only_install(tmp_path)
    before = _files(root)
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("")
    home = blocker / "home"  # below a regular file: no user, root included, can create it
    result = _run(root, HOME=str(home))
    assert result.returncode == 0, result.stderr
    module_file, value = result.stdout.splitlines()
    assert Path(module_file).is_relative_to(root)
    assert "no writable cache folder" in result.stderr
    assert _files(root) == before
    from mrrtool.faults.thresholds import innovation

    assert float(value) == innovation(np.array([0.0, 1.0, 3.0]), 0.001, 50.0, 2.0)[2] != 0.0


def test_cache_goes_to_the_user_cache_folder(tmp_path):
    root = _read_only_install(tmp_path)
    before = _files(root)
    cache = tmp_path / "cache"
    first = _run(root, XDG_CACHE_HOME=str(cache), HOME=str(tmp_path))
    second = _run(root, XDG_CACHE_HOME=str(cache), HOME=str(tmp_path))
    assert first.returncode == 0 and second.returncode == 0, first.stderr + second.stderr
    assert "compiling the numerical kernels (first run only; a few seconds)" in first.stderr
    assert "compiling" not in second.stderr  # loaded from the cache
    assert first.stdout == second.stdout
    assert list((cache / "mrrtool" / "numba").rglob("*.nbi"))
    assert _files(root) == before
    # the time that compile took is kept, and said when the kernels compile again
    recorded = json.loads((cache / "mrrtool" / "numba" / "compile-seconds.json").read_text())
    assert recorded.keys() == {"mrrtool.faults.thresholds"} and recorded["mrrtool.faults.thresholds"] > 0
    for compiled in (cache / "mrrtool" / "numba").rglob("*.nb[ic]"):
        compiled.unlink()
    third = _run(root, XDG_CACHE_HOME=str(cache), HOME=str(tmp_path))
    assert third.returncode == 0, third.stderr
    assert (f"compiling the numerical kernels (first run only; took {recorded['mrrtool.faults.thresholds']:g} s "
            "last time on this machine)") in third.stderr



def test_the_cache_setting_holds_while_threads_decorate(monkeypatch):
    """Decorating swaps numba's global cache setting; threads doing it at once (the detector
    builds a kernel per method on first use, with joints in threads) must each see the cache
    folder for the whole decoration, not one another's restored value (which once put a numba
    cache folder into the working directory)."""
    import time
    from concurrent.futures import ThreadPoolExecutor

    from mrrtool import jit

    if jit.CACHE_FOLDER is None:
        return  # nothing is swapped without a writable cache folder
    seen = []

    def slow_njit(**options):  # numba reads the setting more than once while it decorates
        def decorate(function):
            first = jit.numba_config.CACHE_DIR
            time.sleep(0.005)
            seen.append((first, jit.numba_config.CACHE_DIR))
            return function
        return decorate

    monkeypatch.setattr(jit.numba, "njit", slow_njit)
    with ThreadPoolExecutor(4) as pool:
        list(pool.map(lambda i: jit.njit(cache=True)(lambda x: x + i), range(16)))
    assert seen == [(str(jit.CACHE_FOLDER), str(jit.CACHE_FOLDER))] * 16
