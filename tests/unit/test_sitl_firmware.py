"""Emulated firmware pieces, fed with cflib's own bytes: decoders, priorities, power stage."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest
from cflib.crazyflie.commander import Commander
from cflib.utils.encoding import compress_quaternion as cflib_compress
from cflib.utils.encoding import decompress_quaternion as cflib_decompress

from sitl.firmware.commander import PRIORITY_CRTP, PRIORITY_HIGHLEVEL
from sitl.firmware.power import PowerStage, invert_cubic
from sitl.firmware.setpoint import compress_quaternion, decompress_quaternion
from sitl.firmware.types import StabMode
from sitl.model import PROP_21_PLUS, ModelParams
from sitl.vehicle import VirtualCrazyflie


class _Wire:
    """A cflib ``Commander`` whose packets go straight into one vehicle's router."""

    def __init__(self, vehicle: VirtualCrazyflie, protocol: int = 12):
        self.vehicle = vehicle
        self.platform = type("P", (), {"get_protocol_version": lambda s: protocol})()
        self.commander = Commander(self)

    def send_packet(self, pk):
        self.vehicle.router.receive(pk.header, bytes(pk.data))


@pytest.fixture()
def wire():
    v = VirtualCrazyflie()
    v.step(200)  # supervisor armed, ready to fly
    return _Wire(v)


def _sp(w: _Wire):
    return w.vehicle.firmware.commander.setpoint


def test_rpyt_thrust_lock_deadband_cap_and_signs(wire):
    c = wire.commander
    c.send_setpoint(5.0, 3.0, 20.0, 30000)
    assert _sp(wire).thrust == 0.0  # locked: no zero-thrust packet yet
    c.send_setpoint(0, 0, 0, 0)
    c.send_setpoint(5.0, 3.0, 20.0, 999)
    assert _sp(wire).thrust == 0.0  # below 1000
    c.send_setpoint(5.0, 3.0, 20.0, 65000)
    sp = _sp(wire)
    assert sp.thrust == 60000.0
    assert sp.attitude.roll == pytest.approx(5.0)
    assert sp.attitude.pitch == pytest.approx(-3.0)  # cflib negates pitch: legacy sign on the wire
    assert sp.attitude_rate.yaw == pytest.approx(-20.0)  # firmware negates the yaw rate
    assert (sp.mode.roll, sp.mode.pitch, sp.mode.yaw, sp.mode.z) == (1, 1, 2, 0)


def test_rpyt_rate_mode_param(wire):
    wire.vehicle.params.set("flightmode.stabModeRoll", 0)
    wire.commander.send_setpoint(0, 0, 0, 0)
    wire.commander.send_setpoint(10.0, 0, 0, 20000)
    sp = _sp(wire)
    assert sp.mode.roll == StabMode.VELOCITY and sp.attitude_rate.roll == pytest.approx(10.0)


def test_generic_position_hover_velocity_manual(wire):
    c = wire.commander
    c.send_position_setpoint(1.0, -2.0, 0.5, 30.0)
    sp = _sp(wire)
    assert (sp.position.x, sp.position.y, sp.position.z, sp.attitude.yaw) == (1.0, -2.0, 0.5, 30.0)
    assert (sp.mode.x, sp.mode.y, sp.mode.z, sp.mode.yaw) == (1, 1, 1, 1)
    c.send_hover_setpoint(0.2, 0.1, 15.0, 0.4)
    sp = _sp(wire)
    assert sp.velocity_body and sp.attitude_rate.yaw == pytest.approx(15.0)  # protocol ≥ 9: no flip
    assert sp.position.z == pytest.approx(0.4) and sp.mode.x == StabMode.VELOCITY
    legacy = _Wire(wire.vehicle, protocol=8)
    with pytest.warns(DeprecationWarning):
        legacy.commander.send_velocity_world_setpoint(0.1, 0.2, 0.3, 15.0)
    # cflib ≤ 8 sends −yaw rate as type 1 and the firmware negates it back: CCW positive either way
    assert _sp(wire).attitude_rate.yaw == pytest.approx(15.0)
    c.send_setpoint_manual(4.0, 2.0, 10.0, 50.0, False)
    sp = _sp(wire)
    assert sp.thrust == int(10001 + 0.5 * 49999) and sp.attitude.pitch == pytest.approx(-2.0)
    c.send_stop_setpoint()
    sp = _sp(wire)
    assert sp.thrust == 0.0 and sp.mode.key() == (0,) * 7


