"""What every importer shares: the imported log, the rows it drops and why, the firmware-variable
→ flight-log column map, and writing the result with the project's flight-log writer.

An importer turns one foreign log into an `ImportedLog`: columns of the cfctl flight log (the
estimate only, never ``*_true_*``; SI units and radians), the source row each kept row came from,
and the rows it left out with the reason. `drop_bad_rows` is the one rule for the rows every format
can carry badly (time stamps that are not numbers, go back or repeat, values that are NaN);
`write_imported` writes the CSV with `FlightLogWriter` and a sidecar saying where the log came
from and every row dropped.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cfcore.errors import InputError
from cfcore.units import mps2, pitch_from_firmware, rad, volts
from cfctl.flightlog import TRUTH_COLUMNS, FlightLogWriter
from cfctl.inputfile import MAX_CSV_BYTES, read_text

IMPORTER_VERSION = 1
"""Bumped when an importer's output for the same input changes (columns, rules, units)."""

REASON_TIME_NOT_FINITE = "time stamp is not a number"
REASON_TIME_BACKWARDS = "time stamp earlier than the previous kept row (non-monotonic)"
REASON_DUPLICATE_ROW = "duplicate of the previous row (same time stamp, same values)"
REASON_DUPLICATE_TIME = "same time stamp as the previous kept row, other values"
REASON_NAN = "a value is NaN"


@dataclass
class ImportedLog:
    """One foreign log as flight-log columns (arrays of equal length, ``t_s`` first)."""

    name: str
    """Output file stem (e.g. ``Real_path_7`` → ``Real_path_7.csv``)."""
    format: str
    sources: list[Path]
    columns: dict[str, np.ndarray]
    source_rows: np.ndarray
    """Index of each kept row in the source's own rows (0 = its first data row or record)."""
    rows_read: int
    dropped: dict[str, list[int]] = field(default_factory=dict)
    """Reason → source row indices dropped for it."""
    meta: dict[str, object] = field(default_factory=dict)
    """Format-specific facts for the sidecar (mapping, rest voltage, events …)."""
    text_columns: dict[str, list[str]] = field(default_factory=dict)
    """Text columns (``phase``), one entry per kept row."""

    def __len__(self) -> int:
        return len(self.source_rows)

    @property
    def duration_s(self) -> float:
        t = self.columns["t_s"]
        return float(t[-1] - t[0]) if len(t) else 0.0

    @property
    def dropped_count(self) -> int:
        return sum(len(v) for v in self.dropped.values())


# --- firmware log variables → flight-log columns ---------------------------------------------------

def _same(x: np.ndarray) -> np.ndarray:
    return x.astype(float)


def _deg(x: np.ndarray) -> np.ndarray:
    return rad(x.astype(float))


def _pitch(x: np.ndarray) -> np.ndarray:
    return pitch_from_firmware(x.astype(float))


def _millivolts(x: np.ndarray) -> np.ndarray:
    return volts(x.astype(float))


def _gs(x: np.ndarray) -> np.ndarray:
    return mps2(x.astype(float))


Conversion = Callable[[np.ndarray], np.ndarray]


def _each(variable: str, column: str, keys: str, convert: Conversion) -> dict[str, tuple[str, Conversion]]:
    """One entry per key: ``_each("gyro.{}", "w{}_radps", "xyz", f)`` → gyro.x → wx_radps, …"""
    return {variable.format(k): (column.format(k), convert) for k in keys}


def _attitude(group: str) -> dict[str, tuple[str, Conversion]]:
    return {f"{group}.roll": ("roll_rad", _deg), f"{group}.pitch": ("pitch_rad", _pitch),
            f"{group}.yaw": ("yaw_rad", _deg)}


