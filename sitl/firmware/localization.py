"""Localization service, port 6 (FW ``crtp_localization_service.c``, protocol doc §13).

Stores external position/pose measurements (log ``locSrv.*``, ``ext_pos.*``). The SITL's default
estimator is the true state, so they are recorded but not fused. Channel 1 types 3 and 4 are the
deprecated emergency-stop and emergency-stop-watchdog aliases of the supervisor commands.
"""

from __future__ import annotations

import struct
from collections.abc import Callable

_F3 = struct.Struct("<fff")
_F7 = struct.Struct("<fffffff")


class Localization:
    def __init__(self, supervisor_cmd: Callable[[int], None], clock: Callable[[], int]) -> None:
        self._sup = supervisor_cmd
        self._clock = clock
        self.ext_pos = (0.0, 0.0, 0.0)
        self.ext_quat = (0.0, 0.0, 0.0, 1.0)
        self.last_tick = 0
        self.ext_pos_std = 0.01
        self.ext_quat_std = 4.5e-3

    def handle(self, channel: int, data: bytes) -> None:
        if channel == 0 and len(data) >= _F3.size:
            self.ext_pos = _F3.unpack_from(data)
            self.last_tick = self._clock()
        elif channel == 1 and data:
            kind = data[0]
            if kind in (3, 4):
                self._sup(kind)
            elif kind == 8 and len(data) >= 1 + _F7.size:
                v = _F7.unpack_from(data, 1)
                self.ext_pos, self.ext_quat = v[:3], v[3:]
                self.last_tick = self._clock()
        elif channel == 2 and len(data) >= 7:
            # packed: (id u8, x, y, z int16 mm) × n; the SITL takes the first item as its own
            _, x, y, z = struct.unpack_from("<Bhhh", data)
            self.ext_pos = (x / 1000.0, y / 1000.0, z / 1000.0)
            self.last_tick = self._clock()
