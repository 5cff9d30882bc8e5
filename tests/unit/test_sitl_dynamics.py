"""Rigid-body physics facts: free fall, torque-free spin, hot path = reference RK4, ground."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest

from sitl.config import SitlConfig
from sitl.dynamics import RigidBody, attitude_sincos, rk4_reference
from sitl.model import ModelParams
from sitl.vehicle import VirtualCrazyflie

P = ModelParams()


def _rot(ph: float, th: float, ps: float) -> np.ndarray:
    """The paper's R (ZYX)."""
    c, s = math.cos, math.sin
    return np.array([
        [c(th) * c(ps), c(ps) * s(ph) * s(th) - c(ph) * s(ps), s(ph) * s(ps) + c(ph) * c(ps) * s(th)],
        [c(th) * s(ps), c(ph) * c(ps) + s(ph) * s(th) * s(ps), c(ph) * s(th) * s(ps) - c(ps) * s(ph)],
        [-s(th), c(th) * s(ph), c(ph) * c(th)]])


def test_free_fall_with_motors_off_is_minus_g():
    v = VirtualCrazyflie(SitlConfig.from_uri("sitl://?profile=ideal&z0=2.0"))
    v.step(300)
    t = 0.3
    s = v.true_state()
    np.testing.assert_allclose(s.z, 2.0 - 0.5 * P.g * t * t, rtol=0, atol=1e-9)
    np.testing.assert_allclose(s.vz, -P.g * t, rtol=0, atol=1e-9)
    assert v.log.get("motor.m1") == 0
    # accelerometer reads free fall (specific force 0 g); world acceleration −1 g
    assert abs(v.log.get("acc.z")) < 1e-6
    np.testing.assert_allclose(v.log.get("stateEstimate.az"), -1.0, atol=1e-6)


def test_torque_free_spin_conserves_angular_momentum():
    b = RigidBody(P, z=10.0)
    b.set_state(roll=0.05, pitch=-0.03, yaw=0.2, p=0.4, q=-0.3, r=6.0, on_ground=False)

    def momentum():
        inertia = np.diag([P.ixx, P.iyy, P.izz])
        return _rot(b.ph, b.th, b.ps) @ inertia @ np.array([b.p, b.q, b.r])

    def energy():
        return 0.5 * (P.ixx * b.p ** 2 + P.iyy * b.q ** 2 + P.izz * b.r ** 2)

    l0, e0 = momentum(), energy()
    for _ in range(3000):  # 3 s at 1 kHz, gravity only
        b.step(0.001, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, P.g)  # D1 = +g e_z cancels gravity: no fall
    np.testing.assert_allclose(momentum(), l0, rtol=0, atol=1e-7 * np.linalg.norm(l0))
    assert abs(energy() - e0) < 1e-8 * e0
    assert abs(b.p - 0.4) > 1e-2  # Ω itself precessed (Ixx ≠ Iyy ≠ Izz)


def test_hot_path_matches_reference_rk4():
    b = RigidBody(P, z=1.0)
    b.set_state(vx=0.3, vy=-0.2, vz=0.1, roll=0.2, pitch=-0.1, yaw=1.0, p=1.0, q=-2.0, r=0.5,
                on_ground=False)
    s = (b.x, b.y, b.z, b.vx, b.vy, b.vz, b.ph, b.th, b.ps, b.p, b.q, b.r)
    u1, m, d1, d2 = 0.31, (1e-5, -2e-5, 3e-6), (0.1, -0.2, 0.3), (0.5, 0.4, -0.3)
    ref = rk4_reference(s, 0.001, u1, m, d1, d2, P)
    b.step(0.001, u1, *m, *d1, *d2)
    got = (b.x, b.y, b.z, b.vx, b.vy, b.vz, b.ph, b.th, b.ps, b.p, b.q, b.r)
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-14)


def _bits(values) -> list[bytes]:
    """Exact float identity (tells −0.0 from 0.0; NaN equals NaN)."""
    return [struct.pack("<d", v) for v in values]


def _body_state(b: RigidBody) -> tuple[float, ...]:
    return (b.x, b.y, b.z, b.vx, b.vy, b.vz, b.ph, b.th, b.ps, b.p, b.q, b.r)


def test_attitude_sincos_returns_exactly_what_math_does():
    """The memo is keyed by the angle objects: equal values that are other objects (0.0 after
    −0.0) are recomputed, so the signs of zero and NaN come out as math.sin/cos give them."""
    for angles in ((0.0, 0.0, 0.0), (-0.0, -0.0, -0.0), (float("nan"), 0.1, -0.2), (0.3, -0.2, 1.0)):
        ref = [f(a) for a in angles for f in (math.sin, math.cos)]
        assert _bits(attitude_sincos(*angles)) == _bits(ref)
        assert _bits(attitude_sincos(*angles)) == _bits(ref)  # the memo's answer
    assert _bits(attitude_sincos(-0.0, 0.0, 0.0)[:1]) == _bits([-0.0])
    assert _bits(attitude_sincos(float(0), 0.0, 0.0)[:1]) == _bits([0.0])


