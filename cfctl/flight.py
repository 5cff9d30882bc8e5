"""The flight runner: one loop for every backend and both modes of flight.

Sequence of a flight (each step logged, every tick a CSV row):

1. wait for telemetry; refuse to start when the supervisor reports locked, crashed or tumbled;
   log ``rest_s`` at rest (phase ``preflight``, motors off: the rest voltage identify needs);
2. select the onboard controller (``stabilizer.controller``) and arm;
3. clear the RPYT thrust lock with a zero-thrust setpoint, then hand priority to the high-level
   commander (``notify_setpoint_stop``) and take off with it (if the mission asks to; a take-off
   the supervisor dropped is sent again, once: `FlightRunner._take_off`);
4. fly the mission at the control rate: **host** mode runs the position controller here and
   sends roll/pitch/yaw-rate/thrust; **onboard** mode streams full-state setpoints; during a
   mission's ``idle`` segments (motors off on the ground) both stream stop setpoints;
5. hand back to the high-level commander and land; stop the motors.

Safety rules end a flight early with a stop setpoint: link loss (no telemetry for
``link_loss_timeout_s``), geofence, tilt, supervisor lock/crash, non-finite state or commands, a
controller fallback lasting longer than ``max_fallback_s``, a flight log that cannot be written;
Ctrl-C does the same and exits 130, SIGTERM and SIGHUP too (outcome ``terminated``, exit 143).
Whatever happens, the CSV is complete up to the last tick and the sidecar records the outcome.

SIGKILL cannot be caught: the process ends with no stop sent, the CSV whole up to its last row
and the sidecar at ``running``. The vehicle is then left to the firmware: the supervisor's
setpoint watchdog levels it out 500 ms after the last setpoint and stops the motors after 2 s
(``COMMANDER_WDT_TIMEOUT_STABILIZE`` / ``_SHUTDOWN``); a take-off or landing the high-level
commander is flying goes on to its end, since the HL commander feeds the commander itself.
"""

from __future__ import annotations

import contextlib
import gc
import math
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path

from cfcore import units
from cfcore.control.types import Measurement, Reference
from cfcore.errors import AbortKind, CfctlError, InputError, LinkError, SafetyAbort
from cfcore.link.base import (
    SUP_CAN_FLY,
    SUP_CRASHED,
    SUP_FLYING,
    SUP_LOCKED,
    SUP_TUMBLED,
    AttitudeCommand,
    FullStateSetpoint,
    Link,
    LinkHealth,
    SimulatorOptions,
    State,
    truth_source,
)
from cfctl.flightlog import TRUTH_COLUMNS, FlightLog, FlightLogRecorder, FlightLogWriter, truth_row
from cfctl.mission import Mission
from cfctl.outcome import TERMINATING_SIGNALS, Outcome, Terminated

CONTROLLER_IDS = {"pid": 1, "ftsmc": 6}
"""``stabilizer.controller`` values: the stock PID, and the out-of-tree slot the FTSMC app fills."""


_STATE_FIELDS = ("x_m", "y_m", "z_m", "vx_mps", "vy_mps", "vz_mps", "roll_rad", "pitch_rad",
                 "yaw_rad", "wx_radps", "wy_radps", "wz_radps")
"""The `State` fields that must be finite to fly."""


class Mode(str, Enum):
    HOST = "host"
    ONBOARD = "onboard"




class _SignalsAsExceptions:
    """While active (main thread only), SIGINT raises KeyboardInterrupt and SIGTERM/SIGHUP raise
    `Terminated`; once one has, later signals are only noted, so the safe stop that follows
    cannot be interrupted. An ignored signal stays ignored."""

    def __init__(self) -> None:
        self._previous: dict[int, object] = {}
        self.raised = False

    def _handle(self, signum: int, frame) -> None:
        if self.raised:
            return
        self.raised = True
        if signum == signal.SIGINT:
            raise KeyboardInterrupt
        raise Terminated(signum)

    def __enter__(self) -> _SignalsAsExceptions:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, *TERMINATING_SIGNALS):
                if signal.getsignal(sig) is signal.SIG_IGN:
                    continue  # e.g. SIGHUP under nohup, SIGINT in a background job: keep ignoring
                self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def shield(self) -> None:
        """From now on a signal is only noted (the stop and the log close run to the end)."""
        self.raised = True

    def __exit__(self, *exc) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


