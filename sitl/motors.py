"""Motors and propellers: PWM → motor voltage → static thrust → first-order lag → u1 and M.

Layout (docs/model.md §2.1, body x forward, y left, z up, seen from above):
M1 front-right (+x, −y) CCW, M2 rear-right (−x, −y) CW, M3 rear-left (−x, +y) CCW,
M4 front-left (+x, +y) CW. With lever a = arm·cos45° and yaw ratio k:

    u1 = f1 + f2 + f3 + f4                         [N]
    Mx = a (−f1 − f2 + f3 + f4)                    [N·m]
    My = a (−f1 + f2 + f3 − f4)                    [N·m] (positive = nose down)
    Mz = k (−f1 + f2 − f3 + f4)                    [N·m] (CCW props push the body CW)

Static thrust: PWM ratio (quantised to ``pwm_bits``) × V_bat through the fitted propeller's
cubic (`ThrustMode.LEGACY`/`MATCHED`) or linearly (`ThrustMode.IDEAL`). The lag is integrated
exactly: f ← f + (f_ss − f)(1 − e^{−h/τ}), with τ = τ_up while the thrust rises and τ_down
while it falls (brushed drivers cannot brake, so spin-down has its own constant: FW
``tools/system_id`` README; docs/model.md §1.5). The curves, the lag gain and the PWM duty are
`cfcore.powertrain`'s, the functions `cfctl identify` fits with.

Real-vehicle differences (`make_motors` picks `FaultyMotors` only when one is set, so the plain
vehicle's tick is unchanged):

* per-motor thrust factor e_i (``motor_eff`` × (1 − LOSS) of ``prop_damage``): the static thrust of
  motor i is e_i·F(V_i), so its lagged thrust f_i and its reaction torque k·f_i both scale by e_i
  (a worn motor or a cut propeller moves less air for the same voltage: less thrust and less drag
  torque alike);
* centre of gravity off the motor-plane centre by r_c (a ``point_mass``): the motors sit at
  r_i − r_c from it, so the thrust u1 gains the moment (−r_c) × (u1 e_z), Mx += −r_c,y·u1,
  My += r_c,x·u1 (r_c,z adds none: the thrust is along body z).
"""

from __future__ import annotations

import math

from cfcore.powertrain import lag_alpha, pwm_timer
from sitl.model import KF_HOVER, ModelParams, ThrustMode


