"""Port 15, link service (firmware `crtpservice.c`): echo, source, sink and null packets."""

from __future__ import annotations

from sitl.firmware.services.safe import Send

PORT = 15
CH_ECHO, CH_SOURCE, CH_SINK, CH_NULL = 0, 1, 2, 3
SOURCE_TEXT = b"Bitcraze Crazyflie"
SOURCE_SIZE = 30


class LinkService:
    """Echo (15:0) back unchanged, answer source (15:1) with the firmware's 30-byte banner."""

    def __init__(self, send: Send):
        self._send = send
        self.on_source_request = None
        """Optional callable run after each source request (cflib sends one per connection)."""

    def handle(self, channel: int, payload: bytes) -> None:
        if channel == CH_ECHO:
            self._send(CH_ECHO, payload)
        elif channel == CH_SOURCE:
            self._send(CH_SOURCE, SOURCE_TEXT.ljust(SOURCE_SIZE, b"\0"))
            if self.on_source_request is not None:
                self.on_source_request()
        # sink and null packets are dropped
