"""Find Crazyflies: Crazyradio/USB through cflib's drivers, plus virtual ones on UDP 19850…19859."""

from __future__ import annotations

import contextlib
import os
import sys
from dataclasses import dataclass

UDP_SCAN_PORTS = range(19850, 19860)


@dataclass(frozen=True)
class Found:
    """One Crazyflie that answered: its URI and what cflib says about it."""

    uri: str
    info: str = ""

    @property
    def kind(self) -> str:
        return self.uri.split("://", 1)[0]


def scan(udp_address: str | None = None) -> list[Found]:
    """Every interface cflib knows (radio, USB, UDP); ``udp_address`` overrides ``$SCAN_ADDRESS``.

    cflib's UDP driver probes ports 19850…19859 with a null packet and waits 0.1 s per port.
    An interface whose driver fails (e.g. no USB permissions) is skipped, not fatal.
    """
    import cflib.crtp

    from cfctl.link.cflib_link import init_cflib_drivers

    init_cflib_drivers()
    saved = os.environ.get("SCAN_ADDRESS")
    if udp_address:
        os.environ["SCAN_ADDRESS"] = udp_address
    found: list[Found] = []
    try:
        for driver_class in cflib.crtp.CLASSES:
            try:
                with contextlib.redirect_stdout(sys.stderr):  # drivers print their complaints
                    results = driver_class().scan_interface(None)
            except Exception:  # a missing dongle or library is not an error for a scan
                continue
            for uri, *rest in results:
                found.append(Found(str(uri), str(rest[0]) if rest and rest[0] else ""))
    finally:
        if udp_address:
            if saved is None:
                os.environ.pop("SCAN_ADDRESS", None)
            else:
                os.environ["SCAN_ADDRESS"] = saved
    return found
