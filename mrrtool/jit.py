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
- The first compilation of a run is announced on stderr in one line, with its usual duration; a
  caller that compiles ahead (``detect-faults --follow``) announces it itself (``announce``) with
  the duration measured the last time on this machine (``record_compile``, kept beside the cache).

Only the modules that hold kernels import this module (it imports numba).
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import tempfile
import threading
from pathlib import Path
from typing import Any

import numba
from numba.core import config, event

from . import __version__

numba_config: Any = config  # numba's settings module has no type information

#: measured on a 2-core machine: compiling every kernel of one command, cold
FIRST_COMPILE_NOTE = "compiling the numerical kernels (first run only, usually 5-15 s)"
NO_CACHE_NOTE = "compiling the numerical kernels (no writable cache folder: on every run, usually 5-15 s)"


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
        path.write_text(json.dumps(times))
    except (OSError, ValueError, TypeError, AttributeError):
        pass


def announce(what: str, usual_s: float) -> None:
    """Say on stderr, once per process, that the kernels of ``what`` compile now, and for about how
    long: the last measured time on this machine, else ``usual_s``."""
    path = _times_file()
    try:
        last = json.loads(path.read_text()).get(what) if path is not None and path.exists() else None
    except (OSError, ValueError, AttributeError):
        last = None
    how_long = f"took {last:g} s last time on this machine" if isinstance(last, int | float) else f"about {usual_s:g} s"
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


class _CompileNotice(event.Listener):
    """Says once per process, before the first of mrrtool's kernels compiles, that it does."""

    announced = False

    def on_start(self, event_):
        dispatcher = event_.data.get("dispatcher")
        module = getattr(getattr(dispatcher, "py_func", None), "__module__", "") or ""
        if not module.startswith(__package__ + "."):
            return
        self.say(FIRST_COMPILE_NOTE if CACHE_FOLDER is not None else NO_CACHE_NOTE)

    @classmethod
    def say(cls, note: str) -> None:
        if cls.announced:
            return
        cls.announced = True
        try:
            print(f"mrrtool: {note}", file=sys.stderr, flush=True)
        except (OSError, ValueError):  # stderr closed: the note is not worth failing for
            pass

    def on_end(self, event_):
        pass


event.register("numba:compile", _CompileNotice())
