"""The errors the readers raise beyond ``mrrtool.errors``, and the text helpers of their messages.

Library messages name Python parameters (``topics``, ``robot``, ``sort``), never command-line
flags; the command layer (``mrrtool.commands._common``) adds the flag hint from these types.
"""

from __future__ import annotations

from collections.abc import Iterable

from ..errors import BadInput, MissingSignal


class FormatError(Exception):
    """A container (MCAP / ROS1 bag) could not be parsed by a fast path (a slower one may work)."""


class TopicNotFound(MissingSignal):
    """The topic (or CSV column, or field) that ``topics=`` maps a signal to is not in the file.

    ``spec`` is the mapping value as given (``"TOPIC"`` or ``"TOPIC:FIELD"``), ``problem`` what is
    wrong with it; the message reads ``"<where>: topics <signal>=<spec>: <problem>"``.
    """

    def __init__(self, where: str, signal: str, spec: str, problem: str):
        prefix = f"{where}: " if where else ""
        super().__init__(f"{prefix}topics {signal}={spec}: {problem}", signals=(signal,))
        self.where, self.signal, self.spec, self.problem = where, signal, spec, problem


class NoSignal(MissingSignal):
    """The file holds none of the signals mrrtool reads under the topics it was asked to use."""


class AmbiguousTopic(MissingSignal):
    """A signal's default topic is absent and several topics of a type that carries it exist.

    ``choices``: per group of signals with the same candidates, ``(signals, [(topic, type)])``;
    ``detail`` is the message without the remedy; ``remedy(render)`` the choices, each candidate
    as ``render({signal: topic})`` (the signal's default field applies).
    """

    def __init__(self, where: str, choices: list[tuple[tuple[str, ...], list[tuple[str, str]]]]):
        self.where, self.choices = where, choices
        parts = [f"{', '.join(sigs)}: {len(cands)} topics of a type that carries {'them' if len(sigs) > 1 else 'it'} "
                 f"({', '.join(f'{t} ({k})' for t, k in cands)})" for sigs, cands in choices]
        self.detail = f"{where}: {'; '.join(parts)}"
        super().__init__(f"{self.detail}; {self.remedy(lambda m: f'topics={m}')}",
                         signals=tuple(s for sigs, _ in choices for s in sigs))

    def remedy(self, render) -> str:
        """``"choose one: A or B; ..."`` with each candidate mapping rendered by ``render``."""
        return "; ".join("choose one: " + " or ".join(render(dict.fromkeys(sigs, t)) for t, _ in cands)
                         for sigs, cands in self.choices)


class ProfileTopicMissing(MissingSignal):
    """A profile requires a signal and none of its topics for it is in the file."""


class JointOrderUnknown(BadInput):
    """A topic without joint names (``Float64MultiArray``) was read without a robot model.

    ``detail`` is the message without the remedy (which names the ``robot`` parameter).
    """

    def __init__(self, detail: str):
        super().__init__(f"{detail}; a robot model (robot=) gives the joint order")
        self.detail = detail


class JointCountMismatch(BadInput):
    """JointState messages without joint names carry another number of values than the robot
    model given has joints (their names come from its joints, in order)."""


class UnsortedTimestamps(BadInput):
    """A stream has decreasing or duplicate timestamps and ``sort`` was not asked for.

    ``detail`` is the message without the remedy (which names the ``sort`` parameter).
    """

    def __init__(self, detail: str):
        super().__init__(f"{detail}; sort=True sorts them and drops duplicates")
        self.detail = detail


def one_line(err: BaseException) -> str:
    """``"ErrorType: first line of the message"`` (at most 160 characters of it)."""
    text = str(err).strip().splitlines()
    return f"{type(err).__name__}: {text[0][:160]}" if text else type(err).__name__


def present(names: Iterable[str]) -> str:
    """The topics (or columns) of a file, for a message: ``"/a, /b"`` or ``"none"``."""
    return ", ".join(sorted(names)) or "none"