class HostController:
    """What host mode needs from a position controller (see `cfcore.control.host`)."""

    DIAGNOSTIC_KEYS: tuple[str, ...] = ()

    def reset(self, meas: Measurement) -> None: ...

    def step(self, ref: Reference, meas: Measurement, dt: float
             ) -> tuple[float, float, float, float, dict[str, float]]: ...


MAX_REST_S = 60.0
"""Longest rest before arming a flight may ask for [s]."""


def valid_rest_s(rest_s: object) -> bool:
    """Whether ``rest_s`` is a rest before arming a flight may have: 0–`MAX_REST_S` seconds."""
    return (isinstance(rest_s, (int, float)) and not isinstance(rest_s, bool)
            and 0.0 <= rest_s <= MAX_REST_S)  # NaN fails the comparison


@dataclass(frozen=True)
class FlightOptions:
    mode: Mode = Mode.HOST
    controller: str = "ftsmc"
    rate_hz: float | None = None
    """Control rate; None = the mission's ``control_rate_hz``."""
    link_loss_timeout_s: float = 0.5
    telemetry_wait_s: float = 5.0
    arming_timeout_s: float = 3.0
    rest_s: float = 0.5
    """Logged at rest before arming, motors off [s]: the rest voltage (``pm.vbat`` before motor
    start) that `cfctl identify` reads a pack's charge from needs ≥ 0.3 s of it; 0.5 s holds five
    samples of the status block's 10 Hz."""
    takeoff_settle_s: float = 1.0
    landing_settle_s: float = 1.0
    landed_wait_s: float = 3.0
    """After the final stop, wait up to this long for the supervisor to leave Flying (2 s after
    the last thrust) before the link may close: cflib's ``close_link`` sends a zero RPYT
    setpoint, and one left stale while the vehicle still counts as flying locks it."""
    low_battery_v: float = 3.0
    low_battery_hold_s: float = 3.0
    stop_repeats: int = 3
    max_fallback_s: float = 0.2
    """Longest the host controller may stay in its fallback (hover thrust, level attitude: the
    state left its domain, e.g. ũ3 ≤ 0 or a non-finite value) before the flight is aborted."""


@dataclass
class FlightSnapshot:
    """The newest tick, for the live view (replaced, never mutated, by the control loop)."""

    t_s: float = 0.0
    phase: str = "preflight"
    mission_t_s: float = 0.0
    mission_duration_s: float = 0.0
    state: State | None = None
    ref: Reference | None = None
    telemetry_age_s: float = 0.0
    latency_ms: float = float("nan")


@dataclass
class FlightResult:
    outcome: Outcome
    reason: str
    log_path: Path
    rows: int
    overruns: int = 0
    max_tilt_rad: float = 0.0
    details: dict[str, object] = field(default_factory=dict)
    log: FlightLog | None = None
    """The log itself when it was kept in memory (``log_file=False``); ``log_path`` then only names it."""
    kind: str = ""
    """Why it ended, in one word: the outcome's value, or for an abort the rule's `AbortKind`."""

    @property
    def exit_code(self) -> int:
        return self.outcome.exit_code


class LandNow(SafetyAbort):
    """Leave the mission and land where the vehicle is, under the high-level commander, after
    holding that position for ``hold_s`` (a swarm's rules: a separation conflict, another
    vehicle ending early). On the ground it only stops the motors."""

    def __init__(self, message: str, kind: AbortKind, hold_s: float = 0.0):
        super().__init__(message, kind)
        self.hold_s = hold_s


