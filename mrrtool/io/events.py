"""Fault-detection events as an MCAP channel (``detect-faults --events out.mcap``), for Foxglove.

Each event (``{"t", "joint", "event", ...}``, the JSON lines of ``--follow``) becomes one JSON
message on ``EVENT_TOPIC`` whose schema is ``foxglove.Log`` (timestamp, level, message, name,
file, line) with the event's own fields beside, so Foxglove's Log panel lists it and its
timeline places it beside the recorded data: the log time is the recording's (``t0_ns`` plus
``t``). The file is written through ``output.atomic_path``: it appears, complete, when the run
ends (also when a signal stops a ``--follow``), never half-written.
"""

from __future__ import annotations

import contextlib
import json
from collections.abc import Iterator
from pathlib import Path
from typing import IO

from mcap.writer import CompressionType, Writer

from ..output import atomic_path, to_jsonable

EVENT_TOPIC = "/mrrtool/events"
LEVELS = {"alarm": 4, "clear": 2, "isolation": 3}  # foxglove.Log levels: ERROR, INFO, WARNING
#: foxglove.Log's fields (https://docs.foxglove.dev/docs/visualization/message-schemas/log) as a JSON schema
LOG_SCHEMA = {
    "title": "foxglove.Log",
    "type": "object",
    "properties": {
        "timestamp": {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}},
        "level": {"type": "integer", "description": "1 debug, 2 info, 3 warning, 4 error, 5 fatal"},
        "message": {"type": "string"},
        "name": {"type": "string"},
        "file": {"type": "string"},
        "line": {"type": "integer"},
        "t": {"type": "number", "description": "s since the stream's first sample"},
        "joint": {"type": "string"},
        "event": {"type": "string", "enum": ["alarm", "clear", "isolation"]},
    },
}


class EventWriter:
    """Writes events into an open MCAP stream (``add``); ``finish`` writes the summary."""

    def __init__(self, stream: IO[bytes], source: str = ""):
        self.source = source
        self.stream = stream
        self.writer = Writer(stream, chunk_size=16 * 1024, compression=CompressionType.NONE)
        self.writer.start(profile="", library="mrrtool")
        schema = self.writer.register_schema("foxglove.Log", "jsonschema", json.dumps(LOG_SCHEMA).encode())
        self.channel = self.writer.register_channel(EVENT_TOPIC, "json", schema)
        self.count = 0

    def add(self, event: dict, t0_ns: int = 0) -> None:
        """One event (``{"t", "joint", "event", ...}``) of a stream whose ``t`` counts from ``t0_ns``."""
        ns = int(t0_ns) + int(round(float(event["t"]) * 1e9))
        doc = {"timestamp": {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000},
               "level": LEVELS.get(event["event"], 2), "message": _message(event), "name": "mrrtool detect-faults",
               "file": self.source, "line": 0, **to_jsonable(event)}
        self.writer.add_message(self.channel, log_time=ns, data=json.dumps(doc).encode(), publish_time=ns,
                                sequence=self.count)
        self.count += 1

    def finish(self) -> None:
        """Write the summary and footer."""
        self.writer.finish()


def _message(event: dict) -> str:
    what = event["event"]
    if what == "isolation":
        return f"{event['joint']}: fault isolated as {event.get('fault_type', 'unknown')}"
    return f"{event['joint']}: {what}"


@contextlib.contextmanager
def event_file(path: str | Path, inputs: tuple = (), source: str = "") -> Iterator[EventWriter]:
    """An ``EventWriter`` on ``path``, written atomically (``output.atomic_path``) when the block ends."""
    with atomic_path(path, inputs) as tmp, open(tmp, "wb") as stream:
        writer = EventWriter(stream, source)
        yield writer
        writer.finish()
