"""Helpers shared by the SITL flight tests: stream setpoints through a `SitlLink`."""

from __future__ import annotations

from sitl.link import SitlLink

DT = 0.01


def fly_position(link: SitlLink, t_end: float, ref) -> None:
    """Stream position setpoints ``ref(t) -> (x, y, z)`` at 100 Hz from ``link.now()`` to ``t_end``."""
    t = link.now()
    while t < t_end - 1e-9:
        x, y, z = ref(t)
        link.send_position(x, y, z, 0.0)
        t = round(t + DT, 6)
        link.sleep_until(t)


def paper_steps(t: float) -> tuple[float, float, float]:
    """The paper's Sec. 5.3 step trajectory at 0.25 m height."""
    return (1.0 if 5.0 <= t < 15.0 else 0.0, -1.0 if 10.0 <= t < 20.0 else 0.0, 0.25)
