"""TOC channel 0, shared by the log and param services (firmware `log.c`, `param_logic.c`)."""

from __future__ import annotations

import struct
from collections.abc import Sequence
from typing import Protocol

CMD_GET_ITEM_V2 = 0x02
CMD_GET_INFO_V2 = 0x03


class TocEntry(Protocol):
    group: str
    name: str


def toc_reply(payload: bytes, entries: Sequence[TocEntry], type_bytes: Sequence[int], crc: int,
              info_tail: bytes = b"") -> bytes | None:
    """The firmware's answer to one TOC request, or None for requests it ignores (v1, unknown).

    GET_INFO_V2 → ``03 count(u16) crc(u32)`` + ``info_tail``; GET_ITEM_V2 → ``02 lo hi type
    group\\0 name\\0``, or the single byte ``02`` for an id out of range.
    """
    if not payload:
        return None
    cmd = payload[0]
    if cmd == CMD_GET_INFO_V2:
        return struct.pack("<BHI", cmd, len(entries), crc & 0xFFFFFFFF) + info_tail
    if cmd == CMD_GET_ITEM_V2:
        if len(payload) < 3:
            return bytes([cmd])
        ident = struct.unpack_from("<H", payload, 1)[0]
        if ident >= len(entries):
            return bytes([cmd])
        e = entries[ident]
        return (struct.pack("<BHB", cmd, ident, type_bytes[ident] & 0xFF)
                + e.group.encode() + b"\0" + e.name.encode() + b"\0")
    return None