FIRMWARE_COLUMNS: dict[str, tuple[str, Conversion]] = {
    # stabilizer.c (crazyflie-firmware): stateEstimate.x/y/z [m], v* [m/s], a* [Gs; az without
    # gravity], roll/pitch/yaw [deg] with pitch in the legacy inverted sign (as cfcore.units says)
    **_each("stateEstimate.{}", "{}_m", "xyz", _same),
    **_each("stateEstimate.v{}", "v{}_mps", "xyz", _same),
    **_each("stateEstimate.a{}", "a{}_mps2", "xyz", _gs),
    **_attitude("stateEstimate"),
    # stabilizer.roll/pitch/yaw are the same state (stabilizer.c says so); used when stateEstimate
    # attitude is not logged
    **_attitude("stabilizer"),
    # gyro.x/y/z: body rates [deg/s], right-handed (cfcore.link.telemetry)
    **_each("gyro.{}", "w{}_radps", "xyz", _deg),
    # ctrltarget.x/y/z [m], vx/vy/vz [m/s]: the controller's setpoint (stabilizer.c)
    **_each("ctrltarget.{}", "{}_ref_m", "xyz", _same),
    **_each("ctrltarget.v{}", "v{}_ref_mps", "xyz", _same),
    # pm_stm32f4.c: pm.vbat [V], pm.vbatMV [mV]
    "pm.vbat": ("vbat_v", _same), "pm.vbatMV": ("vbat_v", _millivolts),
    "supervisor.info": ("supervisor_info", _same),
    # motor.m1..m4: 0–65535, the mixer's command before battery compensation up to firmware
    # 2022.09 (pwm.m*_pwm then holds the PWM the motors get), the PWM itself since 2022.12
    **_each("motor.m{}", "m{}_cmd", "1234", _same),
    **_each("pwm.m{}_pwm", "m{}_pwm", "1234", _same),
}
"""Firmware log variable → (flight-log column, conversion to its unit)."""

NEEDED_COLUMNS = ("x_m", "y_m", "z_m")
"""A log without a position estimate is not a flight log cfctl can analyse."""


def map_firmware_variables(source: str, values: Mapping[str, np.ndarray]
                           ) -> tuple[dict[str, np.ndarray], dict[str, str], list[str]]:
    """Firmware variables (their names and units) → flight-log columns in SI.

    Returns the columns, the firmware variable each came from, and the variables with no column
    (kept out of the log, listed in the sidecar). The first variable in `FIRMWARE_COLUMNS` order
    wins where two map to one column (``stateEstimate.roll`` over ``stabilizer.roll``). An
    `InputError` names ``source`` when the position estimate is missing.
    """
    columns: dict[str, np.ndarray] = {}
    mapped: dict[str, str] = {}
    for var, (column, convert) in FIRMWARE_COLUMNS.items():
        if var in values and column not in columns:
            columns[column] = convert(np.asarray(values[var]))
            mapped[column] = var
    missing = [c for c in NEEDED_COLUMNS if c not in columns]
    if missing:
        needs = [v for v, (c, _) in FIRMWARE_COLUMNS.items() if c in missing and v.startswith("state")]
        have = ", ".join(values) or "none"
        raise InputError(source, "variables", f"no {', '.join(needs)} (needed for "
                         f"{', '.join(missing)}); the log has: {have}")
    unmapped = [v for v in values if v not in FIRMWARE_COLUMNS or mapped.get(FIRMWARE_COLUMNS[v][0]) != v]
    return columns, mapped, unmapped


# --- rows that cannot be kept ----------------------------------------------------------------------

def drop_bad_rows(t: np.ndarray, values: Mapping[str, np.ndarray],
                  unreadable: Mapping[str, Sequence[int]] | None = None
                  ) -> tuple[np.ndarray, dict[str, list[int]]]:
    """Indices of the rows to keep, and the others by reason.

    Rows the reader could not read (``unreadable``: reason → rows) are dropped first, with its
    reason. Then a row is dropped, in this order of reasons, when its time stamp is not finite, when it is
    earlier than the last kept row's (a clock that went back: its order is unknown), when it
    repeats the last kept row (time and values: a record written twice), when it has the last kept
    row's time stamp but other values (two states for one instant: the first is kept), or when a
    value is NaN (an estimate the firmware had not computed).
    """
    t = np.asarray(t, dtype=float)
    names = list(values)
    data = np.column_stack([np.asarray(values[n], dtype=float) for n in names]) if names \
        else np.zeros((len(t), 0))
    keep: list[int] = []
    dropped: dict[str, list[int]] = {r: sorted(rows) for r, rows in (unreadable or {}).items() if rows}
    skip = {i for rows in dropped.values() for i in rows}
    nan_rows = np.isnan(data).any(axis=1)
    last_t = -np.inf
    last = -1
    for i in range(len(t)):
        ti = t[i]
        if i in skip:
            continue
        if not np.isfinite(ti):
            reason = REASON_TIME_NOT_FINITE
        elif ti < last_t:
            reason = REASON_TIME_BACKWARDS
        elif ti == last_t:
            same = np.array_equal(data[i], data[last], equal_nan=True)
            reason = REASON_DUPLICATE_ROW if same else REASON_DUPLICATE_TIME
        elif nan_rows[i]:
            reason = REASON_NAN
        else:
            keep.append(i)
            last_t, last = ti, i
            continue
        dropped.setdefault(reason, []).append(i)
    return np.asarray(keep, dtype=int), dropped


