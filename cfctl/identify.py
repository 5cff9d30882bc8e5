"""System identification of a vehicle from its flight logs: what ``cfctl identify`` fits.

From cfctl flight logs (`cfctl.flightlog`; real ones come through ``cfctl import``) it fits what
the logs determine, with the simulator's own powertrain functions (`cfcore.powertrain`: the
firmware release's battery compensation, the propeller's thrust curve, the first-order motor lag),
so the twin it writes (a vehicle file, `cfcore.vehicle_file`) flies the way the fit assumed:

* **per-motor thrust efficiency** e_i, from the steady command asymmetry in hover: with zero body
  rates the four thrusts must balance the roll, pitch and yaw moments, which for a centred centre
  of gravity means equal thrusts, e_i·F(V_i) = f for every motor; so e_i ∝ 1/F(V_i), normalised
  to mean 1. F(V_i) is the thrust the propeller curve gives at the motor voltage: from the logged
  PWM and battery voltage (``m*_pwm``, ``vbat_v``: V = duty·V_bat) where present, otherwise from
  the command (``m*_cmd``) through the release's compensation;
* **mass** (the effective mass: mass over the thrust curve's scale, which hover cannot tell
  apart): Σ e_i·F(V_i)·cos φ cos θ = m·g over the hover windows;
* **motor time constant** τ: the vertical acceleration (``az_mps2``, else d``vz_mps``/dt, else
  d²``z_m``/dt²) against the collective thrust Σ e_i·F(V_i) through the first-order lag, τ on a
  grid minimising the residual (gain and offset free, so an estimator's scale error does not
  leak into τ).

95 % intervals by bootstrap over 2 s hover windows (e, mass) and 2 s blocks of airborne rows (τ);
a k-fold holdout over flights predicts the held-out flights' hover command per motor.

* **the battery** (R0 ``r_int``, R1 ``r1``, τ1 ``tau1``, the charge-axis warp ``soc_exponent``;
  ``capacity_mah`` when asked): the simulator's battery model driven by the thrust above summed
  over the motors (or, in a log without motor commands, by the thrust its path needed at the mass
  given with ``--mass``), fitted to ``vbat_v`` (`cfctl.identify_battery`).

What the logs do not determine is refused (`cfcore.errors.InputError`, the CLI's exit 2) naming
the parameter and the missing column when it was asked for with ``--fit``; by default each part is
fitted where every log determines it and the rest is reported with the column it lacks.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cfcore.battery_fit import VoltageTrace
from cfcore.errors import InputError
from cfcore.powertrain import (
    FW_RELEASES,
    PROPS,
    CubicInverse,
    PropCurve,
    command_for_voltage,
    first_order_lag,
    legacy_motor_voltage,
    pwm_timer,
)
from cfcore.units import G, mm
from cfcore.vehicle_file import VehicleFile, VehicleParameter
from cfctl.flightlog import FlightLog, read_flight_log
from cfctl.identify_battery import BATTERY_KEYS, DEFAULT_BATTERY, battery_trace, fit_battery_parameters

MOTOR_KEYS = ("motor_eff", "mass", "tau")
FITTABLE = (*MOTOR_KEYS, *BATTERY_KEYS)
"""Parameters ``--fit`` may name (vehicle-file / ``sitl://`` option names)."""
DEFAULT_FIT = (*MOTOR_KEYS, *DEFAULT_BATTERY)
"""What identify fits unless told: each part the logs determine (the others are reported with the
column they lack)."""
CMD = tuple(f"m{i}_cmd" for i in range(1, 5))
PWM = tuple(f"m{i}_pwm" for i in range(1, 5))
MOTOR_SIGNALS = ("pwm", "command")
"""What a log's ``m*_cmd`` (the firmware's ``motor.mX``) holds: the PWM after battery compensation
(firmware ≥ 2022.12) or the mixer's command before it (≤ 2022.09)."""

ARM_LEVER_M = 0.046 * 0.707106781
"""Moment arm about x and y of a Crazyflie 2.x [m] (FW ``ARM_LENGTH``·cos 45°), for the
centre-of-gravity reading of the asymmetry."""
S_ROLL = np.array([-1.0, -1.0, 1.0, 1.0])
S_PITCH = np.array([-1.0, 1.0, 1.0, -1.0])
S_YAW = np.array([-1.0, 1.0, -1.0, 1.0])
"""Sign patterns of the moments in the four thrusts (sitl/motors.py layout: Mx = a·S_ROLL·f,
My = a·S_PITCH·f, Mz = k·S_YAW·f)."""


@dataclass(frozen=True)
class IdentifyOptions:
    fit: tuple[str, ...] | None = None
    """What to fit; None: `DEFAULT_FIT`, each part only where the logs determine it."""
    mass_kg: float | None = None
    """Mass [kg] the current of a log without motor commands is read at (the thrust its path needed)."""
    fw_release: str | None = None
    """Firmware release of the logs (its battery compensation); None: the sidecar's ``sitl:``
    options, else detected from ``m*_pwm`` vs ``m*_cmd``, else 2025.02 (every release to 2025.02)."""
    prop: str | None = None
    """Propellers fitted (`cfcore.powertrain.PROPS`); None: the sidecar's, else ``legacy``."""
    motor_signal: str | None = None
    """What ``m*_cmd`` holds (`MOTOR_SIGNALS`); None: the PWM, unless the log has ``m*_pwm``
    columns (a firmware up to 2022.09 logged both), which are the PWM either way."""
    pwm_bits: int = 8
    folds: int = 5
    bootstrap: int = 400
    seed: int = 0
    window_s: float = 2.0
    min_z_m: float = 0.15
    baseline: tuple[str, ...] = ()
    """Logs of the same airframe in normal condition: efficiencies are also given relative to
    theirs (its own CW/CCW and motor-to-motor pattern divided out), to show what changed."""


@dataclass
class FlightData:
    """One log's signals the fit needs (airborne rows only, per-motor thrust from the curve)."""

    path: str
    t: np.ndarray
    thrust: np.ndarray
    """(n, 4) F(V_i) [N] per row, before the efficiency."""
    cmd: np.ndarray
    """(n, 4) logged commands."""
    tilt: np.ndarray
    """cos φ·cos θ per row (1 where the attitude is not logged)."""
    acc_z: np.ndarray | None
    acc_source: str
    hover: np.ndarray
    """Boolean mask of the steady-hover rows."""
    windows: list[np.ndarray]
    """Row indices of the hover windows (``window_s`` each)."""
    segments: list[np.ndarray]
    """Row indices of the contiguous airborne stretches."""
    thrust_source: str
    release: str
    prop: str
    vbat: np.ndarray | None = None
    notes: list[str] = field(default_factory=list)
    battery: VoltageTrace | None = None
    """The log on the power-management grid, where the battery is fitted."""


def _col(log: FlightLog, name: str) -> np.ndarray | None:
    if name not in log:
        return None
    v = np.asarray(log[name], dtype=float)
    return v if np.isfinite(v).any() else None


def _smooth(x: np.ndarray, n: int) -> np.ndarray:
    if n <= 1:
        return x
    k = np.ones(n) / n
    pad = np.pad(x, (n // 2, n - 1 - n // 2), mode="edge")
    return np.convolve(pad, k, mode="valid")


def _derivative(x: np.ndarray, t: np.ndarray) -> np.ndarray:
    """dx/dt by central differences over the rows whose time moves on; a row logged again at the
    same time (a cfctl flight log writes the tick at a phase change twice) takes its first's slope,
    where `np.gradient` would divide by zero."""
    fresh = np.concatenate(([True], np.diff(t) > 0))
    if fresh.sum() < 2:
        return np.zeros_like(x)
    return np.gradient(x[fresh], t[fresh])[np.cumsum(fresh) - 1]


def _runs(mask: np.ndarray) -> list[np.ndarray]:
    idx = np.flatnonzero(mask)
    if idx.size == 0:
        return []
    cut = np.flatnonzero(np.diff(idx) > 1) + 1
    return [r for r in np.split(idx, cut)]


def _sidecar_sitl(log: FlightLog) -> dict:
    s = log.meta.get("sitl") if isinstance(log.meta, dict) else None
    return s if isinstance(s, dict) else {}


def _flown_by_cfctl(log: FlightLog) -> bool:
    """A cfctl flight log: its sidecar names the URI it flew and no import source."""
    meta = log.meta if isinstance(log.meta, dict) else {}
    return "uri" in meta and "source" not in meta


def _detect_release(log: FlightLog) -> str | None:
    """≤ 2025.02 if its compensation predicts the logged PWM from the command and V_bat."""
    vb = _col(log, "vbat_v")
    if vb is None or any(_col(log, c) is None for c in CMD + PWM):
        return None
    c, p = np.asarray(log["m1_cmd"]), np.asarray(log["m1_pwm"])
    ok = (c > 1000) & (p > 1000) & (p < 65535) & np.isfinite(vb) & (vb > 2.0)
    if ok.sum() < 50:
        return None
    pred = np.array([legacy_motor_voltage(x) for x in c[ok]]) / vb[ok] * 65535.0
    return "2025.02" if np.median(np.abs(pred / p[ok] - 1.0)) < 0.01 else None


def _force(prop: PropCurve, volts: np.ndarray) -> np.ndarray:
    f = prop.force
    return np.array([f(float(v)) for v in volts.ravel()]).reshape(volts.shape)


def load_flight(path: str | Path, opts: IdentifyOptions, log: FlightLog | None = None) -> FlightData:
    """Read one log and cut out its airborne rows and hover windows; `InputError` for a log that
    cannot serve the fit (naming the parameter and the missing column)."""
    log = read_flight_log(path) if log is None else log
    src = str(path)
    fit = opts.fit or DEFAULT_FIT
    needs_motors = [p for p in fit if p in MOTOR_KEYS]
    batt = [p for p in fit if p in BATTERY_KEYS]
    cmds = [_col(log, c) for c in CMD]
    if needs_motors and any(c is None for c in cmds):
        missing = [c for c, v in zip(CMD, cmds, strict=True) if v is None]
        raise InputError(src, missing[0], f"{', '.join(needs_motors)} cannot be fitted: the log has no "
                         f"per-motor commands ({'…'.join((CMD[0], CMD[-1]))}; "
                         f"missing: {', '.join(missing)})")
    vbat = _col(log, "vbat_v")
    if batt and vbat is None:
        raise InputError(src, "vbat_v", f"{', '.join(batt)} cannot be fitted: the log has no battery "
                         "voltage (vbat_v)")
    t = np.asarray(log["t_s"], dtype=float)
    has_motors = all(c is not None for c in cmds)
    if not has_motors:
        pos = np.column_stack([np.asarray(log[c], float) for c in ("x_m", "y_m", "z_m")])
        trace = battery_trace(src, t, vbat, None, pos, opts.mass_kg, batt) if batt else None
        return FlightData(src, t, np.zeros((0, 4)), np.zeros((0, 4)), np.zeros(0),
                          None, "", np.zeros(0, bool), [], [], "", "", "", vbat, battery=trace)
    side = _sidecar_sitl(log)
    notes: list[str] = []
    release = opts.fw_release or side.get("fw_release") or _detect_release(log)
    if release is None:
        release = "2025.02"
        notes.append("firmware release assumed 2025.02 (no sidecar, no m*_pwm to tell)")
    if release not in FW_RELEASES:
        raise InputError(src, "fw_release", f"unknown firmware release {release!r}; "
                         f"valid: {', '.join(FW_RELEASES)}")
    prop_name = opts.prop or side.get("prop") or "legacy"
    if prop_name not in PROPS:
        raise InputError(src, "prop", f"unknown propeller {prop_name!r}; valid: {', '.join(PROPS)}")
    prop = PROPS[prop_name]
    cmd = np.column_stack(cmds)
    z = np.asarray(log["z_m"], dtype=float)
    pwms = [_col(log, c) for c in PWM]
    if opts.motor_signal not in (None, *MOTOR_SIGNALS):
        raise InputError("--motor-signal", str(opts.motor_signal),
                         f"choose one of {', '.join(MOTOR_SIGNALS)}")
    if all(p is None for p in pwms) and opts.motor_signal != "command":
        # motor.mX is the PWM after battery compensation since firmware 2022.12 (FW motors.c,
        # motor_ratios), the mixer's command before it up to 2022.09, when pwm.mX_pwm held the PWM
        pwms = cmds
        why = ("as --motor-signal pwm says" if opts.motor_signal == "pwm" else
               "a cfctl flight log holds the firmware's motor.mX, which is that since firmware 2022.12"
               if _flown_by_cfctl(log) else
               "motor.mX since firmware 2022.12; a log of firmware 2022.09 or earlier without m*_pwm "
               "holds the mixer's command there: give --motor-signal command")
        notes.append(f"m*_cmd read as the PWM after battery compensation: {why}")
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.01
    spinning = np.isfinite(cmd) & (cmd > 0)
    """Per motor and row: the motor runs (its thrust counts for the current)."""
    air = np.all(spinning, axis=1) & np.isfinite(z)
    if air.any():
        zmax = np.nanpercentile(z[air], 90)
        air &= z > max(opts.min_z_m, 0.4 * zmax)
    if vbat is not None and all(p is not None for p in pwms):
        shift, scale = pwm_timer(opts.pwm_bits)
        pw = np.column_stack(pwms)
        good = np.all(np.isfinite(pw), axis=1) & np.isfinite(vbat)
        air &= good
        spinning &= good[:, None] & (np.nan_to_num(pw) > 0)
        pwi = np.where(np.isfinite(pw), pw, 0).astype(np.int64)
        volts = ((pwi >> shift) * scale) * np.where(np.isfinite(vbat), vbat, 0.0)[:, None]
        thrust_source = "m*_pwm × vbat_v through the propeller curve (pwm_duty, PropCurve.force)"
    else:
        v = np.zeros_like(cmd)
        rel = FW_RELEASES[release]
        inv = None if rel.grams_compensation else CubicInverse(rel.curve())
        tmax = rel.curve().thrust_max_n
        for j, i in zip(*np.nonzero(spinning)):
            c = cmd[j, i]
            v[j, i] = legacy_motor_voltage(c) if inv is None else inv(c / 65535.0 * tmax)
        if vbat is not None:
            v = np.minimum(v, np.where(np.isfinite(vbat), vbat, np.inf)[:, None])
        volts = v
        thrust_source = (f"m*_cmd through firmware {release}'s battery compensation "
                         "(compensated_motor_voltage) and the propeller curve")
    running = np.zeros_like(cmd)
    running[spinning] = _force(prop, volts[spinning])
    trace = battery_trace(src, t, vbat, running.sum(axis=1), None, None, batt) if batt else None
    if not needs_motors:
        return FlightData(src, t, np.zeros((0, 4)), np.zeros((0, 4)), np.zeros(0), None, "",
                          np.zeros(0, bool), [], [], thrust_source, release, prop_name, vbat, notes, trace)
    thrust = np.where(air[:, None], running, 0.0)
    roll, pitch = _col(log, "roll_rad"), _col(log, "pitch_rad")
    tilt = np.ones_like(t)
    if roll is not None:
        tilt *= np.cos(np.nan_to_num(roll))
    if pitch is not None:
        tilt *= np.cos(np.nan_to_num(pitch))
    # vertical acceleration: the estimate's if logged, else differentiated
    az = _col(log, "az_mps2")
    vz = _col(log, "vz_mps")
    if az is not None:
        acc, acc_src = np.nan_to_num(az), "az_mps2"
    elif vz is not None:
        acc, acc_src = _derivative(np.nan_to_num(vz), t), "d(vz_mps)/dt"
    else:
        acc, acc_src = _derivative(_derivative(z, t), t), "d²(z_m)/dt²"
    # steady hover: slow vertically and horizontally, not accelerating, nearly level
    n_s = max(1, int(round(0.25 / dt)))
    vzs = _smooth(vz if vz is not None else _derivative(z, t), n_s)
    vx, vy = _col(log, "vx_mps"), _col(log, "vy_mps")
    x, y = np.asarray(log["x_m"], float), np.asarray(log["y_m"], float)
    vx = _smooth(vx if vx is not None else _derivative(x, t), n_s)
    vy = _smooth(vy if vy is not None else _derivative(y, t), n_s)
    ah = np.hypot(_smooth(_derivative(vx, t), n_s), _smooth(_derivative(vy, t), n_s))
    hover = air & (np.abs(vzs) < 0.1) & (ah < 0.5) & (tilt > math.cos(0.15))
    # a window must not straddle a gap in the airborne rows
    per = max(2, int(round(opts.window_s / dt)))
    windows: list[np.ndarray] = []
    for run in _runs(hover):
        for k in range(0, len(run) - per // 2 + 1, per):
            w = run[k:k + per]
            if len(w) >= per // 2:
                windows.append(w)
    return FlightData(src, t, thrust, cmd, tilt, acc, acc_src, hover, windows, _runs(air),
                      thrust_source, release, prop_name, vbat, notes, trace)


# --- the fits ------------------------------------------------------------------------------------

@dataclass(frozen=True)
class WindowStats:
    """Per hover window: the mean thrust-from-command of each motor, the tilt and the row count."""

    thrust: np.ndarray
    """(w, 4)."""
    cmd: np.ndarray
    tilt: np.ndarray
    rows: np.ndarray
    flight: np.ndarray


def window_stats(flights: Sequence[FlightData]) -> WindowStats:
    th, cm, ti, n, fl = [], [], [], [], []
    for k, f in enumerate(flights):
        for w in f.windows:
            th.append(f.thrust[w].mean(axis=0))
            cm.append(f.cmd[w].mean(axis=0))
            ti.append(f.tilt[w].mean())
            n.append(len(w))
            fl.append(k)
    return WindowStats(np.array(th).reshape(-1, 4), np.array(cm).reshape(-1, 4), np.array(ti),
                       np.array(n, float), np.array(fl, int))


def fit_efficiency_mass(ws: WindowStats, sel: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """(e_1…e_4 normalised to mean 1, mass [kg]) from hover windows ``sel`` (default all):
    e_i ∝ 1/F̄_i (equal thrusts in a moment-free hover), m = Σ e_i·F̄_i·cos / g."""
    idx = np.arange(len(ws.rows)) if sel is None else sel
    w = ws.rows[idx]
    fbar = (ws.thrust[idx] * w[:, None]).sum(axis=0) / w.sum()
    inv = 1.0 / fbar
    e = inv / inv.mean()
    per_window = (ws.thrust[idx] * e).sum(axis=1) * ws.tilt[idx]
    mass = float((per_window * w).sum() / w.sum() / G)
    return e, mass


TAU_GRID = np.round(np.arange(0.0, 0.3001, 0.0025), 4)
MIN_COMMAND_HZ = 50.0
"""Slowest update of the logged motor commands the lag fit takes. A command held between samples
reads on average half a sample period late, which the fit takes off τ: at 10 Hz (a cfctl flight
log's ``motor.mX``, in its 100 ms status block) the SITL's 70/100 ms spin-up/down came out
15–18 ms on replayed CrazyPAD flights, where their real logs at 100 Hz give 80–85 ms."""


def command_update_hz(flights: Sequence[FlightData]) -> float:
    """How often the logged collective command changes in the airborne stretches [Hz]: one over the
    median interval between its changes (inf without any stretch to read)."""
    gaps = []
    for f in flights:
        for seg in f.segments:
            u = f.cmd[seg].sum(axis=1)
            changed = f.t[seg][1:][np.diff(u) != 0]
            gaps.append(np.diff(changed))
    gaps = np.concatenate(gaps) if gaps else np.zeros(0)
    return float("inf") if len(gaps) < 10 else 1.0 / float(np.median(gaps))


def _tau_block_sse(flights: Sequence[FlightData], eff: np.ndarray, block_s: float
                   ) -> tuple[np.ndarray, list[str]]:
    """(blocks × τ-grid) residual sums of squares of the vertical acceleration against the lagged
    collective thrust (gain and offset fitted per τ over all blocks), and the acceleration sources."""
    sources = []
    segs = []
    for f in flights:
        if f.acc_z is None:
            continue
        sources.append(f.acc_source)
        for seg in f.segments:
            if len(seg) < 50:
                continue
            segs.append((f, seg))
    if not segs:
        return np.zeros((0, len(TAU_GRID))), sources
    rows: list[list[np.ndarray]] = [[] for _ in TAU_GRID]
    meas, blocks = [], []
    b = 0
    for f, seg in segs:
        dt = float(np.median(np.diff(f.t[seg])))
        u = (f.thrust[seg] * eff).sum(axis=1) * f.tilt[seg]
        # a sample is the value at its instant; over the step before it the input was, on
        # average, halfway from the previous one (the lag integrates the interval, not its end)
        u = np.concatenate([u[:1], 0.5 * (u[1:] + u[:-1])])
        a = f.acc_z[seg]
        skip = int(round(0.3 / dt))  # the lag's start-up transient
        per = max(2, int(round(block_s / dt)))
        blk = np.full(len(seg), -1)
        for k in range(skip, len(seg), per):
            blk[k:k + per] = b
            b += 1
        keep = blk >= 0
        for j, tau in enumerate(TAU_GRID):
            rows[j].append(np.asarray(first_order_lag(u, dt, float(tau)))[keep])
        meas.append(a[keep])
        blocks.append(blk[keep])
    a = np.concatenate(meas)
    blk = np.concatenate(blocks)
    sse = np.zeros((b, len(TAU_GRID)))
    for j in range(len(TAU_GRID)):
        u = np.concatenate(rows[j])
        design = np.column_stack([u, np.ones_like(u)])
        coef, *_ = np.linalg.lstsq(design, a, rcond=None)
        r = a - design @ coef
        sse[:, j] = np.bincount(blk, weights=r * r, minlength=b)
    return sse, sources


def _percentile_ci(samples: np.ndarray) -> list[float]:
    lo, hi = np.percentile(samples, [2.5, 97.5], axis=0)
    return [float(lo), float(hi)] if np.ndim(lo) == 0 else [lo.tolist(), hi.tolist()]


def asymmetry_reading(thrust: np.ndarray) -> dict[str, float]:
    """The hover thrust-from-command pattern split into its roll, pitch and yaw parts (fractions of
    the mean), and the centre-of-gravity offset that would explain the roll and pitch parts with
    equal motors. A CG offset moves roll/pitch only; the yaw part needs unequal motors (efficiency
    or torque ratio): a single weak motor shows |yaw| = |roll| = |pitch|."""
    t = np.asarray(thrust, float)
    mean = t.mean()
    roll, pitch, yaw = (float(S_ROLL @ t / 4 / mean), float(S_PITCH @ t / 4 / mean),
                        float(S_YAW @ t / 4 / mean))
    # equal motors: a·Σ s_roll·f = r_c,y·u1, a·Σ s_pitch·f = −r_c,x·u1 (sitl/motors.py)
    u1 = t.sum()
    return {"roll": roll, "pitch": pitch, "yaw": yaw,
            "cg_x_mm": float(mm(-ARM_LEVER_M * (S_PITCH @ t) / u1)),
            "cg_y_mm": float(mm(ARM_LEVER_M * (S_ROLL @ t) / u1)),
            "yaw_share": float(abs(yaw) / max(1e-12, math.sqrt(roll * roll + pitch * pitch + yaw * yaw)))}


def predict_commands(eff: np.ndarray, mass: float, tilt: float, release: str, prop: str) -> np.ndarray:
    """Per-motor hover command a vehicle with ``eff`` and ``mass`` needs (equal thrusts m·g/(4 cos)),
    through the inverse of the propeller curve and of the release's compensation."""
    f = mass * G / (4.0 * tilt)
    inv = CubicInverse(PROPS[prop])
    return np.array([command_for_voltage(inv(f / e), release) for e in eff])


def _rms_pct(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))) * 100.0)


def holdout(flights: Sequence[FlightData], ws: WindowStats, folds: int) -> dict[str, object]:
    """k-fold over flights: fit e and mass on k−1 folds, predict each held-out flight's hover
    command per motor; errors against the measured mean, and the equal-motor baseline's."""
    n = len(flights)
    usable = [k for k in range(n) if np.any(ws.flight == k)]
    if len(usable) < 2:
        return {"folds": 0, "note": "needs at least two flights with hover"}
    k = max(2, min(folds, len(usable)))
    assign = {f: i % k for i, f in enumerate(usable)}
    per_flight = []
    for fold in range(k):
        test = [f for f in usable if assign[f] == fold]
        train = np.flatnonzero(np.isin(ws.flight, [f for f in usable if assign[f] != fold]))
        e, m = fit_efficiency_mass(ws, train)
        for f in test:
            sel = np.flatnonzero(ws.flight == f)
            w = ws.rows[sel]
            measured = (ws.cmd[sel] * w[:, None]).sum(axis=0) / w.sum()
            tilt = float((ws.tilt[sel] * w).sum() / w.sum())
            fl = flights[f]
            pred = predict_commands(e, m, tilt, fl.release, fl.prop)
            base = predict_commands(np.ones(4), m, tilt, fl.release, fl.prop)
            shape = measured / measured.mean()
            per_flight.append({
                "flight": fl.path, "measured_cmd": measured.round(1).tolist(),
                "predicted_cmd": pred.round(1).tolist(),
                "cmd_error_pct": _rms_pct(pred / measured - 1),
                "asymmetry_error_pct": _rms_pct(pred / pred.mean() - shape),
                "baseline_asymmetry_error_pct": _rms_pct(base / base.mean() - shape)})
    def rms(key):
        return float(np.sqrt(np.mean([p[key] ** 2 for p in per_flight])))
    return {"folds": k, "flights": per_flight, "cmd_error_pct_rms": rms("cmd_error_pct"),
            "asymmetry_error_pct_rms": rms("asymmetry_error_pct"),
            "baseline_asymmetry_error_pct_rms": rms("baseline_asymmetry_error_pct"),
            "baseline": "equal efficiencies, the training mass"}


def _relative(e: np.ndarray, base: np.ndarray | None) -> dict[str, object]:
    """Efficiencies over the baseline's, normalised to mean 1, and the weakest motor by them."""
    if base is None:
        return {}
    rel = e / base
    rel = rel / rel.mean()
    change = asymmetry_reading(1.0 / rel)  # the thrust-from-command pattern's change
    return {"motor_efficiency_vs_baseline": rel.round(4).tolist(),
            "weakest_motor_vs_baseline": int(np.argmin(rel)) + 1,
            "asymmetry_change_vs_baseline": {k: round(v, 5) for k, v in change.items()}}


@dataclass
class Identification:
    parameters: dict[str, dict[str, object]]
    motor_efficiency: list[float] | None
    motor_efficiency_ci95: list[list[float]] | None
    holdout: dict[str, object]
    flights: list[dict[str, object]]
    assumptions: dict[str, object]

    def as_json(self) -> dict[str, object]:
        return {"parameters": self.parameters, "motor_efficiency": self.motor_efficiency,
                "motor_efficiency_ci95": self.motor_efficiency_ci95, "holdout": self.holdout,
                "flights": self.flights, "assumptions": self.assumptions}

    def vehicle_file(self, name: str) -> VehicleFile:
        params: dict[str, VehicleParameter] = {}
        for k, p in self.parameters.items():
            if k == "motor_eff" or p.get("value") is None:
                continue
            ci = p.get("ci95")
            params[k] = VehicleParameter(p.get("value"), tuple(ci) if ci else None, str(p.get("source", "")))
        flights = ", ".join(Path(f["flight"]).name for f in self.flights)
        eci = self.motor_efficiency_ci95
        return VehicleFile(name, f"cfctl identify on {len(self.flights)} flight log(s): {flights}", params,
                           None if self.motor_efficiency is None
                           else tuple(self.motor_efficiency),  # type: ignore[arg-type]
                           None if eci is None
                           else tuple((a, b) for a, b in zip(eci[0], eci[1], strict=True)))


def _load_all(paths: Sequence[str | Path], opts: IdentifyOptions
              ) -> tuple[list[FlightData], IdentifyOptions, dict[str, str]]:
    """The logs read for ``opts.fit``; with no ``fit`` given, the default parts the logs determine
    (motor terms: every log has m1_cmd…m4_cmd; battery: every log has vbat_v and a current to read)
    and, for each part left out, why."""
    if opts.fit is not None:
        return [load_flight(p, opts) for p in paths], opts, {}
    logs = [read_flight_log(p) for p in paths]
    skipped: dict[str, str] = {}
    motors_ok = all(all(_col(g, c) is not None for c in CMD) for g in logs)
    if not motors_ok:
        why = "not determined: a log has no per-motor commands (m1_cmd…m4_cmd)"
        skipped.update(dict.fromkeys(MOTOR_KEYS, why))
    if not all(_col(g, "vbat_v") is not None for g in logs):
        skipped.update(dict.fromkeys(DEFAULT_BATTERY, "not determined: a log has no battery voltage (vbat_v)"))
    elif not motors_ok and opts.mass_kg is None:
        skipped.update(dict.fromkeys(DEFAULT_BATTERY, "not determined: a log has no motor commands to read "
                                     "the current from (give --mass KG to read it from the path)"))
    fit = tuple(p for p in DEFAULT_FIT if p not in skipped)
    if not fit:
        by_why: dict[str, list[str]] = {}
        for k, why in skipped.items():
            by_why.setdefault(why, []).append(k)
        raise InputError(str(paths[0]), "m1_cmd", "nothing to fit: "
                         + "; ".join(f"{', '.join(ks)} {why}" for why, ks in by_why.items()))
    o = dataclasses.replace(opts, fit=fit)
    try:
        return [load_flight(p, o, g) for p, g in zip(paths, logs)], o, skipped
    except InputError as e:
        if not any(k in fit for k in DEFAULT_BATTERY) or e.field != "vbat_v":
            raise
        skipped.update(dict.fromkeys(DEFAULT_BATTERY, f"not determined: {e}"))
        fit = tuple(p for p in fit if p not in skipped)
        if not fit:
            raise
        o = dataclasses.replace(opts, fit=fit)
        return [load_flight(p, o, g) for p, g in zip(paths, logs)], o, skipped


def identify(paths: Sequence[str | Path], opts: IdentifyOptions = IdentifyOptions()) -> Identification:
    """Fit ``opts.fit`` on the logs at ``paths`` (see the module docstring)."""
    if not paths:
        raise InputError("cfctl identify", "LOG", "give at least one flight log")
    for p in opts.fit or ():
        if p not in FITTABLE:
            raise InputError("--fit", p, f"unknown parameter; valid: {', '.join(FITTABLE)}")
    asked = opts.fit is not None
    flights, opts, skipped = _load_all(paths, opts)
    params: dict[str, dict[str, object]] = {
        k: {"value": None, "ci95": None, "source": why} for k, why in skipped.items()}
    battery_holdout: dict[str, object] | None = None
    batt = [p for p in opts.fit if p in BATTERY_KEYS]
    if batt:
        fitted, battery_holdout = fit_battery_parameters([f.battery for f in flights], batt, opts.folds,
                                                         seed=opts.seed + 1)
        params.update(fitted)
        if opts.mass_kg is not None and "mass" not in opts.fit and any(f.thrust_source == "" for f in flights):
            params["mass"] = {"value": opts.mass_kg, "ci95": None,
                              "source": "stated with --mass: the battery's current was read from the thrust "
                                        "the path needed at this mass"}
    motors = [p for p in opts.fit if p in MOTOR_KEYS]
    if not motors:
        hold = {"folds": 0} if battery_holdout is None else {"battery": battery_holdout}
        return Identification(params, None, None, hold, [{"flight": f.path} for f in flights], {})
    ws = window_stats(flights)
    for k, f in enumerate(flights):
        if not np.any(ws.flight == k) and any(p in ("motor_eff", "mass") for p in motors):
            raise InputError(f.path, "hover", f"{', '.join(p for p in motors if p != 'tau')} cannot be "
                             f"fitted: no steady hover of ≥ {opts.window_s / 2:g} s (all motors on, "
                             "|vz| < 0.1 m/s, level, not accelerating) in the log")
    rng = np.random.default_rng(opts.seed)
    e, mass = fit_efficiency_mass(ws)
    nw = len(ws.rows)
    boots = [fit_efficiency_mass(ws, rng.integers(0, nw, nw)) for _ in range(opts.bootstrap)]
    e_b = np.array([b[0] for b in boots])
    m_b = np.array([b[1] for b in boots])
    hover_s = float(sum(sum(len(w) for w in f.windows) * float(np.median(np.diff(f.t))) for f in flights))
    src = flights[0].thrust_source
    if "mass" in opts.fit:
        params["mass"] = {"value": round(mass, 6), "ci95": [round(x, 6) for x in _percentile_ci(m_b)],
                          "source": f"cfctl identify: Σ e_i·F(V_i)·cos = m·g over {hover_s:.1f} s of "
                                    f"hover in {len(flights)} flight(s) (effective mass: mass over the "
                                    f"thrust curve's scale); F from {src}"}
    eff = e if "motor_eff" in opts.fit else np.ones(4)
    eff_ci = None
    if "motor_eff" in opts.fit:
        lo, hi = np.percentile(e_b, [2.5, 97.5], axis=0)
        eff_ci = [lo.round(4).tolist(), hi.round(4).tolist()]
        params["motor_eff"] = {"value": e.round(4).tolist(), "ci95": eff_ci,
                               "source": "cfctl identify: e_i ∝ 1/F̄_i in moment-free hover "
                                         "(centred CG assumed)"}
    hz = command_update_hz(flights) if "tau" in opts.fit else float("inf")
    if hz < MIN_COMMAND_HZ:
        why = (f"tau cannot be fitted: the motor commands change only every {1000.0 / hz:.0f} ms "
               f"(≈ {hz:.0f} Hz) "
               f"in these logs, and the lag needs them at ≥ {MIN_COMMAND_HZ:g} Hz (a cfctl flight log holds "
               "motor.m1…m4 from its status block, 10 Hz unless flown with `cfctl fly --motor-log-hz 100`; "
               "a uSD-card log of motor.mX at 100 Hz has them)")
        if asked:
            raise InputError(flights[0].path, "m1_cmd", why)
        params["tau"] = {"value": None, "ci95": None, "source": f"not determined: {why}"}
    elif "tau" in opts.fit:
        sse, sources = _tau_block_sse(flights, eff, opts.window_s)
        if sse.shape[0] < 2:
            raise InputError(flights[0].path, "az_mps2", "tau cannot be fitted: no airborne stretch "
                             "of ≥ 0.5 s with a vertical acceleration (az_mps2, vz_mps or z_m)")
        j = int(np.argmin(sse.sum(axis=0)))
        tb = [TAU_GRID[int(np.argmin(sse[rng.integers(0, len(sse), len(sse))].sum(axis=0)))]
              for _ in range(opts.bootstrap)]
        edge = j in (0, len(TAU_GRID) - 1)
        acc = ", ".join(sorted(set(sources)))
        tau_ci = [float(x) for x in _percentile_ci(np.array(tb))]
        params["tau"] = {"value": float(TAU_GRID[j]), "ci95": tau_ci,
                         "source": f"cfctl identify: vertical acceleration ({acc}) vs the collective thrust "
                                   "through the first-order lag (first_order_lag), τ on a "
                                   f"{TAU_GRID[1] - TAU_GRID[0]:g} s grid"
                                   + (" — at the grid's edge: not determined" if edge else "")}
    e_base = None
    if opts.baseline:
        base_opts = dataclasses.replace(opts, fit=("motor_eff",), baseline=())  # read as the flights are
        e_base = fit_efficiency_mass(window_stats([load_flight(p, base_opts) for p in opts.baseline]))[0]
    flights_out = []
    for k, f in enumerate(flights):
        sel = np.flatnonzero(ws.flight == k)
        ek, mk = fit_efficiency_mass(ws, sel)
        w = ws.rows[sel]
        fbar = (ws.thrust[sel] * w[:, None]).sum(axis=0) / w.sum()
        cbar = (ws.cmd[sel] * w[:, None]).sum(axis=0) / w.sum()
        flights_out.append({"flight": f.path, "hover_s": round(float(w.sum() * np.median(np.diff(f.t))), 2),
                            "windows": int(len(sel)), "mean_cmd": cbar.round(1).tolist(),
                            "motor_efficiency": ek.round(4).tolist(), "mass": round(mk, 6),
                            "asymmetry": {k2: round(v, 5) for k2, v in asymmetry_reading(fbar).items()},
                            "weakest_motor": int(np.argmin(ek)) + 1,
                            **_relative(ek, e_base),
                            "fw_release": f.release, "prop": f.prop, "thrust_from": f.thrust_source,
                            "notes": f.notes})
    assumptions = {"fw_release": sorted({f.release for f in flights}),
                   "prop": sorted({f.prop for f in flights}),
                   "pwm_bits": opts.pwm_bits, "centre_of_gravity": "at the motor-plane centre (efficiencies)",
                   "bootstrap": opts.bootstrap, "window_s": opts.window_s}
    if e_base is not None:
        assumptions["baseline"] = {"logs": list(opts.baseline), "motor_efficiency": e_base.round(4).tolist()}
    vehicle_release = flights[0].release
    params.setdefault("fw_release", {"value": vehicle_release, "ci95": None,
                                     "source": "the logs' firmware release (assumed or detected), whose "
                                               "compensation the fit used"})
    params.setdefault("prop", {"value": flights[0].prop, "ci95": None,
                               "source": "the propeller curve the fit used"})
    hold = holdout(flights, ws, opts.folds)
    if battery_holdout is not None:
        hold["battery"] = battery_holdout
    return Identification(params, eff.round(4).tolist() if "motor_eff" in opts.fit else None, eff_ci,
                          hold, flights_out, assumptions)

