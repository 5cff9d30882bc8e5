"""Port 0, console (firmware `console.c`): text in packets of at most 30 bytes, flushed at newline."""

from __future__ import annotations

from sitl.firmware.services.safe import Send

PORT = 0
CHUNK = 30

BANNER = (
    "SYS: ----------------------------\n"
    "SYS: Crazyflie 2.0 (virtual) is up and running!\n"
    "SYS: CRTP protocol 12\n"
)


class ConsoleService:
    """Firmware-to-host text. The host never sends on port 0; incoming packets are ignored."""

    def __init__(self, send: Send, banner: str = BANNER):
        self._send = send
        self.banner = banner

    def print(self, text: str) -> None:
        """Send ``text`` (UTF-8) split at newlines and into 30-byte packets, never splitting a character."""
        for line in text.splitlines(keepends=True):
            data = line.encode("utf-8")
            while data:
                cut = min(CHUNK, len(data))
                while cut < len(data) and (data[cut] & 0xC0) == 0x80:
                    cut -= 1  # do not split a multi-byte character
                self._send(0, data[:cut])
                data = data[cut:]

    def print_banner(self) -> None:
        self.print(self.banner)

    def handle(self, channel: int, payload: bytes) -> None:
        """Nothing to do: the console is one-way."""
