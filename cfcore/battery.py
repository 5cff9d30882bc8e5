"""1-cell LiPo battery of a Crazyflie 2.x: open-circuit voltage vs charge, ohmic drop, one
polarisation RC branch, coulomb counting (docs/model.md §1.7, §1.8).

    I     = I_motors(total thrust) + I_extra                 (BC2015 thrust/current table,
                                                              docs/model.md §1.4(a), §1.7; no-load
                                                              0.24 A included, + decks)
    dQ/dt = −I,  SoC = Q / Q_eff
    dv1/dt = (R1·I − v1) / τ1                                 (polarisation: extra sag over seconds,
                                                              recovery after landing)
    V_bat = V_oc(SoC^γ) − R0·I − v1                           (V_oc: the firmware's charge table;
                                                              γ warps its charge axis)

The thrust is what the motor commands make at steady state (the simulator's
`Motors.commanded_thrust`; the logged PWM's, where a fit has it): the current follows the PWM at
once, not the rotors' lag. V_bat is what the firmware measures as ``pm.vbat`` and what the motors
get (duty × V_bat). With R1 = 0, I_extra = 0 and γ = 1 this is the ohmic model V_oc − R·I. The
RC branch is stepped exactly for a held current (zero-order hold): v1 ← a·v1 + (1 − a)·R1·I,
a = e^(−dt/τ1).

The simulator steps this model (`sitl.battery`) and ``cfctl identify`` fits it
(`cfcore.battery_fit`): one model, so a fitted vehicle flies the battery it was fitted with.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass

import numpy as np

from cfcore.units import grams_force

BATTERY_TABLE_V: tuple[float, ...] = (3.00, 3.78, 3.83, 3.87, 3.89, 3.92, 3.96, 4.00, 4.04, 4.10, 4.20)
"""Open-circuit voltage [V] at 0, 10, …, 100 % charge (FW ``pm_stm32f4.c`` table; 100 % = 4.2 V
full charge, FW ``motors.c`` comment)."""

CURRENT_TABLE: tuple[tuple[float, float], ...] = (
    (0.0, 0.24), (1.6, 0.37), (4.8, 0.56), (10.9, 0.94), (17.3, 1.37), (24.4, 1.83), (32.8, 2.39),
    (41.7, 3.06), (51.9, 3.88), (57.9, 4.44), (80.0, 6.0))
"""Battery current [A] vs total thrust [g] (BC2015 table, no-load 0.24 A; last row extrapolated)."""

PM_PERIOD_S = 0.01
"""The firmware's power-management period, at which the battery is stepped [s] (FW ``pm_stm32f4.c``)."""


@dataclass(frozen=True)
class BatteryParams:
    """The pack's parameters, named as the vehicle files' keys (``sitl://`` options). Defaults: the
    simulator's (docs/model.md §1.8)."""

    r_int: float = 0.20
    """Ohmic (instantaneous) internal resistance R0 [Ω]."""
    r1: float = 0.06
    """Polarisation resistance R1 [Ω]; 0 = no branch."""
    tau1: float = 6.4
    """Polarisation time constant τ1 = R1·C1 [s]."""
    capacity_mah: float = 250.0
    """Effective capacity [mAh]."""
    soc_exponent: float = 1.0
    """γ of V_oc = table(SoC^γ); 1 = the firmware's table as it is."""
    extra_current: float = 0.0
    """Current of decks and anything else not in the BC2015 table [A]."""


FIT_KEYS = ("r_int", "r1", "tau1", "capacity_mah", "soc_exponent")
"""The parameters a fit may vary (all positive: fitted in log space)."""


def _interp(xs: tuple[float, ...], ys: tuple[float, ...], x: float) -> float:
    if x <= xs[0]:
        return ys[0]
    if x >= xs[-1]:
        return ys[-1]
    i = bisect_right(xs, x) - 1
    t = (x - xs[i]) / (xs[i + 1] - xs[i])
    return ys[i] + t * (ys[i + 1] - ys[i])


_SOC = tuple(i / 10.0 for i in range(len(BATTERY_TABLE_V)))
_THRUST_G = tuple(t for t, _ in CURRENT_TABLE)
_CURRENT_A = tuple(a for _, a in CURRENT_TABLE)


