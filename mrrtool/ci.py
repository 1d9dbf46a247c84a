"""Results for CI systems: JUnit XML and GitHub Actions annotations, from per-log outcomes.

A ``LogOutcome`` is what one log gave: the analysis' ``--json`` document, or the error that kept
it from being analysed. ``junit_xml`` makes one test suite per log and one test case per joint
(a log without joints in its result: one test case for the log): a joint's alarm (a finding) is a
``<failure>``, an unreadable log an ``<error>``. ``github_annotations`` gives the
``::error file=...,title=...::message`` workflow commands GitHub shows on the run and the file.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any


def _joint_finding(joint: dict) -> str | None:
    """A joint's alarm in a detection result as a failure message; None without one."""
    if not joint.get("alarm"):
        return None
    kind = joint.get("fault_type") or "unknown"
    when = joint.get("first_alarm_s")
    return f"{kind} fault" + (f", first alarm at {when:.3f} s" if isinstance(when, (int, float)) else "")


@dataclass(frozen=True)
class LogOutcome:
    """One log's outcome: ``result`` (the ``--json`` document) or ``error`` (why there is none),
    ``exit_code`` as the command gives it, ``seconds`` of analysis."""

    log: str
    exit_code: int
    result: dict[str, Any] | None = None
    error: str | None = None
    seconds: float = 0.0

    def cases(self) -> list[tuple[str, str | None]]:
        """(test case name, failure message or None) per joint of the result; [(log, None)] without joints."""
        joints = (self.result or {}).get("joints")
        if isinstance(joints, list) and all(isinstance(j, dict) and "name" in j for j in joints) and joints:
            return [(str(j["name"]), _joint_finding(j)) for j in joints]
        return [(self.log, None)]


def junit_xml(outcomes: Sequence[LogOutcome], name: str) -> str:
    """The JUnit XML text (``<testsuites>``, one ``<testsuite>`` per log) of ``outcomes``.

    ``name`` is the analysis (``detect-faults``); each test case's ``classname`` is
    ``NAME.LOG`` so CI front ends group the joints under their log.
    """
    import xml.etree.ElementTree as ET

    root = ET.Element("testsuites", name=f"mrrtool {name}")
    totals = {"tests": 0, "failures": 0, "errors": 0}
    for o in outcomes:
        suite = ET.SubElement(root, "testsuite", name=o.log, time=f"{o.seconds:.3f}")
        counts = {"tests": 0, "failures": 0, "errors": 0}
        if o.error is not None:
            case = ET.SubElement(suite, "testcase", name=o.log, classname=f"{name}.{o.log}", time=f"{o.seconds:.3f}")
            ET.SubElement(case, "error", message=o.error, type=f"exit {o.exit_code}").text = o.error
            counts["tests"], counts["errors"] = 1, 1
        else:
            for case_name, failure in o.cases():
                case = ET.SubElement(suite, "testcase", name=case_name, classname=f"{name}.{o.log}", time="0")
                counts["tests"] += 1
                if failure is not None:
                    ET.SubElement(case, "failure", message=failure, type="finding").text = f"{o.log}: {case_name}: {failure}"
                    counts["failures"] += 1
        for key, value in counts.items():
            suite.set(key, str(value))
            totals[key] += value
    for key, value in totals.items():
        root.set(key, str(value))
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _escape(text: str, property_value: bool = False) -> str:
    """A workflow command's data (``%``, CR, LF escaped) or property value (also ``:`` and ``,``)."""
    out = text.replace("%", "%25").replace("\r", "%0D").replace("\n", "%0A")
    return out.replace(":", "%3A").replace(",", "%2C") if property_value else out


def github_annotations(outcomes: Iterable[LogOutcome], name: str) -> list[str]:
    """``::error file=LOG,title=...::message`` lines: one per joint with a finding, one per log
    that could not be analysed (GitHub Actions workflow commands)."""
    lines = []
    for o in outcomes:
        if o.error is not None:
            found = [(f"mrrtool {name}: not analysed (exit {o.exit_code})", o.error)]
        else:
            found = [(f"mrrtool {name}: {case}", failure) for case, failure in o.cases() if failure is not None]
        for title, message in found:
            lines.append(f"::error file={_escape(o.log, True)},title={_escape(title, True)}::{_escape(message)}")
    return lines
