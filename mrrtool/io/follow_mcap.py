"""Records of an MCAP file or a ROS1 bag while a recorder writes it (``detect-faults --follow``).

A recorder appends records and writes the index and summary only when it closes the file, so
neither reader looks for them: ``McapRecords`` walks the MCAP records (length-prefixed: opcode,
u64 length, content) from the magic on, ``BagRecords`` the bag's (u32 header length, header, u32
data length, data) — each record, or chunk, once its last byte is in the file. A chunk is
decompressed within the uncompressed size it declares. ``poll`` returns what arrived since the
last call as ``follow_messages.Channel`` s and ``Messages``; ``closed`` is set when the recorder
has finished the file (MCAP: the data-end or footer record; bag: the index section after the
chunks).

A ROS1 recorder (``rosbag record``) writes a chunk's header with sizes 0 and fills them in when
the chunk is complete, so an open chunk is waited for.
"""

from __future__ import annotations

import bz2
import struct
from collections.abc import Callable
from typing import Any

import lz4.frame
import zstandard
from rosbags.typesys.msg import normalize_msgtype

from ..errors import BadInput
from .follow_messages import Channel, Messages, add_message
from .growing import GrowingFile
from .thirdparty import DECOMPRESS_ERRORS
from .typestore import ros1_decoder, ros2_decoder

MCAP_MAGIC = b"\x89MCAP0\r\n"
BAG_MAGIC = b"#ROSBAG V2.0\n"
MAX_RECORD = 1 << 31  # bytes: a record (or chunk) longer than this is refused
MAX_RATIO = 1000  # a chunk's declared uncompressed size may be at most this many times its compressed size
SCHEMA_FORMATS = {"ros2msg": "MSG", "ros2idl": "IDL"}


def decompress(data: bytes, compression: str, size: int, where: str) -> bytes:
    """A chunk's records: ``data`` decompressed to at most ``size`` bytes (its declared size)."""
    if compression in ("", "none"):
        return data
    if size > MAX_RATIO * max(len(data), 1) or size > MAX_RECORD:
        raise BadInput(f"{where}: declares {size} uncompressed bytes from {len(data)}: not a chunk of a recording")
    try:
        if compression == "zstd":
            out = zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
        elif compression == "lz4":
            out = lz4.frame.LZ4FrameDecompressor().decompress(data, max_length=size + 1)
        elif compression == "bz2":
            out = bz2.BZ2Decompressor().decompress(data, max_length=size + 1)
        else:
            raise BadInput(f"{where}: unsupported chunk compression {compression!r}")
    except DECOMPRESS_ERRORS as err:
        raise BadInput(f"{where}: cannot decompress ({compression}): {err}") from None
    if len(out) != size:
        raise BadInput(f"{where}: {len(out)} bytes after decompression, {size} declared: the file is damaged")
    return out


class _Cursor:
    """Little-endian fields from ``buf``, in order."""

    def __init__(self, buf: bytes, pos: int = 0):
        self.buf, self.pos = buf, pos

    def take(self, fmt: str) -> Any:
        value = struct.unpack_from("<" + fmt, self.buf, self.pos)[0]
        self.pos += struct.calcsize("<" + fmt)
        return value

    def bytes_(self, n: int) -> bytes:
        out = self.buf[self.pos : self.pos + n]
        self.pos += n
        return out

    def string(self) -> str:
        return self.bytes_(self.take("I")).decode("utf-8", errors="replace")


class _GrowingRecords:
    """What the two followers share: the file, the read position past its magic, closed or not."""

    MAGIC = b""
    NOT_IT = ""  # what the refusal says when the file does not start with ``MAGIC``

    def __init__(self, file: GrowingFile):
        self.file = file
        self.pos = 0
        self.closed = False
        self.batches: dict[Any, Messages] = {}

    def _past_magic(self, size: int) -> bool:
        """Whether the read position is past the file's magic (checked once it has landed)."""
        if self.pos == 0:
            if size < len(self.MAGIC):
                return False
            if self.file.read_at(0, len(self.MAGIC)) != self.MAGIC:
                raise BadInput(f"{self.file.path}: {self.NOT_IT}")
            self.pos = len(self.MAGIC)
        return True


class McapRecords(_GrowingRecords):
    """The channels and messages of a growing MCAP file (module docstring)."""

    MAGIC = MCAP_MAGIC
    NOT_IT = "not an MCAP file (no MCAP magic)"

    def __init__(self, file: GrowingFile):
        super().__init__(file)
        self.schemas: dict[int, tuple[str, str, str]] = {}  # id -> (name, encoding, definition)

    def poll(self) -> list[Channel | Messages]:
        """What the file gained since the last call (complete records only)."""
        out: list[Channel | Messages] = []
        self.batches = {}
        size = self.file.size()
        if not self._past_magic(size):
            return out
        while not self.closed and self.pos + 9 <= size:
            op, length = struct.unpack("<BQ", self.file.read_at(self.pos, 9))
            if length > MAX_RECORD:
                raise BadInput(f"{self.file.path}: record at byte {self.pos} declares {length} bytes: the file is damaged")
            if self.pos + 9 + length > size:
                break
            content = self.file.read_at(self.pos + 9, length)
            where = f"{self.file.path}: record at byte {self.pos}"
            try:
                self._record(op, content, out, where)
            except (struct.error, IndexError) as err:
                raise BadInput(f"{where}: cannot be parsed ({err}): the file is damaged") from None
            self.pos += 9 + length
            self.file.offset = self.pos
        return out

    def _record(self, op: int, content: bytes, out: list, where: str) -> None:
        if op == 0x06:  # chunk
            c = _Cursor(content, 16)
            size = c.take("Q")
            c.take("I")  # the CRC of the records: the reader of the finished file checks it
            compression = c.string()
            records = decompress(c.bytes_(c.take("Q")), compression, size, f"{where} (chunk)")
            pos = 0
            while pos + 9 <= len(records):
                inner, n = struct.unpack_from("<BQ", records, pos)
                self._record(inner, records[pos + 9 : pos + 9 + n], out, where)
                pos += 9 + n
        elif op == 0x05:  # message
            c = _Cursor(content)
            key = c.take("H")
            c.take("I")
            log_ns = c.take("Q")
            add_message(out, self.batches, key, log_ns, content[22:])
        elif op == 0x03:  # schema
            c = _Cursor(content)
            sid = c.take("H")
            name, encoding = c.string(), c.string()
            self.schemas[sid] = (name, encoding, c.bytes_(c.take("I")).decode("utf-8", errors="replace"))
        elif op == 0x04:  # channel
            c = _Cursor(content)
            key, sid = c.take("H"), c.take("H")
            topic, encoding = c.string(), c.string()
            name, schema_encoding, definition = self.schemas.get(sid, ("", "", ""))
            if encoding == "cdr" and name:
                decoder = ros2_decoder(name, SCHEMA_FORMATS.get(schema_encoding, ""), definition)
                out.append(Channel.of(key, topic, name, "cdr", decoder.deserialize))
        elif op in (0x0F, 0x02):  # data end, footer: the recorder closed the file
            self.closed = True


