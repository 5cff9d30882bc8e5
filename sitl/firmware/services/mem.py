"""Port 4, memory service (firmware `crtp_mem.c`): memory count, info, read and write.

A stock virtual Crazyflie has no memories; `MemService.add` registers a RAM-backed one (e.g. a
trajectory memory, type 0x12, 4096 bytes) whose contents other firmware code reads.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

from sitl.firmware.services.safe import Send

PORT = 4
CH_INFO, CH_READ, CH_WRITE = 0, 1, 2
CMD_GET_NBR, CMD_GET_INFO = 1, 2
EIO = 5
MEM_TYPE_TRAJ = 0x12
_NO_MEMORY = 0xFF


@dataclass
class Memory:
    """A RAM-backed memory: type code (cflib ``MemoryElement``), contents and an 8-byte serial."""

    mem_type: int
    data: bytearray
    serial: int = 0


class MemService:
    """Answers memory requests; reads/writes out of range fail with EIO, as the firmware's."""

    def __init__(self, send: Send):
        self._send = send
        self.memories: list[Memory] = []

    def add(self, mem_type: int, size: int, serial: int = 0) -> Memory:
        """Register a memory; its id is its position."""
        mem = Memory(mem_type, bytearray(size), serial)
        self.memories.append(mem)
        return mem

    def handle(self, channel: int, payload: bytes) -> None:
        if not payload:
            return
        if channel == CH_INFO:
            self._info(payload)
        elif channel in (CH_READ, CH_WRITE) and len(payload) >= 5:
            mem_id, addr = payload[0], struct.unpack_from("<I", payload, 1)[0]
            mem = self.memories[mem_id] if mem_id < len(self.memories) else None
            if channel == CH_READ:
                self._read(mem, payload, addr)
            else:
                self._write(mem, payload, addr)

    def _info(self, payload: bytes) -> None:
        cmd = payload[0]
        if cmd == CMD_GET_NBR:
            self._send(CH_INFO, bytes([cmd, len(self.memories)]))
        elif cmd == CMD_GET_INFO and len(payload) >= 2:
            mem_id = payload[1]
            if mem_id < len(self.memories):
                mem = self.memories[mem_id]
                body = struct.pack("<BIQ", mem.mem_type, len(mem.data), mem.serial)
            else:
                body = struct.pack("<BIQ", _NO_MEMORY, 0, 0)
            self._send(CH_INFO, bytes([cmd, mem_id]) + body)

    def _read(self, mem: Memory | None, payload: bytes, addr: int) -> None:
        length = payload[5] if len(payload) > 5 else 0
        head = payload[:5]
        if mem is None or length > 24 or addr + length > len(mem.data):
            self._send(CH_READ, head + bytes([EIO]))
        else:
            self._send(CH_READ, head + b"\0" + bytes(mem.data[addr:addr + length]))

    def _write(self, mem: Memory | None, payload: bytes, addr: int) -> None:
        data = payload[5:]
        head = payload[:5]
        if mem is None or addr + len(data) > len(mem.data):
            self._send(CH_WRITE, head + bytes([EIO]))
        else:
            mem.data[addr:addr + len(data)] = data
            self._send(CH_WRITE, head + b"\0")