def test_full_state_decoding_matches_cflib(wire):
    q = (0.1, -0.2, 0.3, math.sqrt(1 - 0.14))
    wire.commander.send_full_state_setpoint((1.0, 2.0, 0.5), (0.1, -0.2, 0.3), (1.0, 0.0, -1.0),
                                            q, 0.1, -0.2, 0.3)
    sp = _sp(wire)
    assert (sp.position.x, sp.position.y, sp.position.z) == (1.0, 2.0, 0.5)
    assert (sp.velocity.x, sp.velocity.y, sp.velocity.z) == (0.1, -0.2, 0.3)
    assert sp.acceleration.z == -1.0
    ref = cflib_decompress(cflib_compress(q))
    got = sp.attitude_quaternion
    np.testing.assert_allclose((got.x, got.y, got.z, got.w), ref, atol=1e-12)
    assert sp.attitude_rate.yaw == pytest.approx(math.degrees(0.3))  # millirad/s on the wire
    assert (sp.mode.x, sp.mode.quat, sp.mode.yaw) == (1, 1, 0)


def test_quaternion_compression_roundtrip_against_cflib():
    rng = np.random.default_rng(1)
    for _ in range(50):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        assert compress_quaternion(tuple(q)) == cflib_compress(q)
        d = decompress_quaternion(cflib_compress(q))
        np.testing.assert_allclose((d.x, d.y, d.z, d.w), cflib_decompress(cflib_compress(q)), atol=1e-12)


def test_priorities_crtp_blocks_highlevel_until_notify_stop(wire):
    cmd = wire.vehicle.firmware.commander
    wire.commander.send_position_setpoint(0, 0, 0.3, 0)
    assert cmd.active_priority == PRIORITY_CRTP
    assert not cmd.submit(PRIORITY_HIGHLEVEL)  # HL ignored
    wire.commander.send_notify_setpoint_stop()
    assert cmd.active_priority == PRIORITY_HIGHLEVEL
    assert cmd.submit(PRIORITY_HIGHLEVEL)


def test_legacy_mixer_signs_and_cap():
    ps = PowerStage(ModelParams(), compensate=False)
    ps.mix_legacy(30000, 1000, 0, 0)  # roll right: right motors (M1, M2) lower
    assert ps.req == (29500, 29500, 30500, 30500)
    ps.mix_legacy(30000, 0, 1000, 0)  # legacy pitch up: front motors (M1, M4) higher
    assert ps.req == (30500, 29500, 29500, 30500)
    ps.mix_legacy(30000, 0, 0, 1000)  # yaw output: +M1 +M3
    assert ps.req == (31000, 29000, 31000, 29000)
    ps.mix_legacy(65000, 0, 4000, 0)  # saturation: all shifted down, differences kept
    pwm = ps.output()
    assert max(pwm) == 65535 and pwm[0] - pwm[1] == 4000


def test_force_torque_mixer_signs():
    ps = PowerStage(ModelParams(), compensate=False)
    ps.mix_force_torque(0.28, 0.0, 0.0, 0.0)
    assert len(set(ps.req)) == 1 and ps.req[0] == int(0.07 / 0.12 * 65535)
    ps.mix_force_torque(0.28, 1e-3, 0.0, 0.0)  # +τx (right-handed roll) → left motors up
    assert ps.req[2] > ps.req[1] and ps.req[3] > ps.req[0]
    ps.mix_force_torque(0.28, 0.0, 1e-3, 0.0)  # +τy (nose down) → rear motors up
    assert ps.req[1] > ps.req[0] and ps.req[2] > ps.req[3]
    ps.mix_force_torque(0.28, 0.0, 0.0, 1e-4)  # +τz (CCW) → CW props M2, M4 up
    assert ps.req[1] > ps.req[0] and ps.req[3] > ps.req[2]


