"""The emulated firmware: the 1 kHz stabilizer loop and the services around it.

One `Firmware.tick` is one iteration of FW ``stabilizer.c`` (docs/protocol.md §15.1):

1. apply a pending ``stabilizer.controller`` change;
2. every 10 ms: power management (battery → ``pm.vbat``, motor supply) and — if the supervisor
   allows flight — the high-level commander (priority HIGHLEVEL);
3. fetch the commander's setpoint (all-zero if flight is not allowed);
4. every 40 ms: the supervisor state machine (25 Hz);
5. supervisor setpoint override (level out / zero);
6. controller: stock PID (``stabilizer.controller`` = 1) or the out-of-tree slot (6);
7. if motors are allowed: power distribution → battery compensation → cap → PWM; else motors off.

CRTP services registered on the router: 3 (RPYT), 6 (localization), 7 (generic setpoints),
8 (high-level commander), 9 (supervisor).
"""

from __future__ import annotations

import math

from sitl.battery import Battery
from sitl.dynamics import RigidBody
from sitl.firmware.commander import Commander
from sitl.firmware.crtp import CrtpRouter
from sitl.firmware.estimator import Estimator, has_flow_deck
from sitl.firmware.hlcommander import DISABLED, HighLevelCommander
from sitl.firmware.localization import Localization
from sitl.firmware.memories import MEM_TYPE_TRAJ, stock_memories
from sitl.firmware.oot import CONTROLLER_ID_OOT, OotController
from sitl.firmware.pid import PidController
from sitl.firmware.pm import PM_PERIOD_MS, PowerManagement
from sitl.firmware.power import PowerStage
from sitl.firmware.registry import LogRegistry, ParamRegistry
from sitl.firmware.setpoint import GenericDecoder, RpytDecoder
from sitl.firmware.supervisor import SUPERVISOR_PERIOD_MS, WARNING_LEVEL_OUT, Supervisor
from sitl.firmware.tables import PlatformState, register_tables
from sitl.firmware.types import (
    NULL_SETPOINT,
    ZERO_CONTROL,
    Attitude,
    Control,
    ControlMode,
    Quaternion,
    Sensors,
    State,
    Vec3,
)
from sitl.model import ModelParams, ThrustMode
from sitl.motors import Motors

CONTROLLER_ID_PID = 1
_LEGACY, _FORCE_TORQUE = ControlMode.LEGACY, ControlMode.FORCE_TORQUE  # compared on every OOT tick


