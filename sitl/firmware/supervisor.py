"""Supervisor: arming, flight permission, setpoint watchdog, tumble/crash, emergency stop.

FW ``supervisor.c``, ``supervisor_state_machine.c``, ``crtp_supervisor.c`` (protocol doc §14,
§15.3–15.4, model doc §5). The state machine is evaluated at 25 Hz (every 40th tick), one
transition per evaluation, first matching transition wins:

=====  ====================  ======  =======  =================================================
 #      state                 motors  can fly  transitions (priority order)
=====  ====================  ======  =======  =================================================
 0      NotInitialized        no      no       → 1
 1      PreFlChecksNotPassed  no      no       e-stop → 9; not tumbled → 2
 2      PreFlChecksPassed     no      no       e-stop → 9; tumbled → 1; armed → 3
 3      Arming                yes     no       e-stop → 9; tumbled/spin-up timeout/disarmed → 1; → 4
 4      ReadyToFly            yes     yes      e-stop → 9; tumbled/preflight timeout/disarmed → 1;
                                               flying → 5
 5      Flying                yes     yes      WDT timeout/e-stop → 9; tumbled → 11; disarmed → 7;
                                               WDT warning → 8; not flying → 6
 6      Landed                yes     yes      e-stop → 9; landed timeout/disarmed → 7; flying → 5
 7      Reset                 no      no       → 1
 8      WarningLevelOut       yes     yes      WDT timeout/tumbled/e-stop → 9; WDT ok → 5
 9      ExceptFreeFall        no      no       → 10
 10     Locked                no      no       (reboot)
 11     Crashed               no      no       not crashed and not tumbled → 1; e-stop → 10
=====  ====================  ======  =======  =================================================

Watchdog: setpoint age > 500 ms = warning (level out: roll = pitch = 0, yaw rate 0, x/y off,
thrust/z kept), > 2000 ms = timeout. "Flying" = some motor above idle within the last 2000 ms.
Tumbled: acc.z < 0.5 g for > 1000 ms or < −0.2 g for > 100 ms, timer reset by free fall (all
axes < 0.1 g). Auto-arming (CF2 default): entering state 1 from boot/reset/crash arms.
"""

from __future__ import annotations

import struct
from collections.abc import Callable

from sitl.firmware.types import NULL_SETPOINT, Attitude, Setpoint, mode_of

(NOT_INITIALIZED, PRE_FLIGHT_NOT_PASSED, PRE_FLIGHT_PASSED, ARMING, READY_TO_FLY, FLYING, LANDED,
 RESET, WARNING_LEVEL_OUT, EXCEPT_FREE_FALL, LOCKED, CRASHED) = range(12)

STATE_NAMES = ("NotInitialized", "PreFlChecksNotPassed", "PreFlChecksPassed", "Arming",
               "ReadyToFly", "Flying", "Landed", "Reset", "WarningLevelOut", "ExceptFreeFall",
               "Locked", "Crashed")

MOTORS_ALLOWED = frozenset((ARMING, READY_TO_FLY, FLYING, LANDED, WARNING_LEVEL_OUT))
CAN_FLY = frozenset((READY_TO_FLY, FLYING, LANDED, WARNING_LEVEL_OUT))

WDT_WARNING_MS = 500
WDT_TIMEOUT_MS = 2000
IS_FLYING_HYSTERESIS_MS = 2000
ESTOP_WDT_MS = 1000
SUPERVISOR_PERIOD_MS = 40