def index_ranges(rows: Sequence[int]) -> list[list[int]]:
    """Sorted row indices as ``[first, last]`` runs (``[3, 4, 5, 9]`` → ``[[3, 5], [9, 9]]``)."""
    out: list[list[int]] = []
    for r in sorted(int(x) for x in rows):
        if out and r == out[-1][1] + 1:
            out[-1][1] = r
        else:
            out.append([r, r])
    return out


# --- CSV sources -----------------------------------------------------------------------------------

REASON_RAGGED = "wrong number of cells for the header (a cut or damaged line)"
REASON_NOT_A_NUMBER = "a cell is empty or not a number"


@dataclass
class CsvTable:
    """A numeric CSV: its header and one float column per header name (NaN where unreadable)."""

    path: Path
    header: list[str]
    columns: dict[str, np.ndarray]
    unreadable: dict[str, list[int]]
    """Reason → data rows (0 = the first after the header) that could not be read."""

    def __len__(self) -> int:
        return len(next(iter(self.columns.values()))) if self.columns else 0


def read_csv_table(path: str | Path) -> CsvTable:
    """A CSV with a header row of names and numbers below; rows that cannot be read are kept as
    NaN and listed in ``unreadable`` (the importer drops them, saying why)."""
    path = Path(path)
    text = read_text(path, MAX_CSV_BYTES)
    reader = csv.reader(io.StringIO(text, newline=""))
    try:
        header = [h.strip() for h in next(reader, [])]
        rows = list(reader)
    except csv.Error as exc:
        raise InputError(str(path), f"line {reader.line_num}", f"not CSV: {exc}") from None
    if not header or not any(header):
        raise InputError(str(path), "line 1", "empty file: no header row")
    if len(set(header)) != len(header):
        raise InputError(str(path), "line 1", "a column name appears twice in the header")
    rows = [r for r in rows if r]  # a blank line is not a row
    width = len(header)
    data = np.full((len(rows), width), np.nan)
    ragged: list[int] = []
    unparsed: list[int] = []
    for i, r in enumerate(rows):
        if len(r) != width:
            ragged.append(i)
            continue
        try:
            data[i] = [float(c) for c in r]
        except ValueError:
            unparsed.append(i)
    return CsvTable(path, header, {h: data[:, j] for j, h in enumerate(header)},
                    {REASON_RAGGED: ragged, REASON_NOT_A_NUMBER: unparsed})


def require_columns(table: CsvTable, names: Sequence[str], what: str) -> None:
    """An `InputError` naming the file when a needed column is missing."""
    missing = [n for n in names if n not in table.columns]
    if missing:
        raise InputError(str(table.path), "header", f"no column {', '.join(missing)}: not {what} "
                         f"(the header is: {','.join(table.header)})")


# --- writing ---------------------------------------------------------------------------------------

def sidecar_meta(log: ImportedLog) -> dict[str, object]:
    """The sidecar of an imported log: where it came from, how, and every row dropped and why."""
    return {
        "source": {
            "format": log.format,
            "files": [str(p) for p in log.sources],
            "importer": f"cfctl.importers.{log.format}",
            "importer_version": IMPORTER_VERSION,
        },
        "rows_read": log.rows_read,
        "rows_kept": len(log),
        "rows_dropped": {
            "total": log.dropped_count,
            "reasons": {reason: {"count": len(rows), "source_rows": index_ranges(rows)}
                        for reason, rows in log.dropped.items()},
            "source_rows_counted_from": "0 = the source's first data row or record",
        },
        **log.meta,
    }


def write_imported(log: ImportedLog, path: Path) -> Path:
    """Write ``log`` as a cfctl flight log (CSV + sidecar) at ``path``."""
    truth = [c for c in log.columns if c in TRUTH_COLUMNS]
    if truth:  # an importer bug, never the input's fault: a real log has no ground truth
        raise AssertionError(f"imported log {log.name} has ground-truth columns {truth}")
    names = list(log.columns) + list(log.text_columns)
    cells = [log.columns[c].tolist() for c in log.columns] + list(log.text_columns.values())
    with FlightLogWriter(path, [c for c in names if c != "t_s"], sidecar_meta(log)) as w:
        for row in zip(*cells, strict=True):
            w.write(dict(zip(names, row, strict=True)))
        w.close("imported")
    return path