class Firmware:
    """Everything that runs on the Crazyflie's STM32, wired to the physics it senses and drives."""

    def __init__(self, model: ModelParams, body: RigidBody, motors: Motors, battery: Battery,
                 router: CrtpRouter, estimator: Estimator,
                 oot_controller: OotController | None = None) -> None:
        self.model = model
        self.body = body
        self.motors = motors
        self.router = router
        self.now = 0
        """Tick counter = ms since boot."""
        self.estimator = estimator
        self.pm = PowerManagement(battery)
        self.commander = Commander(lambda: self.now)
        self.rpyt = RpytDecoder(self.commander)
        self.generic = GenericDecoder(self.commander)
        self.supervisor = Supervisor(router.send, self._hl_bits)
        self.memories = stock_memories(flow_deck=has_flow_deck(estimator))
        """Memory elements served on port 4; the trajectory memory's bytes feed the planner."""
        traj_memory = next(m for m in self.memories if m.mem_type == MEM_TYPE_TRAJ)
        self.hl = HighLevelCommander(self.commander, router.send, lambda: self.now,
                                     lambda: self.supervisor.can_fly, self._hl_estimate,
                                     traj_memory.data)
        self.localization = Localization(self._loc_supervisor, lambda: self.now)
        self.pid = PidController()
        self.rpyt.on_althold_start = lambda: self.pid.reset_position(0.0, 0.0, 0.0)
        self.power = PowerStage(model, compensate=model.thrust_mode is not ThrustMode.IDEAL)
        self.oot: OotController | None = oot_controller
        self.controller_param = 0
        """``stabilizer.controller`` as read back (the active id after the first tick)."""
        self.controller_id = 0
        self._pending_controller: int | None = 0
        self._explicit_controller = False
        self.estimator_param = 0
        self.control: Control = ZERO_CONTROL
        """Last output of the out-of-tree controller."""
        self.setpoint = NULL_SETPOINT
        """Setpoint the controller used on the last tick (log ``ctrltarget.*``)."""
        self._pwm_sent: tuple[int, int, int, int] | None = None
        self._pwm_active = False
        self.en_high_level = 0
        """``commander.enHighLevel``: deprecated, default 0, stored but without effect (``commander.c``)."""
        router.register(3, self.rpyt.handle)
        router.register(6, self.localization.handle)
        router.register(7, self.generic.handle)
        router.register(8, self.hl.handle)
        router.register(9, lambda ch, data: self.supervisor.handle(ch, data, self.now))
        self.platform_state = PlatformState()
        self.motor_power_set = {"enable": 0, "m1": 0, "m2": 0, "m3": 0, "m4": 0}
        """``motorPowerSet.*``: enable 1 = each motor its own ratio, 2 = all motors m1."""
        self.log = LogRegistry()
        self.params = ParamRegistry()
        register_tables(self)

    # --- wiring helpers ------------------------------------------------------------------------
    def _hl_bits(self) -> tuple[bool, bool, bool]:
        hl = self.hl
        return hl.active, hl.traj_finished(), hl.state == DISABLED

    def _hl_estimate(self):
        e = self.estimator
        e.update(self.now)
        return (e.x, e.y, e.z), (e.vx, e.vy, e.vz), math.radians(e.yaw)

    def _loc_supervisor(self, kind: int) -> None:
        self.supervisor.handle(1, bytes((kind,)), self.now)

    # --- controller selection ------------------------------------------------------------------
    def set_oot_controller(self, controller: OotController | None) -> None:
        """Install (or, with None, remove) the out-of-tree controller.

        Like booting a firmware built with ``CONFIG_CONTROLLER_OOT=y``: unless
        ``stabilizer.controller`` was written explicitly, auto-selection runs again on the next
        tick (and picks the new controller). Removing the active one falls back to the PID.
        """
        self.oot = controller
        if not self._explicit_controller or (controller is None and self.controller_id == CONTROLLER_ID_OOT):
            self._pending_controller = 0
        elif self.controller_id == CONTROLLER_ID_OOT:
            self._pending_controller = CONTROLLER_ID_OOT
            self.controller_id = 0  # re-initialise the new controller

    def request_controller(self, value: int) -> None:
        """``stabilizer.controller`` write; takes effect on the next tick."""
        self._pending_controller = int(value)
        self._explicit_controller = True

    def _apply_controller(self) -> None:
        want = self._pending_controller
        self._pending_controller = None
        if want == 0:
            want = CONTROLLER_ID_OOT if self.oot is not None else CONTROLLER_ID_PID
        if want == CONTROLLER_ID_OOT and self.oot is None:
            want = self.controller_id or CONTROLLER_ID_PID
        if want not in (CONTROLLER_ID_PID, CONTROLLER_ID_OOT):
            want = self.controller_id or CONTROLLER_ID_PID  # Mellinger/INDI/… are not emulated
        if want != self.controller_id:
            if want == CONTROLLER_ID_PID:
                self.pid.init()
            else:
                self.oot.init()  # type: ignore[union-attr]
                self.oot.test()  # type: ignore[union-attr]
                self.control = ZERO_CONTROL
        self.controller_id = want
        self.controller_param = want

    # --- OOT inputs ----------------------------------------------------------------------------
    def state_t(self) -> State:
        """The estimate as ``state_t`` (firmware units)."""
        e = self.estimator
        q = Quaternion(*e.quaternion())
        acc = Vec3(*e.acc_world())
        return State(Attitude(e.roll, e.pitch, e.yaw), q, Vec3(e.x, e.y, e.z), Vec3(e.vx, e.vy, e.vz), acc)

    def sensors_t(self) -> Sensors:
        """IMU as ``sensorData_t``: acc [g], gyro [deg/s] (body frame)."""
        e = self.estimator
        return Sensors(Vec3(*e.acc_body()), Vec3(e.gyro_x, e.gyro_y, e.gyro_z),
                       interrupt_timestamp=self.now * 1000)

    # --- the loop --------------------------------------------------------------------------------
    def tick(self, now: int) -> None:
        """One 1 kHz stabilizer iteration at tick ``now`` [ms since boot]."""
        self.now = now
        if self._pending_controller is not None:
            self._apply_controller()
        elif now & 1 and self.controller_id == CONTROLLER_ID_PID:
            # Odd tick with the PID: nothing is scheduled (HL commander, power management and
            # supervisor run on multiples of 10 and 40 ms) and the PID's outputs change only at
            # 500 Hz (``control.thrust`` is copied from the same value), so the last PWM stands.
            power = self.power
            power.vbat_filtered += power.vbat_gain * (self.pm.vbat - power.vbat_filtered)
            if power.pwm is not self._pwm_sent:
                self._set_pwm(power.pwm, now)
            return
        sup = self.supervisor
        est = self.estimator
        if now % PM_PERIOD_MS == 0:
            motors = self.motors
            motors.set_vbat(self.pm.update(now, motors.commanded_thrust()))
            if sup.can_fly:
                self.hl.update()
            else:
                self.hl.block()
        sp = self.commander.setpoint if sup.can_fly else NULL_SETPOINT
        if now % SUPERVISOR_PERIOD_MS == 0:
            est.update(now)
            sup.update(now, est.acc_body(), self.commander.age_ms(now), self._pwm_active)
        motors_allowed = sup.motors_allowed
        if not motors_allowed or sup.state == WARNING_LEVEL_OUT:
            sp = sup.override(sp)
        self.setpoint = sp
        power = self.power
        power.vbat_filtered += power.vbat_gain * (self.pm.vbat - power.vbat_filtered)
        est.update(now)
        if self.controller_id == CONTROLLER_ID_PID:
            pid = self.pid
            pid.update(sp, est, now)
            if motors_allowed:
                power.mix_legacy(pid.thrust, pid.roll, pid.pitch, pid.yaw)
                pwm = power.output()
            else:
                power.stop()
                pwm = power.pwm
        else:
            c = self.oot.update(sp, self.sensors_t(), self.state_t(), now)  # type: ignore[union-attr]
            self.control = c
            if motors_allowed:
                mode = c.mode
                if mode == _LEGACY:
                    power.mix_legacy(c.thrust, c.roll, c.pitch, c.yaw)
                elif mode == _FORCE_TORQUE:
                    power.mix_force_torque(c.thrust_si, c.torque_x, c.torque_y, c.torque_z)
                else:
                    power.mix_force(c.normalized_forces)
                pwm = power.output()
            else:
                power.stop()
                pwm = power.pwm
        self._set_pwm(pwm, now)

    def _set_pwm(self, pwm: tuple[int, int, int, int], now: int) -> None:
        mp = self.motor_power_set
        enable = mp["enable"]
        if enable:
            if enable == 1:  # motors.c motorsSetRatio: the override replaces every ratio, even a stop
                pwm = (mp["m1"], mp["m2"], mp["m3"], mp["m4"])
            elif enable == 2:
                pwm = (mp["m1"],) * 4
        m1, m2, m3, m4 = pwm
        idle = self.power.idle_thrust
        self._pwm_sent = pwm
        self._pwm_active = m1 > idle or m2 > idle or m3 > idle or m4 > idle
        self.motors.set_pwm(m1, m2, m3, m4)