def test_battery_compensation_inverts_the_firmware_curve_and_dead_zone():
    ps = PowerStage(ModelParams())
    ps.vbat_filtered = 3.9
    for f in (0.02, 0.0711, 0.11):
        cmd = int(f / 0.12 * 65535)
        pwm = ps.compensated(cmd)
        assert PROP_21_PLUS.force(pwm / 65535 * 3.9) == pytest.approx(f, rel=2e-4)
    assert ps.compensated(6999) == 0  # below THRUST_MIN = 0.0128 N ↔ ≈7000
    assert invert_cubic(PROP_21_PLUS, 0.12) == pytest.approx(3.08, abs=0.01)


def test_stabilizer_controller_param_reads_back_selected_id():
    v = VirtualCrazyflie()
    v.step(1)
    assert v.params.get("stabilizer.controller") == 1
    v.params.set("stabilizer.controller", 6)  # no OOT controller installed: reverts
    v.step(1)
    assert v.params.get("stabilizer.controller") == 1
    v.params.set("stabilizer.controller", 0)
    v.step(1)
    assert v.params.get("stabilizer.controller") == 1
    assert v.params.var("deck.bcFlow2").read_only and v.params.get("deck.bcFlow2") == 1
    assert v.params.var("supervisor.landedTimeout").persistent


def test_log_types_follow_the_firmware():
    v = VirtualCrazyflie()
    v.step(100)
    from sitl.firmware import registry as r
    types = {"stateEstimate.x": r.LOG_FLOAT, "motor.m1": r.LOG_UINT16, "motor.m1req": r.LOG_INT32,
             "pm.vbatMV": r.LOG_UINT16, "pm.state": r.LOG_INT8, "supervisor.info": r.LOG_UINT16,
             "stateEstimateZ.x": r.LOG_INT16, "stateEstimateZ.quat": r.LOG_UINT32,
             "sys.canfly": r.LOG_UINT8, "gyro.x": r.LOG_FLOAT, "acc.z": r.LOG_FLOAT}
    for name, t in types.items():
        assert v.log.var(name).ctype == t, name
    assert v.log.get("acc.z") == pytest.approx(1.0)  # resting on the floor: +1 g
    assert 3.9 < v.log.get("pm.vbat") < 4.25
    vbat32 = struct.unpack("<f", struct.pack("<f", v.log.get("pm.vbat")))[0]
    assert v.log.get("pm.vbatMV") == int(vbat32 * 1000)


def test_pid_resets_on_zero_thrust_and_on_mode_change_and_uses_legacy_pitch_rate():
    from sitl.firmware.pid import PidController
    from sitl.firmware.types import Attitude, Setpoint, Vec3, mode_of

    class Est:
        x = y = z = vx = vy = vz = 0.0
        roll = pitch = yaw = 0.0
        gyro_x = gyro_z = 0.0
        gyro_y = 10.0  # right-handed +10 °/s = nose going down

    pid, est = PidController(), Est()
    att = Setpoint(attitude=Attitude(5.0, 0.0, 0.0), thrust=30000.0, mode=mode_of(0, 0, 0, 1, 1, 2, 0))
    for tick in range(2, 40, 2):
        pid.update(att, est, tick)
    assert pid.pid_roll.integ > 0.1 and pid.roll_rate.integ > 0.5
    assert pid.pitch_rate.prev_measured == -10.0  # the rate loop measures −gyro.y
    assert pid.pitch > 0  # … and answers a nose-down rate with a legacy nose-up command
    pos = Setpoint(position=Vec3(0.0, 0.0, 1.0), mode=mode_of(1, 1, 1, 0, 0, 1, 0))
    pid.update(pos, est, 40)  # mode change: everything restarts from zero
    # (one 2 ms integration step after the reset)
    assert abs(pid.pid_roll.integ) <= 0.002 * 25 and abs(pid.roll_rate.integ) < 0.5
    pid.update(Setpoint(attitude=Attitude(5.0, 0.0, 0.0), thrust=0.0, mode=att.mode), est, 42)
    assert (pid.roll, pid.pitch, pid.yaw, pid.thrust) == (0, 0, 0, 0.0)
    assert pid.pid_roll.integ == 0.0 and pid.roll_rate.integ == 0.0 and pid.vel_z.integ == 0.0
