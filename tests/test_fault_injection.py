"""The quick subset of the fault-injection script (tests/fault_injection/run.py) ends without an
internal error, a traceback or a hang (its other findings are its report's, not this test's)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parent / "fault_injection" / "run.py"


@pytest.mark.slow
def test_the_quick_fault_injection_has_no_internal_error_traceback_or_hang():
    done = subprocess.run([sys.executable, str(SCRIPT), "--quick", "--timeout", "120"], capture_output=True, text=True,
                          timeout=1800)
    summary = done.stdout.strip().splitlines()[-1]
    found = re.fullmatch(r"cases (\d+), exit-70 (\d+), tracebacks (\d+), silent-wrong (\d+), hangs (\d+), "
                         r"changed-inputs (\d+), leftovers (\d+)", summary)
    assert found, done.stdout + done.stderr
    cases, exit70, tracebacks, _, hangs, changed, leftovers = map(int, found.groups())
    assert cases >= 20, summary
    assert (exit70, tracebacks, hangs, changed, leftovers) == (0, 0, 0, 0, 0), done.stdout
