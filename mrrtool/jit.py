"""One numba policy for every compiled kernel in mrrtool.

``njit`` is numba's, with the caching decided here instead of per kernel:

- The compiled kernels are cached in a user cache folder, ``$NUMBA_CACHE_DIR`` when set, else
  ``$XDG_CACHE_HOME/mrrtool/numba`` (``~/.cache/mrrtool/numba``), never inside the installed package:
  a read-only install works, and nothing is written next to the sources.
- The folder is keyed by a fingerprint of mrrtool's sources (their contents, with mrrtool's, numba's
  and Python's versions), so a kernel whose callee in another module changed is rebuilt (numba
  itself only tracks the file of the kernel), and inside it each module's kernels are kept under
  the module's folder in the package (``mrrtool/faults``), not under a hash of its absolute path
  as numba does: every copy of the same sources (a fresh clone, CI's copy of the checkout, a
  reinstall) uses the compiled kernels of the others.
- The folders do not pile up: using a folder marks it (its modification time is set when a
  process imports a kernel module and after each compilation), and when a process creates a new
  folder it removes the sibling fingerprint folders unused for :data:`KEEP_DAYS` days and all but
  the :data:`KEEP_FOLDERS` most recently used, never one used in the last :data:`IN_USE_S`
  seconds (another process may be loading or writing it; should one be removed under a process
  that runs longer, numba makes it again when that process saves a kernel, and a kernel not yet
  loaded is compiled). Best effort: a folder that cannot be removed is left.
- A kernel compiles once among the processes that share the folder (the pool of ``batch --jobs``,
  test workers, several commands started together): a process about to compile one waits while
  another compiles it (a lock file beside it, at most :data:`LOCK_WAIT_S`), then loads what that
  one saved.
- When no such folder can be created or written, the kernels are compiled on every run instead of
  failing (numba would stop with "cannot cache function ...: no locator available").
- The first compilation of a run is announced on stderr in one line, with the time the same
  kernels (told by the module of the first one) took to compile the last time on this machine, which
  every run that compiles records at exit (``record_compile``, kept beside the cache); a caller
  that compiles ahead (``detect-faults --follow``) announces it itself (``announce``).

- A kernel is compiled once per mix of its arguments' types, and numba tells a read-only array
  from a writable one: the callers pass a kernel's input arrays through :func:`inputs` (read-only
  views, float64), so a log's read-only arrays and arrays made on the way give one compiled version.

Only the modules that hold kernels, and the functions that call them, import this module (it
imports numba).
"""

from __future__ import annotations

import atexit
import contextlib
import hashlib
import json
import os
import shutil
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numba
import numpy as np
from numba.core import caching, config, event, sigutils
from numba.core.compiler_lock import global_compiler_lock

from . import __version__

numba_config: Any = config  # numba's settings module has no type information
PACKAGE = Path(__file__).resolve().parent
KEEP_DAYS = 14  # a fingerprint folder unused for this long is removed ...
KEEP_FOLDERS = 8  # ... and so are all but this many most recently used (up to about 7 MB each)
IN_USE_S = 3600  # ... but never one used this recently
LOCK_WAIT_S = 600  # the longest a process waits for another compiling the same kernel


def _source_fingerprint() -> str:
    versions = f"{__version__}:{numba.__version__}:{sys.version_info[0]}.{sys.version_info[1]}"
    digest = hashlib.sha256(versions.encode())
    for source in sorted(PACKAGE.rglob("*.py")):
        digest.update(f"{source.relative_to(PACKAGE)}:".encode())
        digest.update(hashlib.sha256(source.read_bytes()).digest())
    return digest.hexdigest()[:16]


def _is_fingerprint(name: str) -> bool:
    return len(name) == 16 and all(c in "0123456789abcdef" for c in name)


def _prune(folder: Path) -> None:
    """Remove the fingerprint folders beside ``folder`` that :data:`KEEP_DAYS` and
    :data:`KEEP_FOLDERS` let go, except any used in the last :data:`IN_USE_S` seconds."""
    now = time.time()
    try:
        siblings = [(entry.stat(follow_symlinks=False).st_mtime, entry.path)
                    for entry in os.scandir(folder.parent)
                    if _is_fingerprint(entry.name) and entry.is_dir(follow_symlinks=False)
                    and entry.name != folder.name]
    except OSError:
        return
    for rank, (used, path) in enumerate(sorted(siblings, reverse=True), start=1):  # 0 is ``folder``
        idle = now - used
        if idle > IN_USE_S and (rank >= KEEP_FOLDERS or idle > KEEP_DAYS * 86400):
            shutil.rmtree(path, ignore_errors=True)


