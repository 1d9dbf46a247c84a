"""The numba policy (mrrtool/jit.py) on a read-only install: caches in the user cache folder or
compiles on every run, never fails and never writes next to the sources."""

from __future__ import annotations

import json
import os
import shutil
import stat
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

import mrrtool

# a real kernel of the detector, small enough to compile in a second or two
PROBE = """\
import numpy as np, mrrtool
from mrrtool.faults.thresholds import innovation
print(mrrtool.__file__)
print(repr(float(innovation(np.array([0.0, 1.0, 3.0]), 0.001, 50.0, 2.0)[2])))
"""


def _read_only_install(tmp_path: Path, name: str = "site") -> Path:
    """A copy of the package with every write permission removed; its parent folder."""
    root = tmp_path / name
    shutil.copytree(Path(mrrtool.__file__).parent, root / "mrrtool",
                    ignore=shutil.ignore_patterns("__pycache__"))
    for path in [*root.rglob("*"), root]:
        mode = path.stat().st_mode
        path.chmod(mode & ~(stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH))
    return root


def _files(root: Path) -> set[Path]:
    return {p for p in root.rglob("*")}


def _run(root: Path, probe: str = PROBE, **env: str) -> subprocess.CompletedProcess:
    environment = {k: v for k, v in os.environ.items()
                   if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME", "PYTHONDONTWRITEBYTECODE")}
    environment.update(env, PYTHONDONTWRITEBYTECODE="1")
    return subprocess.run([sys.executable, "-c", probe], cwd=root, env=environment,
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
    from concurrent.futures import ThreadPoolExecutor

    from mrrtool import jit

    if jit.CACHE_FOLDER is None:
        return  # nothing is swapped without a writable cache folder
    seen = []

    def settings():
        return jit.numba_config.CACHE_DIR, jit.numba_config.CACHE_LOCATOR_CLASSES

    def slow_njit(**options):  # numba reads the setting more than once while it decorates
        def decorate(function):
            first = settings()
            time.sleep(0.005)
            seen.append((first, settings()))
            return SimpleNamespace(py_func=function, compile=None, overloads={})
        return decorate

    before = settings()
    monkeypatch.setattr(jit.numba, "njit", slow_njit)
    with ThreadPoolExecutor(4) as pool:
        list(pool.map(lambda i: jit.njit(cache=True)(lambda x: x + i), range(16)))
    during = (str(jit.CACHE_FOLDER), "mrrtool.jit._PackageLocator")
    assert seen == [(during, during)] * 16
    assert settings() == before


def test_copies_of_the_same_sources_share_the_cache(tmp_path):
    """The cache folder is keyed by the sources' contents, not their paths or times: a second copy
    of the package elsewhere, its files written later, loads the kernels the first compiled; a
    copy with one source changed compiles anew."""
    cache = str(tmp_path / "cache")
    first_root = _read_only_install(tmp_path, "clone-a")
    first = _run(first_root, NUMBA_CACHE_DIR=cache)
    assert first.returncode == 0, first.stderr
    assert "compiling" in first.stderr
    second_root = tmp_path / "clone-b"
    shutil.copytree(first_root, second_root)  # the same sources, elsewhere, written at another time
    for source in (second_root / "mrrtool").rglob("*.py"):
        os.utime(source, (1e9, 1e9))
    second = _run(second_root, NUMBA_CACHE_DIR=cache)
    assert second.returncode == 0, second.stderr
    assert "compiling" not in second.stderr
    assert second.stdout.splitlines()[1] == first.stdout.splitlines()[1]
    edited = tmp_path / "clone-c"
    shutil.copytree(second_root, edited)
    (edited / "mrrtool" / "faults" / "filters.py").chmod(0o644)
    with open(edited / "mrrtool" / "faults" / "filters.py", "a") as source:
        source.write("# an edit\n")
    third = _run(edited, NUMBA_CACHE_DIR=cache)
    assert third.returncode == 0, third.stderr
    assert "compiling" in third.stderr
    assert len([p for p in Path(cache).iterdir() if p.is_dir()]) == 2


# waits until the other process is ready too, then calls the kernel (compiling it)
AT_ONCE = """\
import sys, time, pathlib, numpy as np
from mrrtool.faults.thresholds import innovation
ready = pathlib.Path(sys.argv[1])
(ready / sys.argv[2]).touch()
while len(list(ready.iterdir())) < 2:
    time.sleep(0.001)
print(repr(float(innovation(np.array([0.0, 1.0, 3.0]), 0.001, 50.0, 2.0)[2])))
"""


def test_processes_compiling_a_kernel_at_once_compile_it_once(tmp_path):
    """Two processes call the same uncompiled kernel at the same moment with one cache folder:
    one compiles it, the other waits for it and loads it, with the same result."""
    ready = tmp_path / "ready"
    ready.mkdir()
    environment = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    runs = [subprocess.Popen([sys.executable, "-c", AT_ONCE, str(ready), name], env=environment, text=True,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE) for name in ("a", "b")]
    results = [run.communicate(timeout=600) for run in runs]
    assert [run.returncode for run in runs] == [0, 0], results
    assert sorted("compiling the numerical kernels" in err for _, err in results) == [False, True], results
    assert results[0][0] == results[1][0] != ""


IMPORT_ONLY = "import mrrtool.jit as jit; print(jit.CACHE_FOLDER)"
DAY = 86400.0


def _folders(base: Path, ages_s: dict[str, float]) -> None:
    """Fingerprint-like folders below ``base``, each holding a file, last used ``ages_s`` ago."""
    now = time.time()
    for name, age in ages_s.items():
        (base / name).mkdir(parents=True)
        (base / name / "kernel.nbi").write_text("")
        os.utime(base / name, (now - age, now - age))


def _run_in(base: Path) -> Path:
    result = _run(Path(mrrtool.__file__).parent.parent, IMPORT_ONLY, NUMBA_CACHE_DIR=str(base))
    assert result.returncode == 0, result.stderr
    return Path(result.stdout.strip())


def test_a_new_cache_folder_removes_old_ones(tmp_path):
    """A new fingerprint folder keeps the :data:`KEEP_FOLDERS` most recently used ones (itself
    included) and none unused for :data:`KEEP_DAYS`; it leaves everything that is not a
    fingerprint folder, and follows no link."""
    from mrrtool import jit

    base = tmp_path / "numba"
    recent = {f"{i:016x}": i * DAY for i in range(1, 10)}  # used 1 to 9 days ago
    stale = {"00000000000000aa": (jit.KEEP_DAYS + 1) * DAY}
    _folders(base, recent | stale)
    elsewhere = tmp_path / "elsewhere"
    _folders(elsewhere, {"keep": 0.0})
    (base / "00000000000000bb").symlink_to(elsewhere / "keep")
    _folders(base, {"other_project_3f2a": 30 * DAY})
    os.utime(base / "00000000000000bb", (time.time() - 30 * DAY,) * 2, follow_symlinks=False)
    current = _run_in(base)
    kept = sorted(recent)[: jit.KEEP_FOLDERS - 1]
    assert {p.name for p in base.iterdir()} == {current.name, *kept, "00000000000000bb", "other_project_3f2a"}
    assert (elsewhere / "keep" / "kernel.nbi").exists()

    # a folder already there: nothing is removed, and the folder is marked used
    _folders(base, {"00000000000000cc": 100 * DAY})
    os.utime(current, (time.time() - 100 * DAY,) * 2)
    assert _run_in(base) == current
    assert (base / "00000000000000cc").is_dir()
    assert time.time() - current.stat().st_mtime < 600


def test_folders_in_use_are_never_removed(tmp_path):
    """More than :data:`KEEP_FOLDERS` folders used within :data:`IN_USE_S` all stay (other
    processes may be using them); older ones beyond the count go."""
    from mrrtool import jit

    base = tmp_path / "numba"
    busy = {f"{i:016x}": i * 60.0 for i in range(1, jit.KEEP_FOLDERS + 3)}
    old = {"00000000000000aa": 2 * DAY, "00000000000000ab": 3 * DAY}
    _folders(base, busy | old)
    current = _run_in(base)
    assert {p.name for p in base.iterdir()} == {current.name, *busy}
