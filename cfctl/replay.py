"""Replay: re-fly a logged flight in the simulator and say how far the simulated one is from it.

A replay is a flight: the log is turned into a mission and a simulated target (`plan_replay`),
flown with `cfctl.session.fly_plan` like any ``cfctl fly``, and the two logs compared
(`replay_metrics`). Rules (docs/replay.md):

* **A SITL-made log** (its sidecar has ``sitl:``) is flown with exactly its own plan: the mission
  file, the controller parameters, mode, controller, control rate, preflight and every SITL option
  (seed included) the sidecar records. It reproduces the flight exactly.
* **A real log** (e.g. from ``cfctl import``): the mission starts where the log starts, on the
  ground at the logged start (x, y; z = 0, the log's resting height taken as the ground — unless
  it lies above the lowest setpoint flown, when the frame's z = 0 is the ground); the
  stretches with the motors off are ``idle`` segments, each stretch with them on is flown
  - through the logged setpoints ``x_ref_m, y_ref_m, z_ref_m`` where the log has them on every
    row of the stretch: held setpoints (go-to legs, each held ≥ `GOTO_MIN_HOLD_S` on median)
    become minimum-jerk moves from the previous setpoint that arrive when the real vehicle did
    (first within `ARRIVAL_RADIUS_M`) and are then held; setpoints that move on become straight
    lines through them every `KNOT_S`;
  - else through the logged path (straight lines through the estimate every `KNOT_S`).
  The yaw setpoint is the logged ``yaw_ref_rad`` where given, else the initial yaw held. The
  vehicle is the firmware's PID flying full-state setpoints (``--mode onboard --controller pid``)
  on a positioning profile like the flight's (`profile_for`), from the logged rest voltage
  (``vbat0``); no preflight (the real flight's own checks are not the simulator's).

Real and simulated time are aligned on motor start. Metrics (`METRICS`): the battery-voltage
ones of `cfctl.replay_metrics` (None without a logged voltage), the position RMSE and the RMSE of
the motor commands' 1 s means (None without logged motor commands).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cfcore.control.firmware_pid import PositionLimits
from cfcore.errors import InputError
from cfcore.link.registry import LinkTarget, parse_target
from cfcore.link.telemetry import LogBlock, blocks_from_periods, telemetry_blocks
from cfcore.units import G, rad
from cfctl.flight import MAX_REST_S, FlightResult, Mode, valid_rest_s
from cfctl.flightlog import FlightLog, read_flight_log
from cfctl.mission import Mission, load_mission, parse_mission
from cfctl.params import default_params_path
from cfctl.replay_metrics import MEAN_WINDOW_S, median_abs, rest_voltage, rmse, vbat_metrics
from cfctl.session import FlightPlan, fly_plan, plan_flight

METRICS = ("vbat_rmse_v", "vbat_end_error_v", "sag_error_v", "low_voltage_time_error_s",
           "position_rmse_m", "motor_rmse_pct")
"""Per-flight metrics, in the order tables and JSON give them (docs/replay.md)."""

KNOT_S = 0.1
"""Spacing [s] of the straight-line waypoints through moving setpoints or the logged path."""
PATH_LEAD_S = 0.5
"""A path replayed as setpoints is taken this far ahead [s]: the firmware PID's position loop
(``posCtlPid`` kp 2 1/s; a position setpoint's velocity is not fed forward, FW
``position_controller_pid.c``, sitl/firmware/pid.py) trails a moving setpoint by about 1/kp, so
the setpoint that made the logged path led it by about that much."""
GOTO_MIN_HOLD_S = 0.5
"""Setpoints held this long between changes (median) are go-to legs [s]."""
MIN_JERK_PEAK = 10.0 / math.sqrt(3.0)
"""Peak acceleration of a minimum-jerk move over d in T, in units of d/T² (at t = T/2 ∓ T/(2√3))."""
GOTO_MAX_ACCEL_MPS2 = G * math.tan(rad(PositionLimits().rp_limit))
"""The fastest a go-to leg is replayed [m/s²]: g·tan 20° = 3.57, the acceleration at the stock PID's
tilt limit (``posCtlPid.rLimit``/``pLimit`` 20°, FW ``position_controller_pid.c``). A real vehicle
that came within `ARRIVAL_RADIUS_M` sooner was already near the new setpoint, or a setpoint jumped
in the log; the feed-forward of such a leg would pass what the commander packet carries."""
ARRIVAL_RADIUS_M = 0.15
"""A go-to leg arrives when the real vehicle first comes this close to its setpoint [m] (the
Crăciun importer's rule, docs/import.md)."""
LIFTOFF_M = 0.05
"""Without motor commands or a recorded motor start, the motors start at the first row this much
above the resting height [m]."""
MARGIN_M = 1.0
"""The mission's geofence: the box of the log's path and setpoints, this much wider each way [m]."""
MOTOR_FULL_SCALE = 65535.0
REPLAY_STATUS_HZ = 100.0
"""A replay of a real log logs the motors (the status block) every 10 ms, as the uSD-card logs it
replays do, so that `cfctl identify` reads the replay as it reads the real flight."""
MOTOR_COLUMNS = ("m1_cmd", "m2_cmd", "m3_cmd", "m4_cmd")
PWM_COLUMNS = ("m1_pwm", "m2_pwm", "m3_pwm", "m4_pwm")


def compared_motor_columns(log: FlightLog) -> tuple[str, ...]:
    """The real log's motor signal the simulated ``motor.mX`` (``m*_cmd``: after battery compensation
    and cap, as in every release since 2022.12, docs/protocol.md) is compared with: ``m*_pwm`` where
    logged — a firmware up to 2022.09, whose ``motor.mX`` (imported as ``m*_cmd``) was the command
    before compensation and ``pwm.mX_pwm`` the one after — else ``m*_cmd``."""
    if all(c in log and np.isfinite(log[c]).all() for c in PWM_COLUMNS):
        return PWM_COLUMNS
    return MOTOR_COLUMNS
REF_COLUMNS = ("x_ref_m", "y_ref_m", "z_ref_m")
POS_COLUMNS = ("x_m", "y_m", "z_m")


def profile_for(log: FlightLog) -> str:
    """The SITL profile of the positioning a real log flew with: ``lps`` (Loco Positioning, UWB)
    for the Crăciun CF2.0 dataset, ``mocap`` (an optical-grade external position, as Lighthouse
    gives) for the rest."""
    source = log.meta.get("source")
    fmt = source.get("format") if isinstance(source, Mapping) else None
    return "lps" if fmt == "craciun" else "mocap"


@dataclass(frozen=True)
class Replay:
    """One log and the flight that replays it."""

    log: FlightLog
    plan: FlightPlan
    sitl_made: bool
    t_motor_s: float
    """Motor start in the logged flight [s of its ``t_s``]."""
    ground_z_m: float = 0.0
    """The log's resting height, subtracted from its z to compare with the simulator's."""
    trajectory: str = ""
    """Which rule made the mission (``sitl plan``, ``setpoints``, ``path``)."""


@dataclass
class ReplayResult:
    replay: Replay
    flight: FlightResult
    sim: FlightLog
    metrics: dict[str, float | None] = field(default_factory=dict)


# --- reading a log ---------------------------------------------------------------------------------


def read_log(path: str | Path) -> FlightLog:
    """A cfctl flight log with a position in flight, or `InputError` naming the file and why."""
    path = Path(path)
    if not path.is_file():
        raise InputError(str(path), "", "no such file" if not path.exists() else "not a file")
    log = read_flight_log(path)
    missing = [c for c in POS_COLUMNS if c not in log]
    if missing:
        cols = ", ".join(missing) + (" columns" if len(missing) > 1 else " column")
        raise InputError(str(path), "header", f"not a cfctl flight log: no {cols}")
    if len(log) == 0:
        raise InputError(str(path), "rows", "no rows")
    return log


def _finite_rows(log: FlightLog) -> np.ndarray:
    ok = np.isfinite(log["t_s"])
    for c in POS_COLUMNS:
        ok &= np.isfinite(log[c])
    return ok


def motors_on(log: FlightLog) -> np.ndarray:
    """Per row: the motors run. From the motor commands where logged, else from a recorded motor
    start (the Crăciun importer's), else from the first row `LIFTOFF_M` above the resting height."""
    t = log["t_s"]
    cmds = [log[c] for c in MOTOR_COLUMNS if c in log and np.isfinite(log[c]).any()]
    if cmds:
        return np.any(np.stack([np.nan_to_num(c) for c in cmds]) > 0.0, axis=0)
    craciun = log.meta.get("craciun")
    start = craciun.get("motor_start") if isinstance(craciun, Mapping) else None
    if isinstance(start, Mapping) and isinstance(start.get("t_s"), (int, float)):
        return t >= float(start["t_s"])
    z = log["z_m"]
    rest = float(np.nanmedian(z[: max(1, min(50, len(z)))]))
    above = np.flatnonzero(z > rest + LIFTOFF_M)
    on = np.zeros(len(t), dtype=bool)
    if len(above):
        on[above[0]:] = True
    return on


def _runs(mask: np.ndarray) -> list[tuple[int, int, bool]]:
    """(first, last + 1, value) of each run of equal values."""
    edges = np.flatnonzero(np.diff(mask.astype(np.int8))) + 1
    bounds = [0, *edges.tolist(), len(mask)]
    return [(a, b, bool(mask[a])) for a, b in zip(bounds, bounds[1:], strict=False)]


# --- the mission a real log makes -------------------------------------------------------------------


def _lines(t: np.ndarray, pts: np.ndarray, t_end: float) -> list[tuple[float, tuple[float, float, float]]]:
    """(duration, point) knots every `KNOT_S` through ``pts`` sampled at ``t``, to ``t_end``."""
    knots = np.arange(t[0] + KNOT_S, t_end, KNOT_S)
    knots = np.append(knots[knots < t_end - 1e-3], t_end)
    xyz = np.stack([np.interp(knots, t, pts[:, i]) for i in range(3)], axis=1)
    prev = t[0]
    out = []
    for tk, p in zip(knots, xyz, strict=True):
        out.append((float(tk - prev), tuple(float(v) for v in p)))
        prev = tk
    return out


def _goto_legs(t: np.ndarray, ref: np.ndarray, pos: np.ndarray, t_end: float, start: tuple[float, float, float]
               ) -> list[tuple[float, tuple[float, float, float], str]]:
    """(duration, point, smoothing) pieces: per held setpoint a minimum-jerk move arriving when
    the real vehicle first came within `ARRIVAL_RADIUS_M` (else at the next change), then a hold;
    from ``start``, no leg faster than `GOTO_MAX_ACCEL_MPS2` allows (a setpoint held too briefly for
    that is passed over), no leg of zero time."""
    change = np.flatnonzero(np.any(np.abs(np.diff(ref, axis=0)) > 1e-9, axis=1)) + 1
    starts = [0, *change.tolist()]
    ends = [*(t[i] for i in change), t_end]
    out = []
    prev = np.asarray(start, dtype=float)
    t_from = float(t[0])
    for k, i in enumerate(starts):
        p = tuple(float(v) for v in ref[i])
        t0, t1 = float(t[i]), float(ends[k])
        span = (t >= t0) & (t < t1)
        near = np.flatnonzero(span & (np.linalg.norm(pos - ref[i], axis=1) <= ARRIVAL_RADIUS_M))
        arrive = float(t[near[0]]) if len(near) else t1
        # no faster than the vehicle can: a minimum-jerk move of d in T peaks at 5.77·d/T²
        fastest = math.sqrt(MIN_JERK_PEAK * float(np.linalg.norm(ref[i] - prev)) / GOTO_MAX_ACCEL_MPS2)
        if t1 - t_from < 1e-3:
            continue  # a setpoint given on the stretch's last row: nothing of it was flown
        if t_from + fastest > t1 and k + 1 < len(starts):
            continue  # a setpoint held too briefly to reach: head for the next one instead
        arrive = min(t1, max(arrive, t_from + fastest, t_from + KNOT_S))
        t0, prev = t_from, ref[i]
        t_from = t1
        out.append((arrive - t0, p, "min_jerk"))
        if t1 - arrive > 1e-3:
            out.append((t1 - arrive, p, "hold"))
    return out


def _is_goto(t: np.ndarray, ref: np.ndarray) -> bool:
    change = np.flatnonzero(np.any(np.abs(np.diff(ref, axis=0)) > 1e-9, axis=1)) + 1
    if len(change) == 0:
        return True
    holds = np.diff([t[0], *t[change], t[-1]])
    return float(np.median(holds)) >= GOTO_MIN_HOLD_S


def mission_from_log(log: FlightLog, on: np.ndarray, ground_z: float, start_xy: tuple[float, float],
                     yaw0: float) -> tuple[Mission, str]:
    """The mission that re-flies a real log (module docstring) and its rule's name; ``on``: the
    rows with the motors running (rows without a finite time and position are left out)."""
    ok = _finite_rows(log)
    t, on = log["t_s"][ok], on[ok]
    pos = np.stack([log[c][ok] for c in POS_COLUMNS], axis=1) - np.array([0.0, 0.0, ground_z])
    has_ref = all(c in log for c in REF_COLUMNS)
    ref_all = (np.stack([log[c][ok] for c in REF_COLUMNS], axis=1) - np.array([0.0, 0.0, ground_z])
               if has_ref else None)
    yaw_ref = log["yaw_ref_rad"][ok] if "yaw_ref_rad" in log else None
    segments: list[dict] = []
    rules: set[str] = set()
    cur = (start_xy[0], start_xy[1], 0.0)
    for a, b, flying in _runs(on):
        tt = t[a:b]
        t_end = float(t[b]) if b < len(t) else float(t[-1])
        if t_end - tt[0] < 1e-3:
            continue
        if not flying:
            if cur[2] != 0.0:  # the motors stop on the ground
                cur = (cur[0], cur[1], 0.0)
                segments.append({"kind": "step", "z": 0.0, "duration_s": 0.01})
            segments.append({"kind": "idle", "duration_s": t_end - float(tt[0])})
            continue
        ref = ref_all[a:b] if ref_all is not None else None
        if ref is not None and np.isfinite(ref).all():
            rules.add("setpoints")
            if _is_goto(tt, ref):
                pieces = _goto_legs(tt, ref, pos[a:b], t_end, cur)
            else:
                pieces = [(d, p, "linear") for d, p in _lines(tt, ref, t_end)]
        else:
            rules.add("path")
            ahead = np.minimum(tt + PATH_LEAD_S, tt[-1])  # the setpoint leads the path it made
            track = np.stack([np.interp(ahead, tt, pos[a:b, i]) for i in range(3)], axis=1)
            track[0] = cur  # from where the vehicle is
            pieces = [(d, p, "linear") for d, p in _lines(tt, track, t_end)]
        for d, p, how in pieces:
            if how == "hold":
                segments.append({"kind": "hold", "duration_s": d})
            else:
                segments.append({"kind": "waypoints", "smoothing": how,
                                 "points": [{"x": p[0], "y": p[1], "z": p[2], "duration_s": d}]})
            cur = p
        if yaw_ref is not None and np.isfinite(yaw_ref[a:b]).all() and np.ptp(yaw_ref[a:b]) > 1e-6:
            raise InputError(str(log.path), "yaw_ref_rad", "a turning yaw setpoint is not replayed "
                                                           "(neither dataset turns)")
    yaw = float(yaw_ref[on][0]) if yaw_ref is not None and np.isfinite(yaw_ref[on]).any() else yaw0
    pts = [pos]
    if ref_all is not None and np.isfinite(ref_all).all(axis=1).any():
        pts.append(ref_all[np.isfinite(ref_all).all(axis=1)])
    allp = np.concatenate(pts + [np.array([[start_xy[0], start_xy[1], 0.0]])])
    lo, hi = allp.min(axis=0) - MARGIN_M, allp.max(axis=0) + MARGIN_M
    lo[2] = min(lo[2], -0.1)
    fence = {ax: [max(-100.0, float(lo[i])), min(100.0, float(hi[i]))] for i, ax in enumerate("xyz")}
    spec = {"version": 1, "name": f"replay of {log.path.stem}",
            "description": f"reconstructed from {log.path} (cfctl.replay)",
            "start": {"x": start_xy[0], "y": start_xy[1], "z": 0.0, "yaw": yaw},
            "geofence": fence, "control_rate_hz": 100.0, "segments": _merge_waypoints(segments)}
    rule = "+".join(sorted(rules)) or "ground only"
    return parse_mission(spec, f"{log.path} (replay mission)"), rule


def _merge_waypoints(segments: list[dict]) -> list[dict]:
    """Consecutive single-point ``waypoints`` segments of one smoothing as one segment."""
    out: list[dict] = []
    for seg in segments:
        prev = out[-1] if out else None
        if (seg["kind"] == "waypoints" and prev is not None and prev["kind"] == "waypoints"
                and prev["smoothing"] == seg["smoothing"]):
            prev["points"].extend(seg["points"])
        else:
            out.append(seg)
    return out


# --- plans ------------------------------------------------------------------------------------------


def plan_replay(path: str | Path, *, vehicle: str | Path | None = None, log_path: Path | None = None,
                base_uri: str | None = None) -> Replay:
    """Read ``path`` and plan the flight that replays it (module docstring). ``vehicle``: a
    vehicle file, the target option ``vehicle``; ``log_path``: where the simulated log goes (None:
    kept in memory); ``base_uri``: the ``sitl://`` target a real log's options go on (default: its
    profile's, `profile_for`)."""
    log = read_log(path)
    out = log_path or Path(f"{log.path.stem}.replay.csv")
    keep = log_path is not None
    on = motors_on(log)
    ok = _finite_rows(log)
    if not (on & ok).any():
        raise InputError(str(log.path), "rows", "no rows in flight (the motors never run)")
    t = log["t_s"]
    t_motor = float(t[np.flatnonzero(on & ok)[0]])
    sitl = log.meta.get("sitl")
    if isinstance(sitl, Mapping):
        if vehicle is not None:
            # its sidecar records every option of the vehicle it flew, and recorded options win
            # over a vehicle file's, as a URI's do: the file would be silently ignored
            _readable(vehicle)
            raise InputError(str(vehicle), "--vehicle", f"{log.path} is a SITL flight: it replays the "
                             "vehicle its sidecar records; to fly its mission on this vehicle, `cfctl fly` "
                             "it with --uri 'sitl://?vehicle=FILE'")
        plan = _sitl_plan(log, sitl, out, keep)
        return Replay(log, plan, True, t_motor, 0.0, "sitl plan")
    ground = (t < t_motor) & ok
    first = ground if ground.any() else np.flatnonzero(ok)[:1]
    ground_z = float(np.median(log["z_m"][first])) if ground.any() else 0.0
    if "z_ref_m" in log:
        zr = log["z_ref_m"][on & ok]
        if np.isfinite(zr).any() and ground_z > float(np.nanmin(zr)):
            # resting above the lowest setpoint flown: the estimate on the ground is off (a UWB
            # estimate near the floor), so the ground is the frame's own z = 0
            ground_z = min(0.0, float(np.nanmin(zr)))
    x0, y0 = (float(np.median(log[c][first])) for c in ("x_m", "y_m"))
    yaw = log["yaw_rad"][first] if "yaw_rad" in log else np.array([np.nan])
    yaw0 = float(np.median(yaw[np.isfinite(yaw)])) if np.isfinite(yaw).any() else 0.0
    yaw0 = float((yaw0 + np.pi) % (2 * np.pi) - np.pi)
    mission, rule = mission_from_log(log, on & ok, ground_z, (x0, y0), yaw0)
    opts: dict[str, object] = {"x0": x0, "y0": y0, "yaw0": yaw0}
    if "vbat_v" in log:
        v = log["vbat_v"]
        fin = np.isfinite(v) & ok
        if (fin & (t < t_motor)).any():
            opts["vbat0"] = min(4.25, max(3.0, rest_voltage(t[fin], v[fin], t_motor)))
    target = parse_target(base_uri or f"sitl://?profile={profile_for(log)}")
    if not target.simulated:
        raise InputError("--uri", str(base_uri), "a replay flies in the simulator: use a sitl:// target")
    target = target.with_options(opts, str(log.path))
    target = _with_vehicle(target, vehicle)
    params_path = default_params_path()
    from cfctl.controllers import load_controller_params

    params = load_controller_params(params_path, notes=[])
    plan = plan_flight(mission, params, params_path, target=target, mode=Mode.ONBOARD, controller="pid",
                       log_path=out, preflight=False, log_file=keep,
                       meta={"replay": {"of": str(log.path), "trajectory": rule,
                                        "motor_start_t_s": t_motor, "ground_z_m": ground_z}},
                       telemetry=telemetry_blocks(REPLAY_STATUS_HZ), rest_s=0.0)
    return Replay(log, plan, False, t_motor, ground_z, rule)


def _with_vehicle(target: LinkTarget, vehicle: str | Path | None) -> LinkTarget:
    if vehicle is None:
        return target
    _readable(vehicle)
    return target.with_options({"vehicle": str(vehicle)}, "--vehicle")


def _readable(vehicle: str | Path) -> None:
    try:
        with open(vehicle, "rb"):
            pass
    except OSError as exc:
        raise InputError(str(vehicle), "--vehicle", f"cannot read the vehicle file: {exc.strerror}") from None


def _sitl_plan(log: FlightLog, sitl: Mapping[str, object], out: Path, keep: bool) -> FlightPlan:
    """Exactly the plan a SITL-made log records."""
    from cfctl.controllers import load_controller_params, params_summary

    meta = log.meta
    src = str(log.path)
    mission_meta = meta.get("mission") if isinstance(meta.get("mission"), Mapping) else {}
    params_meta = meta.get("params") if isinstance(meta.get("params"), Mapping) else {}
    mission_path, params_path = mission_meta.get("path"), params_meta.get("path")
    if not mission_path or not params_path:
        raise InputError(src, "sidecar", "a SITL flight's sidecar must name its mission and params files")
    try:
        mission = load_mission(str(mission_path))
    except InputError as exc:
        raise InputError(src, "mission.path", f"the flight's mission cannot be read ({exc})") from None
    params = load_controller_params(str(params_path), notes=[])
    if params_meta.get("values") is not None and params_summary(params) != params_meta["values"]:
        raise InputError(src, "params.path", f"{params_path} is not the file the flight used any more "
                                             "(its values differ from the sidecar's)")
    opts = {k: v for k, v in sitl.items() if v is not None}
    target = parse_target(str(meta.get("uri", "sitl://"))).with_options(opts, f"{src} (sitl:)")
    try:
        mode = Mode(str(meta.get("mode", "host")))
    except ValueError:
        raise InputError(src, "mode", f"unknown mode {meta.get('mode')!r}") from None
    rate = meta.get("control_rate_hz")
    return plan_flight(mission, params, Path(str(params_path)), target=target, mode=mode,
                       controller=str(meta.get("controller", "ftsmc")), log_path=out,
                       rate_hz=float(rate) if isinstance(rate, (int, float)) else None,
                       preflight=bool(meta.get("preflight", True)), log_file=keep,
                       meta={"replay": {"of": src, "trajectory": "sitl plan"}},
                       telemetry=_recorded_telemetry(src, meta.get("telemetry_ms")),
                       rest_s=_recorded_rest(src, meta.get("rest_s")))


def _recorded_telemetry(src: str, periods: object) -> tuple[LogBlock, ...]:
    """The log blocks a SITL flight's sidecar records (``telemetry_ms``; a log from before it was
    recorded flew the default ones)."""
    if periods is None:
        return telemetry_blocks()
    try:
        return blocks_from_periods(periods if isinstance(periods, Mapping) else {})
    except ValueError as exc:
        raise InputError(src, "telemetry_ms.status", str(exc)) from None


def _recorded_rest(src: str, rest: object) -> float:
    """The rest before arming a SITL flight's sidecar records (``rest_s``; a log from before it
    was recorded flew none)."""
    if rest is None:
        return 0.0
    if not valid_rest_s(rest):
        raise InputError(src, "rest_s", f"not a rest of 0–{MAX_REST_S:g} s: {rest!r}")
    return float(rest)


# --- flying and comparing ---------------------------------------------------------------------------


def fly_replay(replay: Replay, console=None) -> ReplayResult:
    """Fly the plan and compare (``console``: where the flight's notes go)."""
    result = fly_plan(replay.plan, console=console)
    sim = result.log if result.log is not None else read_flight_log(result.log_path)
    return ReplayResult(replay, result, sim, replay_metrics(replay, sim))


def _moving_mean(v: np.ndarray, n: int) -> np.ndarray:
    """Trailing mean over ``n`` samples (the first n − 1 over what there is)."""
    c = np.cumsum(np.concatenate(([0.0], v)))
    k = np.arange(1, len(v) + 1)
    lo = np.maximum(k - n, 0)
    return (c[k] - c[lo]) / (k - lo)


def replay_metrics(replay: Replay, sim: FlightLog) -> dict[str, float | None]:
    """`METRICS` of one replay: the simulated log on the real one's time grid, aligned on motor
    start, over the time both cover; signed errors are simulated − real."""
    real = replay.log
    ok = _finite_rows(real)
    t_real = real["t_s"][ok]
    s_ok = _finite_rows(sim)
    t_sim = sim["t_s"][s_ok]
    on_sim = motors_on(sim)[s_ok]
    out: dict[str, float | None] = dict.fromkeys(METRICS)
    if not on_sim.any() or len(t_sim) < 2:
        return out
    shift = replay.t_motor_s - float(t_sim[np.flatnonzero(on_sim)[0]])
    ts = t_sim + shift
    w = (t_real >= ts[0]) & (t_real <= ts[-1])
    t = t_real[w]
    if len(t) < 2:
        return out

    def real_col(c: str) -> np.ndarray:
        return real[c][ok][w]

    def sim_col(c: str) -> np.ndarray:
        v = sim[c][s_ok]
        if len(ts) == len(t) and np.array_equal(ts, t):
            return v
        return np.interp(t, ts, v)

    flying = t >= replay.t_motor_s
    p_real = np.stack([real_col(c) for c in POS_COLUMNS], axis=1) - np.array([0.0, 0.0, replay.ground_z_m])
    p_sim = np.stack([sim_col(c) for c in POS_COLUMNS], axis=1)
    d = p_sim[flying] - p_real[flying]
    out["position_rmse_m"] = float(np.sqrt(np.mean(np.sum(d * d, axis=1))))
    if "vbat_v" in real and "vbat_v" in sim:
        vr, vs = real_col("vbat_v"), sim_col("vbat_v")
        fin = np.isfinite(vr) & np.isfinite(vs)
        if (fin & ~flying).any() and (fin & flying).sum() >= 2:
            m = vbat_metrics(t[fin], vr[fin], vs[fin], replay.t_motor_s)
            out.update(vbat_rmse_v=m.vbat_rmse_v, vbat_end_error_v=m.vbat_end_error_v,
                       sag_error_v=m.sag_error_v, low_voltage_time_error_s=m.low_voltage_time_error_s)
    if all(c in real for c in MOTOR_COLUMNS) and all(c in sim for c in MOTOR_COLUMNS):
        mr = np.stack([real_col(c) for c in compared_motor_columns(real)])
        if np.isfinite(mr).all():
            n = max(1, int(round(MEAN_WINDOW_S / float(np.median(np.diff(t))))))
            ms = np.stack([sim_col(c) for c in MOTOR_COLUMNS])
            a = np.stack([_moving_mean(x, n) for x in ms])[:, flying]
            b = np.stack([_moving_mean(x, n) for x in mr])[:, flying]
            out["motor_rmse_pct"] = 100.0 * rmse(a.ravel(), b.ravel()) / MOTOR_FULL_SCALE
    return out


def summary(rows: Sequence[Mapping[str, float | None]]) -> dict[str, float | None]:
    """Per metric, the median of its magnitude over the flights that have it (None: none has)."""
    return {k: median_abs([r.get(k) for r in rows]) for k in METRICS}


__all__ = ["METRICS", "Replay", "ReplayResult", "fly_replay", "mission_from_log", "motors_on",
           "plan_replay", "profile_for", "read_log", "replay_metrics", "summary"]


# --- figures ----------------------------------------------------------------------------------------


def plot_replay(result: ReplayResult, out_dir: str | Path) -> Path:
    """Real vs simulated battery voltage, position and motor commands (1 s means) of one replay,
    on the real flight's time axis, as ``OUT_DIR/<log>.replay.png``; `InputError` without
    matplotlib."""
    from cfctl.plot import _pyplot, _save

    plt = _pyplot()
    rp, sim = result.replay, result.sim
    real = rp.log
    s_on = motors_on(sim)
    shift = rp.t_motor_s - float(sim["t_s"][np.flatnonzero(s_on)[0]]) if s_on.any() else 0.0
    tr, ts = real["t_s"], sim["t_s"] + shift
    has_motors = all(c in real and np.isfinite(real[c]).any() for c in MOTOR_COLUMNS)
    real_motors = compared_motor_columns(real)
    panels = ["vbat"] if "vbat_v" in real else []
    panels += ["x", "y", "z"] + (["motors"] if has_motors else [])
    fig, axes = plt.subplots(len(panels), 1, figsize=(9, 2.0 * len(panels)), sharex=True, squeeze=False)
    for ax, what in zip(axes[:, 0], panels, strict=True):
        if what == "vbat":
            ax.plot(tr, real["vbat_v"], label="real", lw=0.8)
            ax.plot(ts, sim["vbat_v"], label="simulated", lw=0.8)
            ax.set_ylabel("vbat [V]")
        elif what == "motors":
            for i, (c, rc) in enumerate(zip(MOTOR_COLUMNS, real_motors, strict=True)):
                n_r = max(1, int(round(MEAN_WINDOW_S / float(np.median(np.diff(tr))))))
                n_s = max(1, int(round(MEAN_WINDOW_S / float(np.median(np.diff(ts))))))
                ax.plot(tr, 100 * _moving_mean(np.nan_to_num(real[rc]), n_r) / MOTOR_FULL_SCALE,
                        color=f"C{i}", lw=0.8, label=f"M{i + 1} real ({rc})" if i == 0 else None)
                ax.plot(ts, 100 * _moving_mean(np.nan_to_num(sim[c]), n_s) / MOTOR_FULL_SCALE,
                        color=f"C{i}", lw=0.8, ls="--", label="simulated (dashed)" if i == 0 else None)
            ax.set_ylabel("motors, 1 s mean [%]")
        else:
            off = rp.ground_z_m if what == "z" else 0.0
            ax.plot(tr, real[f"{what}_m"] - off, label="real", lw=0.8)
            ax.plot(ts, sim[f"{what}_m"], label="simulated", lw=0.8)
            ref = f"{what}_ref_m"
            if ref in sim:
                ax.plot(ts, sim[ref], label="replayed setpoint", lw=0.6, ls=":", color="k")
            ax.set_ylabel(f"{what} [m]")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=7)
    axes[-1, 0].set_xlabel("t [s] (real log's time; aligned on motor start)")
    axes[0, 0].set_title(f"replay of {real.path.name}")
    out = Path(out_dir) / f"{real.path.stem}.replay.png"
    return _save(plt, fig, out)
