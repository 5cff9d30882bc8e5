"""The one place where SI quantities meet firmware units and sign conventions.

Everything in cfctl works in SI units, radians, a z-up world frame, a body frame with x forward,
y left, z up and right-handed ZYX Euler angles (the paper's R). The Crazyflie firmware and cflib
use degrees, a 16-bit thrust command, millimetres, half floats and two legacy sign flips:

* ``stateEstimate.pitch`` / ``stabilizer.pitch`` are published inverted (positive = nose up);
* cflib's ``send_setpoint`` negates the pitch it is given, so its *argument* is right-handed
  (positive = nose down = towards +x), and the firmware negates the RPYT yaw-rate field, so a
  positive ``send_setpoint`` yaw rate turns the vehicle clockwise seen from above.

Every conversion across that boundary lives here, so each sign flip is written exactly once.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

G = 9.81
"""Gravitational acceleration [m/s²] used by the firmware (``GRAVITY_MAGNITUDE``)."""

UINT16_MAX = 65535
RPYT_THRUST_CAP = 60000
"""The legacy RPYT commander clamps the thrust field to this value."""
RPYT_THRUST_DEADBAND = 1000
"""RPYT thrust below this is treated as zero by the firmware."""


RAD2DEG = 180.0 / math.pi
"""Degrees per radian: the factor the firmware's own degree arithmetic uses (the emulated firmware
multiplies by it per tick; `deg` for everything else)."""
DEG2RAD = math.pi / 180.0
"""Radians per degree (see `RAD2DEG`)."""


def deg(x_rad: float) -> float:
    """Radians to degrees."""
    return x_rad * RAD2DEG


def rad(x_deg: float) -> float:
    """Degrees to radians."""
    return x_deg * DEG2RAD


def mm(x_m: float) -> float:
    """Metres to millimetres."""
    return x_m * 1000.0


def metres(x_mm: float) -> float:
    """Millimetres to metres."""
    return x_mm / 1000.0


def grams_force(x_n: float) -> float:
    """Newtons to grams-force (the unit thrust and current tables are written in; g = `G`)."""
    return x_n / G * 1000.0


def newtons(x_gf: float) -> float:
    """Grams-force to newtons (the inverse of `grams_force`)."""
    return x_gf / 1000.0 * G


def volts(x_mv: float) -> float:
    """Millivolts to volts (``pm.vbatMV``)."""
    return x_mv / 1000.0


def mps2(x_g: float) -> float:
    """Accelerations in g (``acc.*``, the firmware's IMU unit) to m/s²."""
    return x_g * G


def fp16(x: float) -> float:
    """Round a value through IEEE half precision, as a ``LOG_FP16`` variable is sent."""
    return struct.unpack("<e", struct.pack("<e", x))[0]


def float32(x: float) -> float:
    """Round a value through IEEE single precision, as every firmware float is stored."""
    return struct.unpack("<f", struct.pack("<f", x))[0]


def wrap_pi(a: float) -> float:
    """Wrap an angle to [-π, π)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


# --- pitch and yaw-rate conventions --------------------------------------------------------------

def pitch_from_firmware(pitch_legacy_deg: float) -> float:
    """Firmware's published pitch (deg, nose up positive) → right-handed pitch θ [rad]."""
    return -rad(pitch_legacy_deg)


def pitch_to_firmware(theta_rad: float) -> float:
    """Right-handed pitch θ [rad] → firmware's legacy pitch [deg] (nose up positive)."""
    return -deg(theta_rad)


# --- thrust map ------------------------------------------------------------------------------------

@dataclass(frozen=True)
class ThrustMap:
    """Command ↔ force map of the firmware's battery-compensated motor path.

    Since firmware 2025.09 the per-motor command c ∈ [0, 65535] means a force
    F = c / 65535 · ``thrust_max_n`` (2025.12.1 and later: 0.12 N per motor), below
    ``thrust_min_n`` the motor is off. The collective thrust field of an RPYT setpoint is given
    to every motor, so the total thrust is ``motor_count`` times the per-motor force.
    """

    thrust_max_n: float = 0.12
    """Per-motor force at command 65535 [N] (firmware ``THRUST_MAX``)."""
    thrust_min_n: float = 0.01281757839
    """Per-motor force below which the motor is switched off [N] (firmware ``THRUST_MIN``)."""
    motor_count: int = 4

    def total_n_to_cmd(self, thrust_n: float) -> int:
        """Total thrust [N] → collective thrust command (rounded, clamped to 0…65535)."""
        if not math.isfinite(thrust_n) or thrust_n <= 0.0:
            return 0
        c = round(thrust_n / (self.motor_count * self.thrust_max_n) * UINT16_MAX)
        return max(0, min(UINT16_MAX, c))

    def cmd_to_total_n(self, cmd: float) -> float:
        """Collective thrust command → total thrust [N], ignoring the dead zone."""
        return cmd / UINT16_MAX * self.motor_count * self.thrust_max_n

    def motor_cmd_to_n(self, cmd: float) -> float:
        """One motor's command (0…65535) → its commanded force [N], dead zone included."""
        f = min(max(cmd, 0.0), UINT16_MAX) / UINT16_MAX * self.thrust_max_n
        return f if f >= self.thrust_min_n else 0.0

    def motor_n_to_cmd(self, force_n: float) -> float:
        """One motor's force [N] → its (unclamped, fractional) command."""
        return force_n / self.thrust_max_n * UINT16_MAX

    @property
    def max_total_n(self) -> float:
        """Largest total thrust an RPYT setpoint can ask for [N] (thrust field capped at 60000)."""
        return self.cmd_to_total_n(RPYT_THRUST_CAP)


DEFAULT_THRUST_MAP = ThrustMap()


# --- commands -------------------------------------------------------------------------------------

@dataclass(frozen=True)
class RpytArgs:
    """Arguments of cflib ``Commander.send_setpoint`` (its units and its sign conventions)."""

    roll_deg: float
    pitch_deg: float
    yawrate_deg: float
    thrust: int


def rpyt_from_si(roll_rad: float, pitch_rad: float, yawrate_radps: float, thrust_n: float,
                 thrust_map: ThrustMap = DEFAULT_THRUST_MAP) -> RpytArgs:
    """Right-handed attitude command in SI → cflib ``send_setpoint`` arguments.

    ``send_setpoint`` negates the pitch on the wire and the firmware expects the legacy
    (nose-up) sign, so the argument is the right-handed θ in degrees. The firmware negates the
    yaw-rate field, so a counter-clockwise ψ̇ is sent as a negative yaw rate.
    """
    return RpytArgs(
        roll_deg=deg(roll_rad),
        pitch_deg=deg(pitch_rad),
        yawrate_deg=-deg(yawrate_radps),
        thrust=thrust_map.total_n_to_cmd(thrust_n),
    )


def yaw_quaternion(yaw_rad: float) -> tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) of a pure yaw rotation."""
    return (0.0, 0.0, math.sin(0.5 * yaw_rad), math.cos(0.5 * yaw_rad))


def euler_from_quaternion(qx: float, qy: float, qz: float, qw: float) -> tuple[float, float, float]:
    """Unit quaternion (x, y, z, w) → right-handed ZYX Euler angles (roll, pitch, yaw) [rad]."""
    roll = math.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
    s = max(-1.0, min(1.0, 2.0 * (qw * qy - qz * qx)))
    pitch = math.asin(s)
    yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    return roll, pitch, yaw


def quaternion_from_euler(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """Right-handed ZYX Euler angles [rad] → unit quaternion (x, y, z, w)."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    )