def _drag_d1(b: RigidBody, c, d1):
    """D1 plus the body drag R (−c ∘ Rᵀ v), as the vehicle added it before the step took the drag."""
    sph, cph = math.sin(b.ph), math.cos(b.ph)
    sth, cth = math.sin(b.th), math.cos(b.th)
    sps, cps = math.sin(b.ps), math.cos(b.ps)
    r00, r01, r02 = cth * cps, cps * sph * sth - cph * sps, sph * sps + cph * cps * sth
    r10, r11, r12 = cth * sps, cph * cps + sph * sth * sps, cph * sth * sps - cps * sph
    r20, r21, r22 = -sth, cth * sph, cph * cth
    vx, vy, vz = b.vx, b.vy, b.vz
    fx = -c[0] * (r00 * vx + r10 * vy + r20 * vz)
    fy = -c[1] * (r01 * vx + r11 * vy + r21 * vz)
    fz = -c[2] * (r02 * vx + r12 * vy + r22 * vz)
    return (d1[0] + (r00 * fx + r01 * fy + r02 * fz), d1[1] + (r10 * fx + r11 * fy + r12 * fz),
            d1[2] + (r20 * fx + r21 * fy + r22 * fz))


@pytest.mark.parametrize("on_ground", [False, True])
def test_step_with_drag_and_a_memo_hit_is_bit_identical_to_the_plain_step(on_ground):
    """The drag folded into the step and the first stage's sin/cos taken from `attitude_sincos`
    give the bits of the plain step with the drag added to D1 beforehand."""
    state = dict(x=0.1, y=0.2, z=0.0 if on_ground else 1.0, vx=0.0 if on_ground else 0.3,
                 vy=-0.0 if on_ground else -0.2, vz=0.0 if on_ground else 0.1, roll=0.2, pitch=-0.1,
                 yaw=1.0, p=1.0, q=-2.0, r=0.5, on_ground=on_ground)
    c, d1, d2 = (0.007, 0.006, 0.009), (0.1, -0.2, 0.3), (0.5, 0.4, -0.3)
    for u1 in (0.31, 0.9 * P.weight_n):
        folded, plain = RigidBody(P), RigidBody(P)
        folded.set_state(**state)
        plain.set_state(**state)
        attitude_sincos(folded.ph, folded.th, folded.ps)  # as the estimator's specific force does
        expect_d1 = _drag_d1(plain, c, d1)
        attitude_sincos(0.0, 0.0, 0.0)
        plain.step(0.001, u1, 1e-5, -2e-5, 3e-6, *expect_d1, *d2)
        attitude_sincos(folded.ph, folded.th, folded.ps)
        folded.step(0.001, u1, 1e-5, -2e-5, 3e-6, *d1, *d2, drag=c)
        assert _bits(_body_state(folded)) == _bits(_body_state(plain))
        assert folded.on_ground == plain.on_ground
        assert _bits(folded.d1) == _bits(expect_d1)


def test_translational_eq3_direction_of_thrust():
    """Positive θ (nose down) tilts thrust towards +x, positive φ towards −y (paper's R)."""
    b = RigidBody(P, z=1.0)
    b.set_state(pitch=0.1, on_ground=False)
    b.step(0.001, P.weight_n, 0, 0, 0)
    assert b.vx > 0 and abs(b.vy) < 1e-15
    b = RigidBody(P, z=1.0)
    b.set_state(roll=0.1, on_ground=False)
    b.step(0.001, P.weight_n, 0, 0, 0)
    assert b.vy < 0 and abs(b.vx) < 1e-15


def test_ground_contact_rests_and_lifts_off():
    b = RigidBody(P)
    assert b.on_ground
    for _ in range(100):
        b.step(0.001, 0.9 * P.weight_n, 1e-5, 0.0, 0.0)  # below weight: sits still
    assert (b.z, b.vz, b.ph, b.p) == (0.0, 0.0, 0.0, 0.0)
    for _ in range(100):
        b.step(0.001, 1.2 * P.weight_n, 0.0, 0.0, 0.0)
    assert not b.on_ground and b.z > 0 and b.vz > 0
    for _ in range(2000):
        b.step(0.001, 0.0, 0.0, 0.0, 0.0)  # falls back: never below the floor
        assert b.z >= 0.0
    assert b.on_ground and b.vz == 0.0


def test_motor_map_lag_and_torque_signs():
    from sitl.motors import Motors

    m = Motors(P, 0.001, 4.0)
    for pwm in (0, 255, 256, 20000, 39000, 65535):
        m.set_pwm(pwm, pwm, pwm, pwm)
        assert m.ss1 == m.static_force(pwm)
    v = (39000 >> 8) / 256 * 4.0  # 8-bit PWM, duty × V_bat
    assert m.static_force(39000) == P.real_prop.force(v)
    m.set_pwm(40000, 40000, 40000, 40000)
    m.step()
    assert m.f1 == pytest.approx(m.ss1 * (1 - math.exp(-0.001 / 0.07)), rel=1e-12)
    m = Motors(P, 0.001, 4.0)
    m.set_pwm(40000, 0, 0, 0)  # M1 (front-right, CCW) alone: right side up, nose up, CW reaction
    for _ in range(100):
        m.step()
    assert m.mx < 0 and m.my < 0 and m.mz < 0
    assert m.mz == pytest.approx(-P.yaw_torque_ratio_m * m.f1)