def _mark_used(folder: Path | None) -> None:
    """Mark ``folder`` used now (its modification time), so that no other process removes it."""
    if folder is not None:
        try:
            os.utime(folder)
        except OSError:
            pass


def _writable(folder: Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError:
        return False
    return True


def cache_folder() -> Path | None:
    """The folder numba caches mrrtool's kernels in, or None when no writable one exists."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        base = Path(os.environ["NUMBA_CACHE_DIR"])
    else:
        xdg = os.environ.get("XDG_CACHE_HOME")
        base = (Path(xdg) if xdg else Path.home() / ".cache") / "mrrtool" / "numba"
    folder = base / _source_fingerprint()
    created = not folder.is_dir()
    if not _writable(folder):
        return None
    if created:
        _prune(folder)
    else:
        _mark_used(folder)
    return folder


# older numba names it with an underscore and may have no setting to choose a locator: there the
# kernels are filed under a hash of their folder's path, as numba does, and only same-path copies share
_UserFolderLocator: Any = vars(caching).get("UserProvidedCacheLocator") or vars(caching)["_UserProvidedCacheLocator"]


class _PackageLocator(_UserFolderLocator):
    """numba's locator for a given cache folder, keeping a kernel under its module's folder in the
    package (``mrrtool/faults``) instead of a hash of that folder's absolute path."""

    @classmethod
    def get_suitable_cache_subpath(cls, py_file):
        try:
            return str(Path(py_file).resolve().parent.relative_to(PACKAGE.parent))
        except ValueError:  # not one of mrrtool's sources
            return super().get_suitable_cache_subpath(py_file)


CACHE_FOLDER = cache_folder()
_DECORATING = threading.Lock()
COMPILE_TIMES = "compile-seconds.json"  # {what: seconds}, beside the fingerprinted folders


def is_cached(kernel) -> bool:
    """Whether ``kernel`` (an ``njit`` function) has a compiled version in :data:`CACHE_FOLDER`."""
    if CACHE_FOLDER is None:
        return False
    name = f"{kernel.py_func.__module__.rsplit('.', 1)[-1]}.{kernel.py_func.__qualname__}-"
    return any(CACHE_FOLDER.rglob(f"{name}*.nbi"))


def _times_file() -> Path | None:
    return CACHE_FOLDER.parent / COMPILE_TIMES if CACHE_FOLDER is not None else None


def record_compile(what: str, seconds: float) -> None:
    """Keep how long compiling ``what`` took, for the next announcement (best effort)."""
    path = _times_file()
    if path is None:
        return
    try:
        times = json.loads(path.read_text()) if path.exists() else {}
        times[what] = round(seconds, 1)
        fresh = path.with_name(f".{path.name}.{os.getpid()}")  # replaced whole: readers never see half
        fresh.write_text(json.dumps(times))
        os.replace(fresh, path)
    except (OSError, ValueError, TypeError, AttributeError):
        pass


@contextlib.contextmanager
def _file_lock(path: Path):
    """Hold an exclusive lock on ``path`` (``flock``; released when the process ends, however it
    ends), waiting at most :data:`LOCK_WAIT_S`; without one (no ``fcntl``, an error), go on."""
    try:
        import fcntl

        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except (ImportError, OSError):
        yield
        return
    try:
        deadline = time.monotonic() + LOCK_WAIT_S
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() > deadline:
                    break
                time.sleep(0.05)
            except OSError:
                break
        yield
    finally:
        os.close(fd)


def _compiled_once(dispatcher, folder: Path):
    """``dispatcher`` with each compilation under a lock file in ``folder``: another process
    compiling the same kernel is waited for, and numba then loads what it saved from the cache."""
    compile_here = dispatcher.compile
    lock = folder / f"{dispatcher.py_func.__module__}.{dispatcher.py_func.__qualname__}.lock"

    def compile(sig):
        args, _ = sigutils.normalize_signature(sig)
        if tuple(args) in dispatcher.overloads:  # compiled or loaded in this process already
            return compile_here(sig)
        # numba's lock (per process, re-entrant) before the file's: the other way round, a thread
        # holding a callee's file could wait for numba's lock held by a thread that needs that file
        with global_compiler_lock, _file_lock(lock):
            return compile_here(sig)

    dispatcher.compile = compile  # numba calls it through the instance, for callees too
    return dispatcher


def announce(what: str, usual_s: float) -> None:
    """Say on stderr, once per process, that the kernels of ``what`` compile now, and for about how
    long: the last measured time on this machine, else ``usual_s``."""
    last = last_compile(what)
    how_long = f"took {last:g} s last time on this machine" if last is not None else f"about {usual_s:g} s"
    where = "first run only" if CACHE_FOLDER is not None else "no writable cache folder: on every run"
    _CompileNotice.say(f"compiling the numerical kernels of {what} ({where}; {how_long})")


def njit(*args, cache: bool = True, **options):
    """numba's ``njit``; ``cache`` means "cache in :data:`CACHE_FOLDER`", when there is one."""
    if args and callable(args[0]):
        return njit(cache=cache, **options)(args[0])

    def decorate(function):
        if not (cache and CACHE_FOLDER is not None):
            return numba.njit(cache=False, **options)(function)
        # numba picks its cache locator from its global setting while decorating; kernels built at
        # run time (``faults.joint_pass``) may be decorated in several threads at once
        with _DECORATING:
            previous = numba_config.CACHE_DIR, numba_config.CACHE_LOCATOR_CLASSES
            numba_config.CACHE_DIR = str(CACHE_FOLDER)
            numba_config.CACHE_LOCATOR_CLASSES = f"{__name__}.{_PackageLocator.__name__}"
            try:
                return _compiled_once(numba.njit(cache=True, **options)(function), CACHE_FOLDER)
            finally:
                numba_config.CACHE_DIR, numba_config.CACHE_LOCATOR_CLASSES = previous

    return decorate


@njit
def _started(x):
    return x


def inputs(*arrays) -> tuple[np.ndarray, ...]:
    """Read-only float64 views of ``arrays`` (copies only of another dtype), for a kernel's inputs.

    numba compiles a kernel again for each new mix of argument types, and a read-only array (a
    log's) is another type than a writable one (made by the caller): passing every input through
    here gives each kernel one compiled version. Outputs and state stay writable; the layout is
    kept (a strided column stays a view).
    """
    views = []
    for array in arrays:
        view = np.asarray(array, dtype=np.float64).view()
        view.flags.writeable = False
        views.append(view)
    return tuple(views)


def start() -> None:
    """Start numba now rather than at the first kernel: its registries load at the first call of
    any kernel (about half a second, once per process), here one tiny cached one. For a command
    that runs kernels after its read, so that the read can take compiled code too (a CSV's
    parser: ``io.csv_blocks.compiled_code_runs``). Not announced (``_CompileNotice``)."""
    _started(0.0)


def last_compile(what: str) -> float | None:
    """Seconds compiling ``what`` took the last time on this machine (``record_compile``), if known."""
    path = _times_file()
    try:
        last = json.loads(path.read_text()).get(what) if path is not None and path.exists() else None
    except (OSError, ValueError, AttributeError):
        return None
    return float(last) if isinstance(last, int | float) else None


def _announced_module(module: str) -> bool:
    """Whether compiling a kernel of ``module`` is announced and timed: mrrtool's, but for ``start``'s."""
    return module.startswith(__package__ + ".") and module != __name__


class _CompileNotice(event.Listener):
    """Says once per process, before the first of mrrtool's kernels compiles, that it does (with the
    time those kernels took last time), and adds up the time spent compiling them, recorded at exit
    under the module of that first kernel."""

    announced = False
    what: str | None = None  # the module of the first mrrtool kernel compiled in this process
    depth = 0  # compilations in progress (a kernel compiles its callees inside its own)
    started = 0.0
    seconds = 0.0

    def on_start(self, event_):
        dispatcher = event_.data.get("dispatcher")
        module = getattr(getattr(dispatcher, "py_func", None), "__module__", "") or ""
        if not _announced_module(module):
            return
        cls = type(self)
        if cls.depth == 0:
            cls.started = time.perf_counter()
        cls.depth += 1
        if cls.what is None:
            cls.what = module
            atexit.register(cls.record)
            last = last_compile(module)
            how_long = f"took {last:g} s last time on this machine" if last is not None else "a few seconds"
            where = "first run only" if CACHE_FOLDER is not None else "no writable cache folder: on every run"
            self.say(f"compiling the numerical kernels ({where}; {how_long})")

    def on_end(self, event_):
        dispatcher = event_.data.get("dispatcher")
        module = getattr(getattr(dispatcher, "py_func", None), "__module__", "") or ""
        cls = type(self)
        if _announced_module(module) and cls.depth:
            cls.depth -= 1
            if cls.depth == 0:
                cls.seconds += time.perf_counter() - cls.started
                _mark_used(CACHE_FOLDER)

    @classmethod
    def record(cls) -> None:
        if cls.what is not None and cls.seconds > 0:
            record_compile(cls.what, cls.seconds)

    @classmethod
    def say(cls, note: str) -> None:
        if cls.announced:
            return
        cls.announced = True
        try:
            print(f"mrrtool: {note}", file=sys.stderr, flush=True)
        except (OSError, ValueError):  # stderr closed: the note is not worth failing for
            pass


event.register("numba:compile", _CompileNotice())
