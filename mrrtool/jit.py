"""One numba policy for every compiled kernel in mrrtool.

``njit`` is numba's, with the caching decided here instead of per kernel:

- The compiled kernels are cached in a user cache folder, ``$NUMBA_CACHE_DIR`` when set, else
  ``$XDG_CACHE_HOME/mrrtool/numba`` (``~/.cache/mrrtool/numba``), never inside the installed package:
  a read-only install works, and nothing is written next to the sources.
- The folder is keyed by a fingerprint of mrrtool's sources (version and modification times), so a
  kernel whose callee in another module changed is rebuilt (numba itself only tracks the file of
  the kernel).
- When no such folder can be created or written, the kernels are compiled on every run instead of
  failing (numba would stop with "cannot cache function ...: no locator available").
- The first compilation of a run is announced on stderr in one line, with the time the same
  kernels (told by the module of the first one) took to compile the last time on this machine, which
  every run that compiles records at exit (``record_compile``, kept beside the cache); a caller
  that compiles ahead (``detect-faults --follow``) announces it itself (``announce``).

Only the modules that hold kernels import this module (it imports numba).
"""

from __future__ import annotations

import atexit
import hashlib
import json
import os
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numba
from numba.core import config, event

from . import __version__

numba_config: Any = config  # numba's settings module has no type information



def _source_fingerprint() -> str:
    package = Path(__file__).resolve().parent
    digest = hashlib.sha256(__version__.encode())
    for source in sorted(package.rglob("*.py")):
        stat = source.stat()
        digest.update(f"{source.relative_to(package)}:{stat.st_mtime_ns}:{stat.st_size}".encode())
    return digest.hexdigest()[:16]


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
    return folder if _writable(folder) else None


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
            previous = numba_config.CACHE_DIR
            numba_config.CACHE_DIR = str(CACHE_FOLDER)
            try:
                return numba.njit(cache=True, **options)(function)
            finally:
                numba_config.CACHE_DIR = previous

    return decorate


def last_compile(what: str) -> float | None:
    """Seconds compiling ``what`` took the last time on this machine (``record_compile``), if known."""
    path = _times_file()
    try:
        last = json.loads(path.read_text()).get(what) if path is not None and path.exists() else None
    except (OSError, ValueError, AttributeError):
        return None
    return float(last) if isinstance(last, int | float) else None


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
        if not module.startswith(__package__ + "."):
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
        if module.startswith(__package__ + ".") and cls.depth:
            cls.depth -= 1
            if cls.depth == 0:
                cls.seconds += time.perf_counter() - cls.started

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
