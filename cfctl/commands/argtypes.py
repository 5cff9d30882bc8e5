"""Argument types for the subcommands: every number finite and inside a stated range.

argparse calls the type on the text and reports an `argparse.ArgumentTypeError` as
``argument --rate: 'nan': …``, one line naming the option, the value and the valid range.
"""

from __future__ import annotations

import argparse
import math


def _range_text(lo: float, hi: float, lo_open: bool, hi_open: bool, unit: str) -> str:
    left = "(" if lo_open else "["
    right = ")" if hi_open else "]"
    return f"{left}{lo:g}, {hi:g}{right}" + (f" {unit}" if unit else "")


def _number(text: str, span: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number (valid: {span})") from None


def real(lo: float, hi: float, unit: str = "", lo_open: bool = False, hi_open: bool = False):
    """A finite float in [lo, hi] (open ends with ``lo_open``/``hi_open``)."""
    span = _range_text(lo, hi, lo_open, hi_open, unit)

    def convert(text: str) -> float:
        x = _number(text, span)
        inside = (lo < x if lo_open else lo <= x) and (x < hi if hi_open else x <= hi)
        if not math.isfinite(x) or not inside:
            raise argparse.ArgumentTypeError(f"{text!r} is outside {span}")
        return x

    convert.__name__ = "number"
    return convert


def integer(lo: int, hi: int, unit: str = "", why: str = ""):
    """An int in [lo, hi]; ``why`` (the reason for the bound) is added to the error."""
    span = _range_text(lo, hi, False, False, unit) + (f"; {why}" if why else "")

    def convert(text: str) -> int:
        try:
            x = int(text, 10)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer (valid: {span})") from None
        if not lo <= x <= hi:
            raise argparse.ArgumentTypeError(f"{text!r} is outside {span}")
        return x

    convert.__name__ = "integer"
    return convert


def one_of(values: tuple[float, ...], unit: str = ""):
    """A number equal to one of ``values`` (e.g. a log block's rates, whose periods are 10 ms steps)."""
    span = ", ".join(f"{v:g}" for v in values) + (f" {unit}" if unit else "")

    def convert(text: str) -> float:
        x = _number(text, span)
        if x not in values:
            raise argparse.ArgumentTypeError(f"{text!r} is not one of {span}")
        return x

    convert.__name__ = "number"
    return convert


MODE_HELP = ("host: position FTSMC on this computer, RPYT to the firmware; "
             "onboard: full cascade in the firmware, full-state setpoints")
"""What ``--mode`` picks, for every command that flies or checks a flight."""
CONTROLLER_HELP = ("ftsmc: the paper's FTSMC (host: its position loop; onboard: the whole cascade); "
                   "pid: host, a firmware-like PID position loop; onboard, the firmware's stock PID")
"""What ``--controller`` picks in each mode."""


def add_motor_log_hz(parser: argparse.ArgumentParser) -> None:
    """``--motor-log-hz``: the status block's rate, for every command that opens a flight's link."""
    from cfcore.link.telemetry import STATUS_HZ, STATUS_RATES_HZ

    parser.add_argument("--motor-log-hz", type=one_of(STATUS_RATES_HZ, "Hz"), default=STATUS_HZ, metavar="HZ",
                        help="how often the status block (motor.m1…m4, pm.vbat, supervisor.info) is logged: "
                             f"{', '.join(f'{r:g}' for r in STATUS_RATES_HZ)} Hz (default {STATUS_HZ:g}); "
                             "`cfctl identify` needs >= 50 for the motor lag, and every 10 Hz more takes "
                             "10 packets/s of the radio's budget")

