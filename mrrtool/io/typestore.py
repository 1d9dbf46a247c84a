"""rosbags type stores: the stock ROS1 Noetic / ROS2 Humble stores and stores built from the
message definitions a file embeds, and the per-connection choice between them.

ROS1: the stock Noetic definition when the connection's md5 matches it, else the embedded
definition, so an old bag whose embedded definitions do not resolve (PR2: ``MSG: roslib/Header``)
still reads its standard types. ROS2: the embedded definition (MSG or IDL text), else the stock
Humble store. A connection whose type resolves neither way gets no decoder and a reason.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

from rosbags.serde import SerdeError
from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore
from rosbags.typesys.base import TypesysError
from rosbags.typesys.store import Typestore

from .codec import UndecodableMessage
from .errors import one_line
from .signals import JOINT_STATE

# what rosbags raises on a definition it cannot parse or resolve
DEFINITION_ERRORS: tuple[type[BaseException], ...] = (TypesysError, ValueError, KeyError)


@functools.lru_cache(maxsize=4)
def stock_store(name: str) -> Typestore:
    """A stock rosbags type store (``"ROS1_NOETIC"``, ``"ROS2_HUMBLE"``; cached, never mutated)."""
    return get_typestore(getattr(Stores, name))


@functools.cache
def stock_md5(msgtype: str) -> str:
    """The md5 of the stock Noetic definition of ``msgtype`` ("" if Noetic has no such type)."""
    store = stock_store("ROS1_NOETIC")
    return store.generate_msgdef(msgtype)[1] if msgtype in store.types else ""


def embedded_store(msgdef: str, fmt: str, msgtype: str) -> Typestore:
    """A fresh type store holding the types of one embedded definition (``fmt`` "MSG" or "IDL")."""
    if fmt == "IDL":
        typs: dict = {}
        sep = "=" * 80 + "\n"
        if msgdef.startswith(f"{sep}IDL: "):
            for part in msgdef.split(sep)[1:]:
                typs.update(get_types_from_idl(part.split("\n", 1)[1]))
        else:
            typs.update(get_types_from_idl(msgdef))
    else:
        typs = get_types_from_msg(msgdef, msgtype)
    store = get_typestore(Stores.EMPTY)
    store.register(typs)
    if msgtype not in store.types:
        raise ValueError(f"definition does not define {msgtype}")
    return store


@dataclass(frozen=True)
class Decoder:
    """How one connection's messages decode.

    ``deserialize`` is None when the type resolves neither way (``reason`` says why);
    ``standard_joint_state``: the type is the stock JointState, so the columnar decoder applies.
    """

    deserialize: Callable[[bytes], object] | None
    reason: str = ""
    standard_joint_state: bool = False


def deserializer(method: Callable[..., object], msgtype: str) -> Callable[[bytes], object]:
    """``method(raw, typename=msgtype)``, raising ``UndecodableMessage`` for bytes rosbags refuses."""

    def deserialize(raw: bytes) -> object:
        try:
            return method(raw, typename=msgtype)
        except SerdeError as err:
            raise UndecodableMessage(str(err)) from None

    return deserialize


def ros1_decoder(msgtype: str, md5: str, msgdef: str) -> Decoder:
    """The decoder of one ROS1 connection (normalized ``msgtype``, its md5 and embedded definition)."""
    stock = stock_store("ROS1_NOETIC")
    if msgtype in stock.types and md5 and stock_md5(msgtype) == md5:
        store = stock
    else:
        try:
            store = embedded_store(msgdef, "MSG", msgtype)
        except DEFINITION_ERRORS as err:
            if msgtype in stock.types:
                return Decoder(None, f"embedded definition does not resolve ({one_line(err)}) and md5 {md5} "
                                     f"differs from the stock {msgtype}")
            return Decoder(None, f"embedded definition does not resolve ({one_line(err)})")
    standard = msgtype == JOINT_STATE and md5 == stock_md5(JOINT_STATE)
    return Decoder(deserializer(store.deserialize_ros1, msgtype), "", standard)


def ros2_decoder(msgtype: str, msgdef_fmt: str, msgdef: str, default_store: str = "ROS2_HUMBLE") -> Decoder:
    """The decoder of one ROS2 connection (its embedded definition, else ``default_store``).

    ``DEFINITION_ERRORS`` when an embedded JointState definition parses but names a type it
    does not define (the file is refused).
    """
    stock = stock_store(default_store)
    store, why = None, ""
    if msgdef_fmt in ("MSG", "IDL") and msgdef:
        try:
            store = embedded_store(msgdef, msgdef_fmt, msgtype)
        except DEFINITION_ERRORS as err:
            why = f"embedded definition does not parse ({one_line(err)})"
    if store is None:
        if msgtype not in stock.types:
            return Decoder(None, why or "no type definition in the file and not a standard ROS2 type")
        store = stock
    standard = msgtype == JOINT_STATE and (
        store is stock or store.generate_msgdef(msgtype)[0] == stock.generate_msgdef(msgtype)[0])
    return Decoder(deserializer(store.deserialize_cdr, msgtype), "", standard)