def _fields(header: bytes) -> dict[str, bytes]:
    """The ``name=value`` fields of a bag record header."""
    out, c = {}, _Cursor(header)
    while c.pos + 4 <= len(header):
        name, _, value = c.bytes_(c.take("I")).partition(b"=")
        out[name.decode("latin-1")] = value
    return out


class BagRecords(_GrowingRecords):
    """The connections and messages of a ROS1 bag (v2.0) being recorded (module docstring)."""

    MAGIC = BAG_MAGIC
    NOT_IT = "not a ROS1 bag v2.0 (no #ROSBAG V2.0 line)"

    def __init__(self, file: GrowingFile):
        super().__init__(file)
        self.decoders: dict[int, Callable[[bytes], Any] | None] = {}

    def poll(self) -> list[Channel | Messages]:
        """What the file gained since the last call (complete records and chunks only)."""
        out: list[Channel | Messages] = []
        self.batches = {}
        size = self.file.size()
        if not self._past_magic(size):
            return out
        while not self.closed and self.pos + 4 <= size:
            record = self._complete(self.pos, size)
            if record is None:
                break
            header, data, end = record
            try:
                self._record(_fields(header), data, out, f"{self.file.path}: record at byte {self.pos}")
            except (struct.error, KeyError, IndexError) as err:
                raise BadInput(f"{self.file.path}: record at byte {self.pos} cannot be parsed ({err}): "
                               "the file is damaged") from None
            self.pos = end
            self.file.offset = self.pos
        return out

    def _complete(self, pos: int, size: int) -> tuple[bytes, bytes, int] | None:
        """(header, data, end) of the record at ``pos`` when all of it is in the file."""
        hlen = struct.unpack("<I", self.file.read_at(pos, 4))[0]
        if hlen > MAX_RECORD:
            raise BadInput(f"{self.file.path}: record at byte {pos} declares a {hlen}-byte header: the file is damaged")
        if pos + 8 + hlen > size:
            return None
        header = self.file.read_at(pos + 4, hlen)
        dlen = struct.unpack("<I", self.file.read_at(pos + 4 + hlen, 4))[0]
        fields = _fields(header)
        if fields.get("op") == b"\x05" and dlen == 0 and struct.unpack("<I", fields.get("size", b"\0\0\0\0"))[0] == 0:
            return None  # a chunk the recorder has not finished: its sizes are filled in when it is
        end = pos + 8 + hlen + dlen
        if end > size:
            return None
        return header, self.file.read_at(pos + 8 + hlen, dlen), end

    def _record(self, h: dict[str, bytes], data: bytes, out: list, where: str) -> None:
        op = h.get("op")
        if op == b"\x05":
            size = struct.unpack("<I", h["size"])[0]
            records = decompress(data, h.get("compression", b"none").decode("latin-1"), size, f"{where} (chunk)")
            pos = 0
            while pos + 4 <= len(records):
                hlen = struct.unpack_from("<I", records, pos)[0]
                header = records[pos + 4 : pos + 4 + hlen]
                dlen = struct.unpack_from("<I", records, pos + 4 + hlen)[0]
                self._record(_fields(header), records[pos + 8 + hlen : pos + 8 + hlen + dlen], out, where)
                pos += 8 + hlen + dlen
        elif op == b"\x07":
            key = struct.unpack("<I", h["conn"])[0]
            if key in self.decoders:
                return
            d = _fields(data)
            msgtype = d.get("type", b"").decode("utf-8", errors="replace")
            md5 = d.get("md5sum", b"").decode("ascii", errors="replace")
            name = normalize_msgtype(msgtype) if msgtype else ""
            decoder = ros1_decoder(name, md5, d.get("message_definition", b"").decode("utf-8", errors="replace"))
            self.decoders[key] = decoder.deserialize
            out.append(Channel.of(key, h["topic"].decode("utf-8", errors="replace"), name, "ros1", decoder.deserialize))
        elif op == b"\x02":
            key = struct.unpack("<I", h["conn"])[0]
            sec, nsec = struct.unpack("<II", h["time"])
            add_message(out, self.batches, key, sec * 1_000_000_000 + nsec, data)
        elif op == b"\x06" and self.pos:  # chunk info: the index section the recorder writes when closing
            self.closed = True
