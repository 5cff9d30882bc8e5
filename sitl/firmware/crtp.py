"""CRTP packet routing inside the emulated firmware.

Each firmware service registers a handler for its port. A handler receives the channel and the
payload of one packet and may queue replies with ``send``; replies (and unsolicited packets such
as log data) collect in ``tx`` until the transport (in-process link or UDP server) drains them.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable

Handler = Callable[[int, bytes], None]
"""(channel, payload) -> None."""

MAX_PAYLOAD = 30


def header_byte(port: int, channel: int) -> int:
    """CRTP header with the two link bits set, as cflib writes it."""
    return ((port & 0x0F) << 4) | 0x0C | (channel & 0x03)


def split_header(header: int) -> tuple[int, int]:
    """CRTP header → (port, channel); the two middle link bits are ignored."""
    return (header >> 4) & 0x0F, header & 0x03


class CrtpRouter:
    """Port → handler table with an outgoing queue."""

    def __init__(self) -> None:
        self._handlers: dict[int, Handler] = {}
        self.tx: deque[tuple[int, bytes]] = deque(maxlen=4096)
        """Outgoing packets as (header byte, payload); oldest dropped when full, like the firmware."""

    def register(self, port: int, handler: Handler) -> None:
        if port in self._handlers:
            raise ValueError(f"CRTP port {port} already has a handler")
        self._handlers[port] = handler

    def send(self, port: int, channel: int, payload: bytes) -> None:
        """Queue one outgoing packet (payload truncated to 30 bytes as the link would refuse more)."""
        self.tx.append((header_byte(port, channel), bytes(payload[:MAX_PAYLOAD])))

    def receive(self, header: int, payload: bytes) -> None:
        """Deliver one incoming packet. Null packets (port 15, channel 3) and unknown ports are dropped."""
        port, channel = split_header(header)
        if len(payload) > MAX_PAYLOAD:
            return
        handler = self._handlers.get(port)
        if handler is not None:
            handler(channel, bytes(payload))

    def drain(self) -> list[tuple[int, bytes]]:
        out = list(self.tx)
        self.tx.clear()
        return out