def open_circuit_voltage(soc: float) -> float:
    """V_oc [V] at state of charge ``soc`` (0…1), interpolated in the firmware's charge table."""
    return _interp(_SOC, BATTERY_TABLE_V, soc)


def soc_at_open_circuit_voltage(v_oc: float) -> float:
    """The state of charge 0…1 whose V_oc is ``v_oc`` (inverse of `open_circuit_voltage`; the
    table is strictly increasing; clamped to 0…1)."""
    return _interp(BATTERY_TABLE_V, _SOC, v_oc)


def current_draw(total_thrust_n: float) -> float:
    """Battery current [A] at a total thrust [N] (BC2015, interpolated; 0.24 A at no thrust)."""
    return _interp(_THRUST_G, _CURRENT_A, grams_force(total_thrust_n))


def soc_from_rest_voltage(v_rest: float, p: BatteryParams) -> float:
    """State of charge of a pack that reads ``v_rest`` [V] at rest (motors off, electronics on,
    polarisation settled): V_oc = v_rest + (R0 + R1)·I_idle, through the warped table."""
    i_idle = current_draw(0.0) + p.extra_current
    w = soc_at_open_circuit_voltage(v_rest + (p.r_int + p.r1) * i_idle)
    gamma = p.soc_exponent
    return w if gamma == 1.0 else w ** (1.0 / gamma)


class Battery:
    """State of charge, polarisation and terminal voltage; `update` once per power-management
    period (`PM_PERIOD_S`)."""

    __slots__ = ("soc", "vbat", "current_a", "v1", "_r0", "_r1", "_tau1", "_extra_a", "_cap_as",
                 "_gamma", "_dt", "_a")

    def __init__(self, p: BatteryParams, soc0: float) -> None:
        self.soc = soc0
        self._r0 = p.r_int
        self._r1 = p.r1
        self._tau1 = p.tau1
        self._extra_a = p.extra_current
        self._cap_as = p.capacity_mah * 3.6
        self._gamma = p.soc_exponent
        self._dt = -1.0
        self._a = 0.0
        self.current_a = current_draw(0.0) + self._extra_a
        self.v1 = self._r1 * self.current_a
        """Polarisation voltage [V], settled at the idle current (the pack has rested)."""
        self.vbat = self.open_circuit_voltage() - self._r0 * self.current_a - self.v1

    def open_circuit_voltage(self) -> float:
        """V_oc [V] at the present charge: the firmware's table at SoC^γ (γ = 1: the table)."""
        s = self.soc
        return open_circuit_voltage(s if self._gamma == 1.0 else s ** self._gamma)

    def update(self, dt_s: float, total_thrust_n: float) -> float:
        """Draw the current of ``total_thrust_n`` for ``dt_s`` [s]; return V_bat [V]."""
        i = current_draw(total_thrust_n) + self._extra_a
        self.current_a = i
        self.soc = max(0.0, self.soc - i * dt_s / self._cap_as)
        if dt_s != self._dt:  # the period is fixed in a flight: one exp per run
            self._dt = dt_s
            self._a = math.exp(-dt_s / self._tau1) if self._tau1 > 0.0 else 0.0
        a = self._a
        self.v1 = a * self.v1 + (1.0 - a) * self._r1 * i
        s = self.soc
        v_oc = open_circuit_voltage(s if self._gamma == 1.0 else s ** self._gamma)
        self.vbat = v_oc - self._r0 * i - self.v1
        return self.vbat


def simulate_vbat(thrust_n: np.ndarray, p: BatteryParams, v_rest: float, dt_s: float = PM_PERIOD_S) -> np.ndarray:
    """V_bat per sample of a pack that reads ``v_rest`` at rest, driven by the total thrust
    ``thrust_n`` [N] per sample (0 with the motors off), one sample per ``dt_s``."""
    b = Battery(p, soc_from_rest_voltage(v_rest, p))
    update = b.update
    return np.fromiter((update(dt_s, f) for f in thrust_n.tolist()), float, len(thrust_n))