class Supervisor:
    """State machine + port 9. ``hl_bits()`` returns (active, finished, disabled) of the planner."""

    def __init__(self, send: Callable[[int, int, bytes], None],
                 hl_bits: Callable[[], tuple[bool, bool, bool]], auto_arm: bool = True) -> None:
        self._send = send
        self._hl_bits = hl_bits
        self.auto_arm = auto_arm
        self.state = NOT_INITIALIZED
        self.armed = False
        self.crashed = False
        self.tumbled = False
        self.is_flying = False
        self.estop_latched = False
        self.stop_param = 0
        """``stabilizer.stop``."""
        self.estop_wdt_last: int | None = None
        self.landed_timeout_ms = 3000
        self.preflight_timeout_ms = 30000
        self.spinup_timeout_ms = 2000
        self.tumble_check = 1
        self.crash_detect_g = 0.0
        self.acc_norm = 1.0
        self._tumble_start = 0
        self._state_since = 0
        self._armed_since = 0
        self.can_fly = False
        self.motors_allowed = False
        self.transitions: list[tuple[int, int, int]] = []
        """(tick, from, to) history, for tests and debugging."""

    # --- evaluation ----------------------------------------------------------------------------
    def _check_tumbled(self, now: int, ax: float, ay: float, az: float) -> bool:
        if not self.tumble_check:
            return False
        if abs(ax) < 0.1 and abs(ay) < 0.1 and abs(az) < 0.1:
            self._tumble_start = 0
        if az < 0.5:
            if self._tumble_start == 0:
                self._tumble_start = now
            dt = now - self._tumble_start
            if az < -0.2 and dt > 100:
                return True
            if dt > 1000:
                return True
        else:
            self._tumble_start = 0
        if self.crash_detect_g > 0.0 and abs(self.acc_norm - 1.0) > self.crash_detect_g:
            return True
        return False

    def estop(self, now: int) -> bool:
        if self.estop_latched or self.stop_param:
            return True
        last = self.estop_wdt_last
        return last is not None and now - last > ESTOP_WDT_MS

    def update(self, now: int, acc: tuple[float, float, float], setpoint_age_ms: int,
               last_motor_tick: int | None) -> None:
        """One 25 Hz evaluation. ``acc`` body specific force [g]."""
        ax, ay, az = acc
        self.acc_norm = (ax * ax + ay * ay + az * az) ** 0.5
        self.tumbled = self._check_tumbled(now, ax, ay, az)
        self.is_flying = last_motor_tick is not None and now - last_motor_tick < IS_FLYING_HYSTERESIS_MS
        s = self.state
        e = self.estop(now)
        t = self.tumbled
        new = s
        in_state = now - self._state_since
        if s == NOT_INITIALIZED:
            new = PRE_FLIGHT_NOT_PASSED
        elif s == PRE_FLIGHT_NOT_PASSED:
            new = EXCEPT_FREE_FALL if e else (PRE_FLIGHT_PASSED if not t else s)
        elif s == PRE_FLIGHT_PASSED:
            new = EXCEPT_FREE_FALL if e else (PRE_FLIGHT_NOT_PASSED if t else (ARMING if self.armed else s))
        elif s == ARMING:
            if e:
                new = EXCEPT_FREE_FALL
            elif t or in_state > self.spinup_timeout_ms or not self.armed:
                new = PRE_FLIGHT_NOT_PASSED
            else:
                new = READY_TO_FLY
        elif s == READY_TO_FLY:
            if e:
                new = EXCEPT_FREE_FALL
            elif now - self._armed_since > self.preflight_timeout_ms and not self.is_flying:
                # pre-flight timeout disarms; with auto-arming the system re-arms at once
                self.armed = False
                if self.auto_arm:
                    self._arm(now)
                new = PRE_FLIGHT_NOT_PASSED
            elif t or not self.armed:
                new = PRE_FLIGHT_NOT_PASSED
            elif self.is_flying:
                new = FLYING
        elif s == FLYING:
            if setpoint_age_ms > WDT_TIMEOUT_MS or e:
                new = EXCEPT_FREE_FALL
            elif t:
                new = CRASHED
            elif not self.armed:
                new = RESET
            elif setpoint_age_ms > WDT_WARNING_MS:
                new = WARNING_LEVEL_OUT
            elif not self.is_flying:
                new = LANDED
        elif s == LANDED:
            if e:
                new = EXCEPT_FREE_FALL
            elif in_state > self.landed_timeout_ms or not self.armed:
                new = RESET
            elif self.is_flying:
                new = FLYING
        elif s == RESET:
            new = PRE_FLIGHT_NOT_PASSED
        elif s == WARNING_LEVEL_OUT:
            if setpoint_age_ms > WDT_TIMEOUT_MS or t or e:
                new = EXCEPT_FREE_FALL
            elif setpoint_age_ms <= WDT_WARNING_MS:
                new = FLYING
        elif s == EXCEPT_FREE_FALL:
            new = LOCKED
        elif s == CRASHED:
            if e:
                new = LOCKED
            elif not self.crashed and not t:
                new = PRE_FLIGHT_NOT_PASSED
        if new != s:
            self._enter(now, s, new)

    def _enter(self, now: int, old: int, new: int) -> None:
        self.transitions.append((now, old, new))
        self.state = new
        self._state_since = now
        if new == CRASHED:
            self.crashed = True
        if new in (RESET, EXCEPT_FREE_FALL, LOCKED, CRASHED):
            self.armed = False
        if new == PRE_FLIGHT_NOT_PASSED and old in (NOT_INITIALIZED, RESET, CRASHED) and self.auto_arm:
            self._arm(now)
        self.can_fly = new in CAN_FLY
        self.motors_allowed = new in MOTORS_ALLOWED

    def _arm(self, now: int) -> None:
        if not self.armed:
            self._armed_since = now
        self.armed = True

    def override(self, sp: Setpoint) -> Setpoint:
        """Supervisor setpoint override (level out in WarningLevelOut; zero when motors are off)."""
        s = self.state
        if s == WARNING_LEVEL_OUT:
            m = sp.mode
            return Setpoint(timestamp=sp.timestamp, attitude=Attitude(0.0, 0.0, sp.attitude.yaw),
                            attitude_rate=Attitude(0.0, 0.0, 0.0),
                            attitude_quaternion=sp.attitude_quaternion, thrust=sp.thrust,
                            position=sp.position, velocity=sp.velocity,
                            acceleration=sp.acceleration, jerk=sp.jerk,
                            velocity_body=sp.velocity_body,
                            mode=mode_of(0, 0, m.z, 1, 1, 2, m.quat))
        if not self.motors_allowed:
            return NULL_SETPOINT
        return sp

    # --- bitfield and CRTP ---------------------------------------------------------------------
    def info(self) -> int:
        """``supervisor.info`` bitfield (protocol doc §14)."""
        s = self.state
        hl_active, hl_done, hl_disabled = self._hl_bits()
        bits = ((s == PRE_FLIGHT_PASSED), self.armed, self.auto_arm, self.can_fly,
                s in (FLYING, WARNING_LEVEL_OUT), self.tumbled, s == LOCKED,
                self.crashed, hl_active, hl_done, hl_disabled)
        return sum(1 << i for i, b in enumerate(bits) if b)

    def request_arming(self, now: int, do_arm: bool) -> bool:
        if self.state in (EXCEPT_FREE_FALL, LOCKED, CRASHED, RESET):
            return False
        if do_arm:
            self._arm(now)
        else:
            self.armed = False
        return True

    def request_crash_recovery(self) -> bool:
        if not self.crashed:
            return True
        if self.tumbled:
            return False
        self.crashed = False
        return True

    def handle(self, channel: int, data: bytes, now: int) -> None:
        """Port 9: channel 0 info queries, channel 1 commands; replies ``cmd|0x80``."""
        if not data:
            return
        cmd = data[0]
        if channel == 0:
            bf = self.info()
            if 0x01 <= cmd <= 0x0B:
                self._send(9, 0, bytes((cmd | 0x80, (bf >> (cmd - 1)) & 1)))
            elif cmd == 0x0C:
                self._send(9, 0, bytes((0x8C,)) + struct.pack("<H", bf))
        elif channel == 1:
            if cmd == 0x01 and len(data) >= 2:
                ok = self.request_arming(now, bool(data[1]))
                self._send(9, 1, bytes((0x81, int(ok), int(self.armed))))
            elif cmd == 0x02:
                ok = self.request_crash_recovery()
                self._send(9, 1, bytes((0x82, int(ok), int(not self.crashed))))
            elif cmd == 0x03:
                self.estop_latched = True
            elif cmd == 0x04:
                self.estop_wdt_last = now
