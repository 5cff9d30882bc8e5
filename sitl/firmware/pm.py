"""Power management (FW ``pm_stm32f4.c``): battery voltage measurement, charge level, low power.

Runs every 10 ms: draws the present motor load (the thrust the motors' PWM makes at steady state,
`sitl.motors.Motors.commanded_thrust`) from the `Battery`, feeds the new terminal
voltage to the motors (physics) and to ``pm.vbat`` (firmware). ``pm.state`` becomes 3 (low
power) after ``pm.lowVoltage`` has been undercut for 5 s; it only signals — no automatic landing.
"""

from __future__ import annotations

from sitl.battery import Battery

LIPO_CHARGE_CURVE_V = (3.00, 3.78, 3.83, 3.87, 3.89, 3.92, 3.96, 4.00, 4.04, 4.10)
"""Voltage [V] at 0 %, 10 % … 90 % charge (FW ``pm_stm32f4.c`` ``LiPoTypicalChargeCurve``)."""


def battery_level_percent(vbat: float) -> int:
    """``pm.batteryLevel`` [%]: ``pmBatteryChargeFromVoltage`` × 10, so 0…90 in 10 % steps."""
    curve = LIPO_CHARGE_CURVE_V
    if vbat < curve[0]:
        return 0
    if vbat > curve[9]:
        return 90
    charge = 0
    while vbat > curve[charge]:
        charge += 1
    return 10 * charge


PM_BATTERY, PM_CHARGING, PM_CHARGED, PM_LOW_POWER, PM_SHUTDOWN = 0, 1, 2, 3, 4
PM_PERIOD_MS = 10
LOW_VOLTAGE_TIME_MS = 5000


class PowerManagement:
    def __init__(self, battery: Battery) -> None:
        self.battery = battery
        self.vbat = battery.vbat
        self.low_voltage = 3.2
        self.critical_low_voltage = 3.0
        self.state = PM_BATTERY
        self._low_since: int | None = None

    def update(self, now: int, total_thrust_n: float) -> float:
        """One 10 ms step; returns the measured battery voltage [V]."""
        v = self.battery.update(PM_PERIOD_MS / 1000.0, total_thrust_n)
        self.vbat = v
        if v < self.low_voltage:
            if self._low_since is None:
                self._low_since = now
            if now - self._low_since > LOW_VOLTAGE_TIME_MS:
                self.state = PM_LOW_POWER
        else:
            self._low_since = None
            if self.state == PM_LOW_POWER:
                self.state = PM_BATTERY
        return v

    @property
    def level_percent(self) -> int:
        return battery_level_percent(self.vbat)