class Motors:
    """Four brushed motors. `set_pwm` when the firmware output changes, `step` once per tick."""

    __slots__ = ("f1", "f2", "f3", "f4", "ss1", "ss2", "ss3", "ss4", "pwm", "vbat",
                 "u1", "mx", "my", "mz", "_alpha_up", "_alpha_down", "_lever", "_k",
                 "_mode", "_prop", "_shift", "_scale", "_tmax", "_inv_kf")

    def __init__(self, params: ModelParams, h: float, vbat: float) -> None:
        self.f1 = self.f2 = self.f3 = self.f4 = 0.0
        self.ss1 = self.ss2 = self.ss3 = self.ss4 = 0.0
        self.pwm = (0, 0, 0, 0)
        self.vbat = vbat
        self.u1 = self.mx = self.my = self.mz = 0.0
        tau_up = params.motor_tau_s
        tau_down = params.motor_tau_down_s or tau_up
        self._alpha_up = lag_alpha(h, tau_up)
        self._alpha_down = lag_alpha(h, tau_down)
        self._lever = params.lever_m
        self._k = params.yaw_torque_ratio_m
        self._mode = params.thrust_mode
        self._prop = params.real_prop if params.thrust_mode is ThrustMode.LEGACY else params.firmware_prop
        bits = params.pwm_bits
        if not 1 <= bits <= 16:
            raise ValueError(f"pwm_bits must be 1…16, got {bits}")
        self._shift, self._scale = pwm_timer(bits)
        self._tmax = params.firmware_prop.thrust_max_n
        self._inv_kf = 1.0 / KF_HOVER

    def duty(self, pwm: int) -> float:
        """PWM ratio 0…65535 → duty cycle 0…1 after the hardware's quantisation."""
        return (pwm >> self._shift) * self._scale

    def static_force(self, pwm: int) -> float:
        """Steady-state thrust [N] of one motor at PWM ``pwm`` and the present V_bat."""
        if pwm <= 0:
            return 0.0
        d = self.duty(pwm)
        if self._mode is ThrustMode.IDEAL:
            return d * self._tmax
        return self._prop.force(d * self.vbat)

    def set_pwm(self, m1: int, m2: int, m3: int, m4: int) -> None:
        """New motor PWM ratios (``motor.m1…m4``); re-evaluates the static thrusts."""
        if self._mode is ThrustMode.IDEAL:
            sf = self.static_force
            self.ss1, self.ss2, self.ss3, self.ss4 = sf(m1), sf(m2), sf(m3), sf(m4)
            self.pwm = (m1, m2, m3, m4)
            return
        # inlined `static_force` for the cubic props (the hot path)
        pr = self._prop
        c0, c1, c2, c3 = pr.c0, pr.c1, pr.c2, pr.c3
        sh = self._shift
        k = self._scale * self.vbat
        v = (m1 >> sh) * k
        f = c0 + v * (c1 + v * (c2 + v * c3)) if m1 > 0 else 0.0
        self.ss1 = f if f > 0.0 else 0.0
        v = (m2 >> sh) * k
        f = c0 + v * (c1 + v * (c2 + v * c3)) if m2 > 0 else 0.0
        self.ss2 = f if f > 0.0 else 0.0
        v = (m3 >> sh) * k
        f = c0 + v * (c1 + v * (c2 + v * c3)) if m3 > 0 else 0.0
        self.ss3 = f if f > 0.0 else 0.0
        v = (m4 >> sh) * k
        f = c0 + v * (c1 + v * (c2 + v * c3)) if m4 > 0 else 0.0
        self.ss4 = f if f > 0.0 else 0.0
        self.pwm = (m1, m2, m3, m4)

    def set_vbat(self, vbat: float) -> None:
        """Battery terminal voltage changed [V]."""
        if vbat == self.vbat:
            return
        self.vbat = vbat
        if self._mode is not ThrustMode.IDEAL:
            # `static_force` of the four PWMs, inlined (every 10 ms): the same expressions —
            # duty first, then × V_bat — through the prop's cubic, clamped at 0
            pr = self._prop
            c0, c1, c2, c3 = pr.c0, pr.c1, pr.c2, pr.c3
            sh, sc = self._shift, self._scale
            out = []
            for m in self.pwm:
                if m <= 0:
                    out.append(0.0)
                    continue
                v = ((m >> sh) * sc) * vbat
                f = c0 + v * (c1 + v * (c2 + v * c3))
                out.append(f if f > 0.0 else 0.0)
            self.ss1, self.ss2, self.ss3, self.ss4 = out

    def step(self) -> None:
        """Advance the lag by one tick and update u1 [N] and M [N·m]."""
        up, down = self._alpha_up, self._alpha_down
        f1, f2, f3, f4 = self.f1, self.f2, self.f3, self.f4
        if up == down:
            f1 += (self.ss1 - f1) * up
            f2 += (self.ss2 - f2) * up
            f3 += (self.ss3 - f3) * up
            f4 += (self.ss4 - f4) * up
        else:  # spin-up and spin-down with their own time constants
            d = self.ss1 - f1
            f1 += d * (up if d > 0.0 else down)
            d = self.ss2 - f2
            f2 += d * (up if d > 0.0 else down)
            d = self.ss3 - f3
            f3 += d * (up if d > 0.0 else down)
            d = self.ss4 - f4
            f4 += d * (up if d > 0.0 else down)
        self.f1 = f1
        self.f2 = f2
        self.f3 = f3
        self.f4 = f4
        a = self._lever
        self.u1 = f1 + f2 + f3 + f4
        self.mx = a * (f3 + f4 - f1 - f2)
        self.my = a * (f2 + f3 - f1 - f4)
        self.mz = self._k * (f2 + f4 - f1 - f3)

    def commanded_thrust(self) -> float:
        """Σ of the four static thrusts [N]: what the present PWM makes at steady state, the load
        the battery's current follows. A PWM-driven brushed motor draws its current at the
        command (at spin-up it draws more, with no back-EMF yet), not after the rotor's lag:
        the real voltage falls with the logged PWM, not with the thrust (docs/model.md §1.8)."""
        return self.ss1 + self.ss2 + self.ss3 + self.ss4

    def rotor_speed_sum(self) -> float:
        """Σω_i [rad/s] of the four rotors, ω_i = √(f_i / kf) with kf at hover (docs/model.md §1.4(c))."""
        s = math.sqrt
        k = self._inv_kf
        return s(self.f1 * k) + s(self.f2 * k) + s(self.f3 * k) + s(self.f4 * k)

    @property
    def forces(self) -> tuple[float, float, float, float]:
        """Present thrust of M1…M4 [N]."""
        return (self.f1, self.f2, self.f3, self.f4)


class FaultyMotors(Motors):
    """`Motors` with per-motor thrust factors and/or a centre of gravity off the motor-plane
    centre (module docstring): the static thrusts are scaled where they are computed, the CG
    moment is added after the lag."""

    __slots__ = ("_e1", "_e2", "_e3", "_e4", "_cgx", "_cgy")

    def __init__(self, params: ModelParams, h: float, vbat: float) -> None:
        super().__init__(params, h, vbat)
        self._e1, self._e2, self._e3, self._e4 = params.thrust_factors or (1.0, 1.0, 1.0, 1.0)
        cx, cy, _ = params.rigid_body()[4]
        self._cgx, self._cgy = cx, cy

    def _scale_static(self) -> None:
        self.ss1 *= self._e1
        self.ss2 *= self._e2
        self.ss3 *= self._e3
        self.ss4 *= self._e4

    def static_force(self, pwm: int) -> float:  # one motor, unscaled: which motor is unknown here
        return Motors.static_force(self, pwm)

    def set_pwm(self, m1: int, m2: int, m3: int, m4: int) -> None:
        Motors.set_pwm(self, m1, m2, m3, m4)
        self._scale_static()

    def set_vbat(self, vbat: float) -> None:
        if vbat == self.vbat:
            return
        Motors.set_vbat(self, vbat)
        if self._mode is ThrustMode.IDEAL:  # the ideal map does not depend on V_bat: nothing rescaled
            return
        self._scale_static()

    def step(self) -> None:
        Motors.step(self)
        u1 = self.u1
        self.mx -= self._cgy * u1
        self.my += self._cgx * u1


def make_motors(params: ModelParams, h: float, vbat: float) -> Motors:
    """The motors ``params`` describe: `FaultyMotors` with a thrust factor ≠ 1 or a point mass,
    the plain `Motors` otherwise."""
    if params.thrust_factors is None and not params.point_mass[0]:
        return Motors(params, h, vbat)
    return FaultyMotors(params, h, vbat)
