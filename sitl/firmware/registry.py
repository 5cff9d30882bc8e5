"""The emulated firmware's log and parameter tables.

Variables are registered with their firmware group, name and type code, and a getter (and, for
parameters, a setter) reading the live firmware state, so values are only computed when someone
reads them. Values come out converted to their C type (float32 rounding, integer truncation and
wrap-around) exactly as the firmware's log and param code would send them.
"""

from __future__ import annotations

import math
import struct
import zlib
from collections.abc import Callable
from dataclasses import dataclass

# Log type codes (firmware `log.h`, cflib `log.py`).
LOG_UINT8, LOG_UINT16, LOG_UINT32, LOG_INT8, LOG_INT16, LOG_INT32, LOG_FLOAT, LOG_FP16 = range(1, 9)
LOG_STRUCT = {1: "<B", 2: "<H", 3: "<I", 4: "<b", 5: "<h", 6: "<i", 7: "<f", 8: "<e"}

# Param type bytes (firmware `param.h`): low nibble = type, then flags.
PARAM_INT8, PARAM_INT16, PARAM_INT32 = 0x00, 0x01, 0x02
PARAM_FLOAT = 0x06
PARAM_UINT8, PARAM_UINT16, PARAM_UINT32 = 0x08, 0x09, 0x0A
PARAM_EXTENDED = 0x10
PARAM_CORE = 0x20
PARAM_RONLY = 0x40
PARAM_STRUCT = {0x00: "<b", 0x01: "<h", 0x02: "<i", 0x03: "<q", 0x05: "<e", 0x06: "<f",
                0x07: "<d", 0x08: "<B", 0x09: "<H", 0x0A: "<I", 0x0B: "<Q"}

NAME_LIMIT = 24
"""Firmware limit on len(group) + len(name) (asserted at boot)."""


def _coerce(fmt: str, value: float) -> float | int:
    """Convert ``value`` the way C converts it into the type packed by ``fmt``."""
    if fmt in ("<f", "<e", "<d"):
        return struct.unpack(fmt, struct.pack(fmt, float(value)))[0]
    v = value
    if isinstance(v, float):
        if not math.isfinite(v):
            return 0
        v = int(v)  # C truncates toward zero
    size = struct.calcsize(fmt)
    signed = fmt[1].islower()
    v &= (1 << (8 * size)) - 1
    if signed and v >= 1 << (8 * size - 1):
        v -= 1 << (8 * size)
    return v


@dataclass
class LogVar:
    group: str
    name: str
    ctype: int
    getter: Callable[[], float]

    @property
    def full_name(self) -> str:
        return f"{self.group}.{self.name}"

    @property
    def fmt(self) -> str:
        return LOG_STRUCT[self.ctype]

    def value(self) -> float | int:
        return _coerce(self.fmt, self.getter())


@dataclass
class ParamVar:
    group: str
    name: str
    ptype: int
    """Type byte including the core/read-only/extended flags."""
    getter: Callable[[], float]
    setter: Callable[[float], None] | None = None
    persistent: bool = False

    @property
    def full_name(self) -> str:
        return f"{self.group}.{self.name}"

    @property
    def fmt(self) -> str:
        return PARAM_STRUCT[self.ptype & 0x0F]

    @property
    def read_only(self) -> bool:
        return bool(self.ptype & PARAM_RONLY)

    @property
    def toc_type(self) -> int:
        """Type byte as sent in the TOC (extended bit set for persistent params)."""
        return self.ptype | (PARAM_EXTENDED if self.persistent else 0)

    def value(self) -> float | int:
        return _coerce(self.fmt, self.getter())


def _check_name(group: str, name: str) -> None:
    if len(group) + len(name) > NAME_LIMIT:
        raise ValueError(f"{group}.{name}: group + name longer than {NAME_LIMIT} characters")


def _toc_crc(entries: list[tuple[int, str, str]]) -> int:
    """A CRC-32 that changes whenever the table's types or names change."""
    crc = 0
    for type_byte, group, name in entries:
        crc = zlib.crc32(struct.pack("<IB", crc, type_byte & 0xFF) + f"{group}.{name}".encode())
    return crc


class LogRegistry:
    """The log table: ids are registration order, as the firmware's link order."""

    def __init__(self) -> None:
        self._vars: list[LogVar] = []
        self._by_name: dict[str, LogVar] = {}

    def add(self, group: str, name: str, ctype: int, getter: Callable[[], float]) -> None:
        _check_name(group, name)
        if ctype not in LOG_STRUCT:
            raise ValueError(f"{group}.{name}: unknown log type {ctype}")
        var = LogVar(group, name, ctype, getter)
        if var.full_name in self._by_name:
            raise ValueError(f"log variable {var.full_name} registered twice")
        self._vars.append(var)
        self._by_name[var.full_name] = var

    def __contains__(self, full_name: str) -> bool:
        return full_name in self._by_name

    def var(self, full_name: str) -> LogVar:
        return self._by_name[full_name]

    def get(self, full_name: str) -> float | int:
        """Current value of ``group.name`` converted to its log type."""
        return self._by_name[full_name].value()

    def toc(self) -> list[LogVar]:
        return list(self._vars)

    def crc(self) -> int:
        return _toc_crc([(v.ctype, v.group, v.name) for v in self._vars])


class ParamError(Exception):
    """A parameter access the firmware would refuse (unknown name, read-only)."""


class ParamRegistry:
    """The parameter table: ids are registration order."""

    def __init__(self) -> None:
        self._vars: list[ParamVar] = []
        self._by_name: dict[str, ParamVar] = {}

    def add(self, group: str, name: str, ptype: int, getter: Callable[[], float],
            setter: Callable[[float], None] | None = None, persistent: bool = False) -> None:
        _check_name(group, name)
        if (ptype & 0x0F) not in PARAM_STRUCT:
            raise ValueError(f"{group}.{name}: unknown param type {ptype:#x}")
        if setter is None:
            ptype |= PARAM_RONLY
        var = ParamVar(group, name, ptype, getter, setter, persistent)
        if var.full_name in self._by_name:
            raise ValueError(f"parameter {var.full_name} registered twice")
        self._vars.append(var)
        self._by_name[var.full_name] = var

    def __contains__(self, full_name: str) -> bool:
        return full_name in self._by_name

    def var(self, full_name: str) -> ParamVar:
        try:
            return self._by_name[full_name]
        except KeyError:
            raise ParamError(f"no parameter named {full_name}") from None

    def get(self, full_name: str) -> float | int:
        return self.var(full_name).value()

    def set(self, full_name: str, value: float) -> None:
        """Write a parameter as the firmware would: converted to its C type, then applied."""
        var = self.var(full_name)
        if var.setter is None:
            raise ParamError(f"parameter {full_name} is read-only")
        var.setter(_coerce(var.fmt, value))

    def toc(self) -> list[ParamVar]:
        return list(self._vars)

    def crc(self) -> int:
        return _toc_crc([(v.toc_type, v.group, v.name) for v in self._vars])