HOLD_SETTLE_S = 1.0
"""Duration of the high-level go-to that brakes onto the held position [s]."""
LAND_SPEED_MPS = 0.25
"""Slowest landing after `LandNow`: its duration is at least height / this (or the mission's)."""


class LinkLost(SafetyAbort):
    """No telemetry for longer than the link-loss timeout."""

    def __init__(self, message: str):
        super().__init__(message, AbortKind.LINK_LOST)


def measurement_from_state(s: State) -> Measurement:
    return Measurement(p=(s.x_m, s.y_m, s.z_m), v=(s.vx_mps, s.vy_mps, s.vz_mps),
                       euler=(s.roll_rad, s.pitch_rad, s.yaw_rad),
                       omega=(s.wx_radps, s.wy_radps, s.wz_radps))


def tilt_rad(s: State) -> float:
    """Angle between body z and world z."""
    c = math.cos(s.roll_rad) * math.cos(s.pitch_rad)
    return math.acos(max(-1.0, min(1.0, c)))


class FlightRunner:
    """Fly one mission over one link; see the module docstring for the sequence.

    The log goes to the CSV ``log_path``; with ``log_file=False`` it is kept in memory instead
    (`FlightLogRecorder`) and handed back as `FlightResult.log`, read as the CSV would read.
    """

    def __init__(self, link: Link, mission: Mission, log_path: str | Path,
                 options: FlightOptions = FlightOptions(),
                 host_controller: HostController | None = None,
                 meta: dict[str, object] | None = None,
                 on_tick: Callable[[FlightSnapshot], None] | None = None,
                 log_file: bool = True, sleep_until: Callable[[float], None] | None = None,
                 start_gate: Callable[[], None] | None = None):
        if options.mode is Mode.HOST and host_controller is None:
            raise InputError("--mode", "host", "host mode needs a position controller")
        self.link = link
        self._sleep_until = sleep_until or link.sleep_until
        """Waits for a flight-clock time: the link's own, or a swarm's shared clock
        (`cfctl.swarm.clock`), which may raise `LandNow` or an interrupt into the flight."""
        self._start_gate = start_gate
        """Waited on once armed, before the take-off: a swarm's vehicles take off together."""
        self.mission = mission
        self.options = options
        self.controller = host_controller
        self.rate_hz = options.rate_hz or mission.spec.control_rate_hz
        self.dt = 1.0 / self.rate_hz
        self.snapshot = FlightSnapshot(mission_duration_s=mission.duration_s)
        self._on_tick = on_tick
        self._overruns = 0
        self._max_tilt = 0.0
        self._low_batt_since: float | None = None
        self._fallback_since: float | None = None
        self._stops_sent = 0
        self._takeoffs_resent = 0
        self._health = LinkHealth()
        spec = mission.spec  # frozen: its limits are read once, not every tick
        fence = spec.geofence
        self._fence = (fence.x, fence.y, fence.z) if spec.simulation.model == "cf2" else None
        """Geofence bounds (x, y, z) as (low, high) [m]; None where it does not apply."""
        self._tilt_limit = units.rad(spec.max_tilt_deg)
        self._t0 = 0.0
        self._phase = "preflight"
        self._mission_t = 0.0
        """Mission time flown [s]: 0 during take-off, held at its last value during landing."""
        diag_cols = self._diagnostic_columns()
        self._truth = truth_source(link)
        if self._truth is not None:  # ground truth beside the estimate (design §9)
            diag_cols = [*diag_cols, *TRUTH_COLUMNS]
        meta = dict(meta or {})
        meta.update({
            "mission": {"name": mission.name, "path": mission.path, "duration_s": mission.duration_s},
            "uri": link.uri, "mode": options.mode.value, "controller": options.controller,
            "control_rate_hz": self.rate_hz,
        })
        if isinstance(link, SimulatorOptions):  # the simulated vehicle: its profile and every option
            meta["sitl"] = link.sitl_options()
        log_class = FlightLogWriter if log_file else FlightLogRecorder
        self.log = log_class(log_path, extra_columns=diag_cols, meta=meta)

    # --- helpers ------------------------------------------------------------------------------

    def _diagnostic_columns(self) -> list[str]:
        """Controller internals become CSV columns (fixed per controller class)."""
        return list(getattr(self.controller, "DIAGNOSTIC_KEYS", ())) if self.controller else []

    def _now(self) -> float:
        return self.link.now() - self._t0

    def _fresh_state(self) -> State:
        """The newest telemetry, or LinkLost; also samples the link health for this tick."""
        s = self.link.state()
        self._health = h = self.link.health()
        if s is None or h.telemetry_age_s > self.options.link_loss_timeout_s:
            raise LinkLost(f"no telemetry for {h.telemetry_age_s:.2f} s "
                           f"(limit {self.options.link_loss_timeout_s} s)")
        return s

    def _check_safety(self, s: State) -> None:
        # A finite sum means every term is finite (an inf or NaN term makes it inf or NaN);
        # only a sum that is not is searched term by term (the first such field is reported).
        if not math.isfinite(s.x_m + s.y_m + s.z_m + s.vx_mps + s.vy_mps + s.vz_mps + s.roll_rad
                             + s.pitch_rad + s.yaw_rad + s.wx_radps + s.wy_radps + s.wz_radps):
            for name in _STATE_FIELDS:
                if not math.isfinite(getattr(s, name)):  # NaN would pass every comparison below
                    raise SafetyAbort(f"non-finite state: {name} = {getattr(s, name)}",
                                      AbortKind.NON_FINITE)
        if self._fence is not None:
            (xlo, xhi), (ylo, yhi), (zlo, zhi) = self._fence
            if not (xlo <= s.x_m <= xhi and ylo <= s.y_m <= yhi and zlo <= s.z_m <= zhi):
                for axis, v, (lo, hi) in zip("xyz", (s.x_m, s.y_m, s.z_m), self._fence, strict=True):
                    if not lo <= v <= hi:
                        raise SafetyAbort(f"geofence: {axis} = {v:.3f} m outside [{lo}, {hi}]",
                                          AbortKind.GEOFENCE)
        tilt = tilt_rad(s)
        if tilt > self._max_tilt:
            self._max_tilt = tilt
        if tilt > self._tilt_limit:
            raise SafetyAbort(f"tilt {units.deg(tilt):.1f}° exceeds max_tilt_deg "
                              f"{self.mission.spec.max_tilt_deg}", AbortKind.TILT)
        if s.supervisor_info & (SUP_LOCKED | SUP_CRASHED):
            raise SafetyAbort("the firmware supervisor reports locked or crashed "
                              f"(supervisor.info = {s.supervisor_info:#06x})", AbortKind.SUPERVISOR)

    def _check_fallback(self, t: float, diag: dict[str, float] | None) -> None:
        """A fallback for one tick is a guard; one that persists means the law is not flying."""
        if not (diag and diag.get("fallback")):
            self._fallback_since = None
            return
        if self._fallback_since is None:
            self._fallback_since = t
        if t - self._fallback_since >= self.options.max_fallback_s:
            raise SafetyAbort(f"the position controller stayed in its fallback for "
                              f"{t - self._fallback_since:.2f} s (limit {self.options.max_fallback_s} s)",
                              AbortKind.FALLBACK)

    def _battery_low(self, s: State, t: float) -> bool:
        if not s.vbat_v < self.options.low_battery_v:  # NaN (unknown) never counts as low
            self._low_batt_since = None
            return False
        if self._low_batt_since is None:
            self._low_batt_since = t
        return t - self._low_batt_since >= self.options.low_battery_hold_s

    def _row(self, t: float, s: State, ref: Reference | None, cmd: AttitudeCommand | None,
             diag: dict[str, float] | None) -> dict[str, object]:
        h = self._health
        row: dict[str, object] = {
            "t_s": t, "phase": self._phase,
            "x_m": s.x_m, "y_m": s.y_m, "z_m": s.z_m,
            "vx_mps": s.vx_mps, "vy_mps": s.vy_mps, "vz_mps": s.vz_mps,
            "roll_rad": s.roll_rad, "pitch_rad": s.pitch_rad, "yaw_rad": s.yaw_rad,
            "wx_radps": s.wx_radps, "wy_radps": s.wy_radps, "wz_radps": s.wz_radps,
            "vbat_v": s.vbat_v, "supervisor_info": s.supervisor_info,
            "m1_cmd": s.motor_cmd[0], "m2_cmd": s.motor_cmd[1],
            "m3_cmd": s.motor_cmd[2], "m4_cmd": s.motor_cmd[3],
            "telemetry_age_s": h.telemetry_age_s, "latency_ms": h.latency_ms,
            "rx_rate_hz": h.rx_rate_hz, "tx_rate_hz": h.tx_rate_hz,
        }
        if ref is not None:
            row.update({"x_ref_m": ref.p[0], "y_ref_m": ref.p[1], "z_ref_m": ref.p[2],
                        "vx_ref_mps": ref.v[0], "vy_ref_mps": ref.v[1], "vz_ref_mps": ref.v[2],
                        "yaw_ref_rad": ref.yaw})
        if cmd is not None:
            row.update({"cmd_roll_rad": cmd.roll_rad, "cmd_pitch_rad": cmd.pitch_rad,
                        "cmd_yawrate_radps": cmd.yawrate_radps, "cmd_thrust_n": cmd.thrust_n})
        if diag:
            row.update(diag)
        if self._truth is not None:
            row.update(truth_row(self._truth()))
        return row

    def _publish(self, t: float, s: State, ref: Reference | None, mission_t: float) -> None:
        h = self._health
        self.snapshot = FlightSnapshot(t, self._phase, mission_t, self.mission.duration_s, s, ref,
                                       h.telemetry_age_s, h.latency_ms)
        if self._on_tick is not None:
            self._on_tick(self.snapshot)

    def _tick_times(self, t_start: float, duration: float):
        """Control-tick times from ``t_start`` for ``duration``; late ticks are skipped, not queued."""
        k = 0
        n = int(round(duration * self.rate_hz))
        while k <= n:
            t_k = t_start + k * self.dt
            self._sleep_until(self._t0 + t_k)
            now = self._now()
            if now - t_k > self.dt:
                skipped = int((now - t_k) / self.dt)
                self._overruns += skipped
                k += skipped
                continue
            yield t_k
            k += 1

    # --- phases -------------------------------------------------------------------------------

    def _wait_for_telemetry(self) -> State:
        deadline = time.monotonic() + self.options.telemetry_wait_s
        t_sim = self.link.now()
        while True:
            s = self.link.state()
            if s is not None:
                return s
            if time.monotonic() > deadline:
                raise LinkError(f"no telemetry from {self.link.uri} within "
                                f"{self.options.telemetry_wait_s} s")
            t_sim += 0.01
            self._sleep_until(t_sim)

    def _preflight(self) -> None:
        s = self._wait_for_telemetry()
        bad = s.supervisor_info & (SUP_LOCKED | SUP_CRASHED | SUP_TUMBLED)
        if bad:
            raise SafetyAbort(f"supervisor refuses flight (supervisor.info = {s.supervisor_info:#06x}:"
                              " locked, crashed or tumbled); reboot or recover the Crazyflie",
                              AbortKind.SUPERVISOR)
        if self.options.rest_s > 0:
            self._hl_phase("preflight", self.options.rest_s, None)
        if self.options.mode is Mode.ONBOARD:
            self.link.set_param("stabilizer.controller", CONTROLLER_IDS[self.options.controller])
        self.link.arm(True)
        # The RPYT commander ignores thrust until it has seen a zero-thrust setpoint.
        self.link.send_attitude(AttitudeCommand(0.0, 0.0, 0.0, 0.0))
        self.link.notify_setpoint_stop()
        self._wait_until_can_fly()

    def _wait_until_can_fly(self) -> None:
        """The high-level commander refuses a take-off until the supervisor allows flight.

        The supervisor is asked directly (its state moves at 25 Hz, faster than the logged
        bitfield), and "can fly" must hold on two reads 0.1 s apart: arming passes through
        states where it drops again for a few supervisor ticks.
        """
        t = self._now()
        deadline = t + self.options.arming_timeout_s
        since = None
        while True:
            self._fresh_state()
            info = self.link.supervisor_info()
            if info & SUP_CAN_FLY:
                since = t if since is None else since
                if t - since >= 0.1:
                    return
            else:
                since = None
            if t >= deadline:
                raise SafetyAbort(
                    f"the supervisor did not allow flight within {self.options.arming_timeout_s} s "
                    f"(supervisor.info = {info:#06x}); check arming and the battery", AbortKind.SUPERVISOR)
            t += 0.02
            self._sleep_until(self._t0 + t)

    def _take_off(self, height_m: float, duration_s: float) -> None:
        """The high-level take-off, watched. One the supervisor dropped is sent again, once: a
        vehicle still Landed from a flight before says "can fly", and 3 s after that landing
        (``supervisor.landedTimeout``) it passes through Reset, which stops the high-level plan
        and holds the motors off, so a take-off sent just then never lifts it. It ends on the
        ground with its motors stopped (the supervisor may still count it flying, for the 2 s
        after the last thrust) and can fly again a few supervisor ticks after the Reset."""
        target = self.mission.reference(0.0)
        hover = Reference(p=(target.p[0], target.p[1], height_m))
        for attempt in (1, 2):
            self.link.takeoff(height_m, duration_s)
            self._hl_phase("takeoff", duration_s + self.options.takeoff_settle_s, hover)
            s = self._fresh_state()
            if s.z_m >= 0.5 * height_m:
                return
            if attempt == 1 and not any(s.motor_cmd):
                self._takeoffs_resent += 1
                self._wait_until_can_fly()
                continue
            raise SafetyAbort(f"the take-off did not happen: z = {s.z_m:.3f} m after {duration_s} s "
                              f"(target {height_m} m, {attempt} take-off(s) sent)", AbortKind.TAKEOFF)

    def _hl_phase(self, phase: str, duration: float, ref_target: Reference | None) -> None:
        """Log and watch while the host sends no setpoints: at rest before arming, or while the
        high-level commander flies (take-off, landing)."""
        self._phase = phase
        t_start = self._now()
        for t in self._tick_times(t_start, duration):
            s = self._fresh_state()
            self._check_safety(s)
            self.log.write(self._row(t, s, ref_target, None, None))
            self._publish(t, s, ref_target, self._mission_t)

    def _fly_mission(self) -> str:
        self._phase = "mission"
        m = self.mission
        t_start = self._now()
        first = True
        idle = bool(m.idle_spans)
        for t in self._tick_times(t_start, m.duration_s):
            s = self._fresh_state()
            self._check_safety(s)
            tau = t - t_start
            self._mission_t = tau
            ref = m.reference(tau)
            cmd = None
            diag = None
            motors_off = idle and m.motors_off(tau)  # an ``idle`` segment: on the ground
            if motors_off:
                self.link.send_stop()
            elif self.options.mode is Mode.HOST:
                meas = measurement_from_state(s)
                if first:
                    self.controller.reset(meas)
                roll, pitch, yawrate, thrust, diag = self.controller.step(ref, meas, self.dt)
                cmd = AttitudeCommand(roll, pitch, yawrate, thrust)
                isfinite = math.isfinite
                if not (isfinite(roll) and isfinite(pitch) and isfinite(yawrate) and isfinite(thrust)):
                    raise SafetyAbort(f"controller produced a non-finite command {cmd}", AbortKind.NON_FINITE)
                self._check_fallback(t, diag)
                self.link.send_attitude(cmd)
            else:
                self.link.send_full_state(FullStateSetpoint(
                    *ref.p, *ref.v, *ref.a, yaw_rad=ref.yaw, yawrate_radps=ref.yaw_rate))
            first = motors_off  # after the motors were off the host controller starts afresh
            self.log.write(self._row(t, s, ref, cmd, diag))
            self._publish(t, s, ref, tau)
            if self._battery_low(s, t):
                return (f"battery below {self.options.low_battery_v} V for "
                        f"{self.options.low_battery_hold_s} s")
        return ""

    def _safe_stop(self) -> None:
        """Motors off, sent several times, then priority back to the high-level commander.

        A stop setpoint left as the last setpoint ages while the supervisor still counts the
        vehicle as flying (2 s after the last thrust): Flying → WarningLevelOut → Locked, and
        a real Crazyflie needs a reboot. After notify-setpoint-stop the stopped high-level
        commander feeds the watchdog with null setpoints (motors stay off), the supervisor goes
        Flying → Landed → Reset → ReadyToFly and the vehicle is ready for the next flight
        (firmware ``supervisor_state_machine.c``, ``crtp_commander_high_level.c``; see
        ``sitl/firmware/supervisor.py``). A failing link is not allowed to hide the outcome.
        """
        for _ in range(self.options.stop_repeats):
            try:
                self.link.send_stop()
            except Exception:  # noqa: BLE001 - the link may already be gone
                return
            self._stops_sent += 1
        try:
            self.link.notify_setpoint_stop()
        except Exception:  # noqa: BLE001 - as above
            pass

    def _wait_landed(self) -> None:
        """Keep the link open until the supervisor reports Landed (flying bit clear)."""
        t = self._now()
        deadline = t + self.options.landed_wait_s
        while t < deadline:
            try:
                if not self.link.supervisor_info() & SUP_FLYING:
                    return
            except Exception:  # noqa: BLE001 - reporting only; the stop is already sent
                return
            t += 0.1
            self._sleep_until(self._t0 + t)

    # --- entry point --------------------------------------------------------------------------

    def run(self) -> FlightResult:
        """Fly the mission; SIGINT, SIGTERM and SIGHUP end it with the safe stop (main thread)."""
        with _SignalsAsExceptions() as signals, collector_skips_objects_alive_at_start():
            return self._run(signals)

    def _run(self, signals: _SignalsAsExceptions) -> FlightResult:
        outcome, reason, kind = Outcome.COMPLETED, "", ""
        spec = self.mission.spec
        try:
            self._t0 = self.link.now()
            self._preflight()
            if self._start_gate is not None:
                self._start_gate()
            if spec.takeoff is not None:
                self._take_off(spec.takeoff.height_m, spec.takeoff.duration_s)
            early = self._fly_mission()
            if early:
                outcome, reason, kind = Outcome.ABORTED, early, AbortKind.BATTERY.value
            if spec.landing is not None:
                self.link.notify_setpoint_stop()
                self.link.land(spec.landing.height_m, spec.landing.duration_s)
                end = self.mission.reference(self.mission.duration_s)
                self._hl_phase("landing", spec.landing.duration_s + self.options.landing_settle_s,
                               Reference(p=(end.p[0], end.p[1], spec.landing.height_m)))
            self._safe_stop()
            if spec.landing is not None:
                self._wait_landed()
        except KeyboardInterrupt:
            signals.shield()
            outcome, reason = Outcome.INTERRUPTED, "interrupted by the user (Ctrl-C)"
            self._safe_stop()
        except Terminated as exc:
            signals.shield()
            outcome, reason = Outcome.TERMINATED, f"terminated by {exc}"
            self._safe_stop()
        except LinkLost as exc:
            outcome, reason = Outcome.LINK_LOST, f"link lost: {exc}"
            self._safe_stop()
        except LinkError as exc:
            outcome, reason = Outcome.LINK_LOST, f"link error: {exc}"
            self._safe_stop()
        except LandNow as exc:
            outcome, reason, kind = Outcome.ABORTED, str(exc), exc.kind.value
            outcome, reason = self._land_here(exc.hold_s, outcome, reason, signals)
        except SafetyAbort as exc:
            outcome, reason, kind = Outcome.ABORTED, str(exc), exc.kind.value
            self._safe_stop()
        except CfctlError as exc:
            signals.shield()
            self._safe_stop()
            self._close_after_error(f"error before or during flight: {exc}")
            raise
        except BaseException as exc:
            signals.shield()
            self._safe_stop()
            self._close_after_error(f"{type(exc).__name__}: {exc}")
            raise
        signals.shield()
        if outcome is not Outcome.ABORTED:
            kind = outcome.value
        self.log.close(outcome.value, reason=reason, kind=kind, overruns=self._overruns,
                       stop_setpoints_sent=self._stops_sent, takeoffs_resent=self._takeoffs_resent,
                       max_tilt_deg=units.deg(self._max_tilt), link=_health_dict(self.link))
        kept = self.log.flight_log() if isinstance(self.log, FlightLogRecorder) else None
        return FlightResult(outcome, reason, self.log.path, self.log.rows, self._overruns, self._max_tilt,
                            log=kept, kind=kind)

    def _land_here(self, hold_s: float, outcome: Outcome, reason: str,
                   signals: _SignalsAsExceptions) -> tuple[Outcome, str]:
        """`LandNow`: hold the present position for ``hold_s``, land below it, stop. Whatever
        ends it early (another rule, the link, an interrupt) ends in the safe stop; the outcome
        and reason say so."""
        try:
            s = self._fresh_state()
            if self._phase == "preflight" or not s.supervisor_info & SUP_FLYING:
                self._safe_stop()
                return outcome, reason
            self.link.notify_setpoint_stop()
            here = Reference(p=(s.x_m, s.y_m, s.z_m), yaw=s.yaw_rad)
            if hold_s > 0.0:
                self.link.go_to(s.x_m, s.y_m, s.z_m, s.yaw_rad, HOLD_SETTLE_S)
                self._hl_phase("hold", hold_s, here)
                s = self._fresh_state()
            landing = self.mission.spec.landing
            duration = max(landing.duration_s if landing else 2.0, s.z_m / LAND_SPEED_MPS)
            self.link.land(0.0, duration)
            self._hl_phase("landing", duration + self.options.landing_settle_s,
                           Reference(p=(s.x_m, s.y_m, 0.0), yaw=s.yaw_rad))
            self._safe_stop()
            self._wait_landed()
        except KeyboardInterrupt:
            signals.shield()
            self._safe_stop()
            return Outcome.INTERRUPTED, f"{reason}; interrupted while landing (Ctrl-C)"
        except Terminated as exc:
            signals.shield()
            self._safe_stop()
            return Outcome.TERMINATED, f"{reason}; terminated by {exc} while landing"
        except CfctlError as exc:
            self._safe_stop()
            return outcome, f"{reason}; the landing was cut short: {exc}"
        return outcome, reason

    def _close_after_error(self, reason: str) -> None:
        """Record the error in the sidecar; a sidecar that cannot be written must not hide it."""
        try:
            self.log.close(Outcome.ERROR.value, reason=reason, stop_setpoints_sent=self._stops_sent)
        except CfctlError:
            pass


@contextlib.contextmanager
def collector_skips_objects_alive_at_start():
    """For the flight, the objects that exist when it starts (modules, the link and its
    vehicle, the mission) are left out of the cyclic garbage collector's generations
    (`gc.freeze`): a full collection during the flight then traverses only what the flight
    created. They are handed back when it ends. Left alone when the process froze objects
    itself."""
    if gc.get_freeze_count():
        yield
        return
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()


def _health_dict(link: Link) -> dict[str, float]:
    try:
        h = link.health()
    except Exception:  # noqa: BLE001 - reporting only
        return {}
    return {"latency_ms": h.latency_ms, "rx_rate_hz": h.rx_rate_hz, "tx_rate_hz": h.tx_rate_hz,
            **h.extra}
