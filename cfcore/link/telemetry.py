"""What the ground station logs from the Crazyflie, and how firmware values become a `State`.

Both backends request exactly these log blocks by their firmware names and types and hand the
decoded values (firmware units) to :func:`state_from_log`, so a SITL flight and a radio flight go
through the same conversion.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass

from cfcore import units
from cfcore.link.base import State

LOG_TYPE_SIZES = {
    "uint8_t": 1, "uint16_t": 2, "uint32_t": 4, "int8_t": 1, "int16_t": 2, "int32_t": 4,
    "float": 4, "FP16": 2,
}
"""Bytes per value for cflib's log type names."""

LOG_BLOCK_MAX_BYTES = 26
"""A log block's data must fit a 30-byte CRTP payload minus block id and 24-bit timestamp."""


@dataclass(frozen=True)
class LogBlock:
    """One log block: a name, a period and (variable, cflib type name) pairs."""

    name: str
    period_ms: int
    variables: tuple[tuple[str, str], ...]

    @property
    def rate_hz(self) -> float:
        return 1000.0 / self.period_ms

    @property
    def size_bytes(self) -> int:
        return sum(LOG_TYPE_SIZES[t] for _, t in self.variables)


TELEMETRY_BLOCKS: tuple[LogBlock, ...] = (
    LogBlock("pose", 10, (
        ("stateEstimate.x", "float"), ("stateEstimate.y", "float"), ("stateEstimate.z", "float"),
        ("stateEstimate.vx", "float"), ("stateEstimate.vy", "float"), ("stateEstimate.vz", "float"),
    )),
    LogBlock("attitude", 10, (
        ("stateEstimate.roll", "float"), ("stateEstimate.pitch", "float"),
        ("stateEstimate.yaw", "float"),
        ("gyro.x", "float"), ("gyro.y", "float"), ("gyro.z", "float"),
    )),
    LogBlock("status", 100, (
        ("pm.vbat", "float"), ("supervisor.info", "uint16_t"),
        ("motor.m1", "uint16_t"), ("motor.m2", "uint16_t"),
        ("motor.m3", "uint16_t"), ("motor.m4", "uint16_t"),
    )),
)

STATUS_HZ = next(b.rate_hz for b in TELEMETRY_BLOCKS if b.name == "status")
"""The status block's default rate [Hz] (10): the battery, the supervisor and the motors change
slowly against the flight, and every 10 Hz more is 10 packets/s more of the radio's budget."""
STATUS_RATES_HZ = (10.0, 20.0, 25.0, 50.0, 100.0)
"""Rates the status block can run at: cflib sends a block's period in 10 ms steps."""


def telemetry_blocks(status_hz: float = STATUS_HZ) -> tuple[LogBlock, ...]:
    """The blocks a flight logs, the status block (``pm.vbat``, ``supervisor.info``,
    ``motor.m1…m4``) at ``status_hz`` (one of `STATUS_RATES_HZ`; ``ValueError`` otherwise)."""
    if status_hz not in STATUS_RATES_HZ:
        raise ValueError(f"status block rate {status_hz:g} Hz: use one of "
                         f"{', '.join(f'{r:g}' for r in STATUS_RATES_HZ)} (a period in 10 ms steps)")
    period_ms = round(1000.0 / status_hz)
    return tuple(dataclasses.replace(b, period_ms=period_ms) if b.name == "status" else b
                 for b in TELEMETRY_BLOCKS)


def block_periods(blocks: tuple[LogBlock, ...]) -> dict[str, int]:
    """What a flight's sidecar records of its blocks (``telemetry_ms``): name → period [ms]."""
    return {b.name: b.period_ms for b in blocks}


def blocks_from_periods(periods: Mapping[str, object]) -> tuple[LogBlock, ...]:
    """The blocks `block_periods` recorded (the status block's period is all that varies);
    ``ValueError`` naming the period when it is not one `telemetry_blocks` makes."""
    status = periods.get("status")
    if not isinstance(status, int) or isinstance(status, bool) or status <= 0:
        raise ValueError(f"status: {status!r} is not a log block period in ms")
    return telemetry_blocks(1000.0 / status)


def check_radio_budget(blocks: tuple[LogBlock, ...] = TELEMETRY_BLOCKS) -> None:
    """Raise ``ValueError`` naming the block if any block exceeds the radio's limits."""
    if len(blocks) > 16:
        raise ValueError(f"{len(blocks)} log blocks requested; the firmware holds at most 16")
    total_vars = sum(len(b.variables) for b in blocks)
    if total_vars > 128:
        raise ValueError(f"{total_vars} log variables requested; the firmware holds at most 128")
    for b in blocks:
        if b.size_bytes > LOG_BLOCK_MAX_BYTES:
            raise ValueError(
                f"log block '{b.name}' needs {b.size_bytes} bytes; a block carries at most "
                f"{LOG_BLOCK_MAX_BYTES}")
        if not 10 <= b.period_ms <= 2540 or b.period_ms % 10:
            raise ValueError(
                f"log block '{b.name}' period {b.period_ms} ms: cflib sends periods in 10 ms "
                "steps from 10 to 2540 ms")


STATE_VARIABLES: tuple[str, ...] = (
    "stateEstimate.x", "stateEstimate.y", "stateEstimate.z",
    "stateEstimate.vx", "stateEstimate.vy", "stateEstimate.vz",
    "stateEstimate.roll", "stateEstimate.pitch", "stateEstimate.yaw",
    "gyro.x", "gyro.y", "gyro.z",
    "pm.vbat", "supervisor.info", "motor.m1", "motor.m2", "motor.m3", "motor.m4",
)
"""The log variables a `State` is made of, in the order `state_from_values` takes them; the
first twelve are required, the status ones default to NaN / 0 when not logged."""


def state_from_log(values: Mapping[str, float], t_s: float) -> State:
    """Decoded firmware log values (firmware names and units) → `State` in SI (`state_from_values`);
    ``KeyError`` when a required variable is missing."""
    get = values.get
    return state_from_values(
        t_s,
        values["stateEstimate.x"], values["stateEstimate.y"], values["stateEstimate.z"],
        values["stateEstimate.vx"], values["stateEstimate.vy"], values["stateEstimate.vz"],
        values["stateEstimate.roll"], values["stateEstimate.pitch"], values["stateEstimate.yaw"],
        values["gyro.x"], values["gyro.y"], values["gyro.z"],
        get("pm.vbat", _NAN), get("supervisor.info", 0),
        get("motor.m1", 0), get("motor.m2", 0), get("motor.m3", 0), get("motor.m4", 0))


def state_from_values(t_s: float, x: float, y: float, z: float, vx: float, vy: float, vz: float,
                      roll: float, pitch: float, yaw: float, gyro_x: float, gyro_y: float,
                      gyro_z: float, vbat: float = float("nan"), supervisor_info: int = 0,
                      m1: int = 0, m2: int = 0, m3: int = 0, m4: int = 0) -> State:
    """The values of `STATE_VARIABLES` (firmware units, in that order) → `State` in SI.

    ``stateEstimate.pitch`` is published with the legacy inverted sign; ``gyro.*`` is a
    right-handed body rate in deg/s.
    """
    rad = units.rad
    return State(
        t_s, float(x), float(y), float(z), float(vx), float(vy), float(vz),
        rad(roll), units.pitch_from_firmware(pitch), rad(yaw),
        rad(gyro_x), rad(gyro_y), rad(gyro_z),
        float(vbat), int(supervisor_info), (int(m1), int(m2), int(m3), int(m4)),
    )


_NAN = float("nan")
