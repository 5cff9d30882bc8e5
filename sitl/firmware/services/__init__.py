"""The emulated firmware's CRTP services: link, platform, log, param, memory and console.

`install_services(vcf)` registers one service per port on a virtual Crazyflie's router and
returns the `FirmwareServices` bundle the transport drives: `receive()` for every incoming
packet, `tick()` after every firmware step (log blocks, link-activity timeout). Each service
answers exactly as the real firmware does, so an unmodified cflib connects to it; a malformed
packet is dropped (or refused with an errno) and never raises out of a handler.
"""

from sitl.firmware.services.bundle import FirmwareServices, install_services

__all__ = ["FirmwareServices", "install_services"]
