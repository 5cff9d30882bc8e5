"""Port 13, platform service (firmware `platformservice.c`): versions, platform commands, app channel."""

from __future__ import annotations

import struct
from collections.abc import Callable

from sitl.firmware.services.safe import Send

PORT = 13
CH_PLATFORM, CH_VERSION, CH_APP = 0, 1, 2

PROTOCOL_VERSION = 12
FIRMWARE_VERSION = "2026.08"
DEVICE_TYPE = "Crazyflie 2.0"

CMD_CONT_WAVE, CMD_ARM, CMD_CRASH_RECOVERY, CMD_USER_NOTIFICATION = 0, 1, 2, 3
VERSION_PROTOCOL, VERSION_FIRMWARE, VERSION_DEVICE_TYPE = 0, 1, 2


class PlatformService:
    """Answers version queries on 13:1 and the (deprecated) platform commands on 13:0.

    ``arm`` and ``crash_recovery`` are hooks into the emulated supervisor: ``arm(do_arm) ->
    (success, is_armed)`` and ``crash_recovery() -> (success, not_crashed)``. Without them the
    firmware's answer for an unavailable request (success = 0) is sent. ``app_handler(payload)``
    receives app-channel packets; `send_app` sends one to the host.
    """

    def __init__(self, send: Send, *, protocol_version: int = PROTOCOL_VERSION,
                 firmware_version: str = FIRMWARE_VERSION, device_type: str = DEVICE_TYPE):
        self._send = send
        self.protocol_version = protocol_version
        self.firmware_version = firmware_version
        self.device_type = device_type
        self.arm: Callable[[bool], tuple[bool, bool]] | None = None
        self.crash_recovery: Callable[[], tuple[bool, bool]] | None = None
        self.app_handler: Callable[[bytes], None] | None = None

    def handle(self, channel: int, payload: bytes) -> None:
        if channel == CH_VERSION:
            self._version(payload)
        elif channel == CH_PLATFORM:
            self._platform(payload)
        elif channel == CH_APP and self.app_handler is not None:
            self.app_handler(payload)

    def send_app(self, payload: bytes) -> None:
        """Send one app-channel packet (≤ 30 bytes) to the host."""
        self._send(CH_APP, payload)

    def _version(self, payload: bytes) -> None:
        if not payload:
            return
        cmd = payload[0]
        if cmd == VERSION_PROTOCOL:
            self._send(CH_VERSION, struct.pack("<Bi", cmd, self.protocol_version))
        elif cmd == VERSION_FIRMWARE:
            self._send(CH_VERSION, bytes([cmd]) + self.firmware_version.encode()[:29])
        elif cmd == VERSION_DEVICE_TYPE:
            self._send(CH_VERSION, bytes([cmd]) + self.device_type.encode()[:29])

    def _platform(self, payload: bytes) -> None:
        if not payload:
            return
        cmd = payload[0]
        if cmd == CMD_CONT_WAVE:
            self._send(CH_PLATFORM, payload)
        elif cmd == CMD_ARM:
            do_arm = len(payload) > 1 and payload[1] != 0
            ok, armed = self.arm(do_arm) if self.arm is not None else (False, False)
            self._send(CH_PLATFORM, bytes([cmd, int(ok), int(armed)]))
        elif cmd == CMD_CRASH_RECOVERY:
            ok, fine = self.crash_recovery() if self.crash_recovery is not None else (False, True)
            self._send(CH_PLATFORM, bytes([cmd, int(ok), int(fine)]))
        elif cmd == CMD_USER_NOTIFICATION:
            self._send(CH_PLATFORM, b"")
