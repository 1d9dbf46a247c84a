"""A rosbag2 ``.db3`` opened without rosbags' sqlite3 reader, from its tables and one page scan.

rosbags' sqlite3 reader counts each topic's rows when it opens a file, through a join on
``messages.topic_id``, which rosbag2's schema does not index: sqlite builds a temporary index
over the whole table first (about 0.23 s of a 0.55 s read of a 176 MB file, docs/design.md
"Reading fast and lean"). ``open_db3`` reads the small
tables (``schema``, ``topics``, ``message_definitions``) with the stdlib sqlite3 as rosbags
reads them, and the ``messages`` table once from its pages (``db3_pages.scan``), which gives the
counts, the time span, the rows whose ``topic_id`` names no topic, and where every message lies,
so that each topic's read parses nothing again (``db3_pages.row_batches``). A folder's ``.db3``
files are opened so too, inside rosbags' folder reader (``rosbags_internals.open_db3_with``).

Only a plain rosbag2 store is opened so: a file whose pages the page reader cannot read exactly,
a WAL with pages in it, another table layout, a text encoding other than UTF-8, a schema that
does not parse: ``open_db3`` returns None and rosbags opens the file, as it did before.
"""

from __future__ import annotations

import sqlite3
from collections.abc import Collection, Iterator
from pathlib import Path
from typing import Any

from rosbags.interfaces import Connection, ConnectionExtRosbag2, MessageDefinition, MessageDefinitionFormat
from rosbags.rosbag2 import ReaderError
from rosbags.rosbag2.metadata import parse_qos

from . import db3_pages
from .rosbags_container import plain_rows, read_only
from .rosbags_internals import storages

FORMATS = {"ros2msg": MessageDefinitionFormat.MSG, "ros2idl": MessageDefinitionFormat.IDL}


class Db3File:
    """An opened plain rosbag2 ``.db3``, with what ``RosbagsContainer`` reads of an opened
    ``rosbags.rosbag2.Reader``: ``connections`` (rosbags' ``Connection``), ``message_count``,
    ``start_time``, ``end_time`` (after the last message, as rosbags has it), ``compression_mode``.

    ``rows`` are the scanned rows of its ``messages`` table (``db3_pages.Rows``); ``orphans``
    ``[(topic_id, rows)]`` of the rows whose ``topic_id`` names no topic.
    """

    compression_mode = compression_format = None  # a bare file: rosbag2 compresses only in folders

    def __init__(self, path: Path, connections: list[Connection], rows: db3_pages.Rows) -> None:
        self.path, self.rows = path, rows
        counted = rows.counts()
        self.connections = [c._replace(msgcount=counted.get(c.id, 0), owner=self) for c in connections]
        known = {c.id for c in connections}
        self.orphans = [(int(i), int(n)) for i, n in counted.items() if i not in known]
        self.message_count = rows.total
        span = rows.span()
        self.start_time = span[0] if span else 2**63 - 1
        self.end_time = span[1] + 1 if span else 0

    def messages(self, connections: Collection[Connection] = ()) -> Iterator[tuple[Connection, int, bytes]]:
        """``(connection, log time, data)`` of ``connections`` (all: empty) in log-time order, through
        rosbags' reader (opened for this, the copy of a file's other topics: ``passthrough.py``)."""
        from rosbags.rosbag2 import Reader

        mine = {c.id: c for c in self.connections}
        with Reader(self.path) as reader:
            wanted = {c.id for c in connections} or set(mine)
            for conn, ts, data in reader.messages([c for c in reader.connections if c.id in wanted]):
                yield mine[conn.id], ts, data

    def close(self) -> None:
        """No file is held open between reads; the connections (which name this as their owner)
        are let go, as rosbags' readers do."""
        self.connections.clear()


def open_db3(path: Path) -> Db3File | None:
    """The plain rosbag2 store at ``path`` opened from its tables and pages; None where rosbags
    must open it (see the module docstring)."""
    rows = plain_rows(path)
    if rows is None:
        return None
    con = read_only(path)
    try:
        connections = _connections(con)
    except (sqlite3.Error, ReaderError, KeyError, ValueError, TypeError):
        return None  # rosbags reads it, or says what is wrong, as before
    finally:
        con.close()
    return Db3File(path, connections, rows)


def _connections(con: sqlite3.Connection) -> list[Connection]:
    """The ``topics`` of a rosbag2 file as rosbags' sqlite3 reader makes them (counts 0: the scan
    counts), by its schema version: the ``schema`` table's, else 2 with QoS profiles, else 1."""
    if con.execute("PRAGMA table_info(schema)").fetchall():
        schema = (con.execute("SELECT schema_version FROM schema").fetchone() or (-1,))[0]
    elif any(x[1] == "offered_qos_profiles" for x in con.execute("PRAGMA table_info(topics)")):
        schema = 2
    else:
        schema = 1
    definitions: dict[str, MessageDefinition] = {}
    if schema >= 4:
        for name, encoding, text, _ in con.execute("SELECT topic_type, encoding, encoded_message_definition, "
                                                   "type_description_hash FROM message_definitions ORDER BY id"):
            definitions.setdefault(name, MessageDefinition(FORMATS[encoding], text))
    none = MessageDefinition(MessageDefinitionFormat.NONE, "")
    columns = {4: "serialization_format, offered_qos_profiles, type_description_hash",
               2: "serialization_format, offered_qos_profiles, ''", 1: "serialization_format, '', ''"}
    query = f"SELECT id, name, type, {columns[4 if schema >= 4 else 2 if schema >= 2 else 1]} FROM topics ORDER BY id"
    out: list[Connection] = []
    for cid, topic, msgtype, fmt, qos, digest in con.execute(query):
        out.append(Connection(cid, topic, msgtype, definitions.get(msgtype, none), digest, 0,
                              ConnectionExtRosbag2(fmt, parse_qos(qos) if schema >= 2 else []), None))
    return out


def opened_files(readers: list[Any]) -> dict[Path, Db3File]:
    """``{path: Db3File}`` of the ``.db3`` files behind ``readers`` that were opened from their
    pages: bare ones (``open_db3``), a folder's (``rosbags_internals.open_db3_with``)."""
    out = {}
    for r in readers:
        if isinstance(r, Db3File):
            out[r.path] = r
            continue
        for path, st in storages(r):
            if isinstance(getattr(st, "opened", None), Db3File):
                out[path] = st.opened
    return out
