"""The Kalman estimator's output on a seeded, scripted flight, pinned to a recorded reference.

The sensors + EKF (`sitl.firmware.estimator_kalman.KalmanEstimator`) are driven by a scripted
true motion (no vehicle, controller or link in the loop, so only the estimator and its sensors
decide the result): 1 s on the floor with a ``kalman.resetEstimation`` at 0.5 s, a climb to 0.5 m,
a hover with a yaw turn, a 1 m step in x (tilt and body rates consistent with the acceleration), a
lateral disturbance force, a sway in y. Every 100 ms the published estimate, the filtered IMU and
the filter's state, attitude and variances are compared with the reference recorded from the
straightforward implementation (commit 3001540, before the speed-ups): a restructured
computation may differ by floating-point rounding only.

Re-record (only for a change that is meant to alter the results, with its justification):
``python -m tests.unit.test_sitl_kalman_reference``.
"""

from __future__ import annotations

import math
import struct
from pathlib import Path

import numpy as np
import pytest

from sitl.firmware.estimator_kalman import KalmanEstimator
from sitl.sensors.extpos import ExtPosParams
from sitl.sensors.flow import FlowParams
from sitl.sensors.imu import ImuParams
from sitl.sensors.zrange import RangeParams

REFERENCE = Path(__file__).with_name("data") / "kalman_reference.npz"
G = 9.81
DURATION_MS = 8000
SAMPLE_MS = 100
CASES = {
    "flowdeck": dict(seed=1, extpos=None, imu=ImuParams()),
    "flowdeck_mocap_bias": dict(seed=7, extpos=ExtPosParams(),
                                imu=ImuParams(gyro_bias0=0.3, noise_scale=2.0)),
}


class _TrueBody:
    """The attributes of `sitl.dynamics.RigidBody` the estimator and its sensors read."""

    __slots__ = ("x", "y", "z", "vx", "vy", "vz", "ph", "th", "ps", "p", "q", "r", "on_ground", "fz_body")


def _smooth(t: float, t0: float, dur: float) -> tuple[float, float, float]:
    """Minimum-jerk 0 → 1 over [t0, t0 + dur]: value, first and second derivative [1/s, 1/s²]."""
    s = min(max((t - t0) / dur, 0.0), 1.0)
    if s <= 0.0 or s >= 1.0:
        return s, 0.0, 0.0
    return (10 * s**3 - 15 * s**4 + 6 * s**5, (30 * s**2 - 60 * s**3 + 30 * s**4) / dur,
            (60 * s - 180 * s**2 + 120 * s**3) / dur**2)


def _attitude(t: float) -> tuple[float, float, float]:
    """Roll, pitch, yaw [rad] of the scripted motion (tilt from the horizontal acceleration)."""
    _, _, ax = _smooth(t, 4.0, 1.5)
    _, _, ay = _smooth(t, 6.0, 1.2)
    ax, ay = ax, -0.6 * ay
    yaw = 0.4 * _smooth(t, 2.5, 1.0)[0]
    c, s = math.cos(yaw), math.sin(yaw)
    ab_x, ab_y = c * ax + s * ay, -s * ax + c * ay  # acceleration in the yawed frame
    return math.atan2(-ab_y, G), math.atan2(ab_x, G), yaw


def _truth(body: _TrueBody, t: float) -> tuple[float, float, float]:
    """Set the true state at t [s]; returns the disturbance force per mass D1 [m/s², world]."""
    z, vz, az = _smooth(t, 1.0, 1.0)
    x, vx, ax = _smooth(t, 4.0, 1.5)
    y, vy, ay = _smooth(t, 6.0, 1.2)
    body.x, body.y, body.z = x, -0.6 * y, 0.5 * z
    body.vx, body.vy, body.vz = vx, -0.6 * vy, 0.5 * vz
    body.on_ground = t < 1.0
    ph, th, ps = _attitude(t)
    h = 1e-4
    ph2, th2, ps2 = _attitude(t + h)
    body.ph, body.th, body.ps = ph, th, ps
    body.p, body.q, body.r = (ph2 - ph) / h, (th2 - th) / h, (ps2 - ps) / h
    d1 = (0.3, -0.2, 0.0) if 5.0 <= t < 6.0 else (0.0, 0.0, 0.0)
    body.fz_body = 0.0 if body.on_ground else math.hypot(ax, -0.6 * ay, G + 0.5 * az)
    return d1


def _fly(seed: int, extpos: ExtPosParams | None, imu: ImuParams) -> np.ndarray:
    body = _TrueBody()
    _truth(body, 0.0)
    # recorded when the flow sensor reported motion down to the floor (now it does from 80 mm)
    flow = FlowParams(min_height_m=0.0)
    est = KalmanEstimator(body, G, seed, imu, flow, RangeParams(), extpos)  # type: ignore[arg-type]
    est.is_flying = lambda: not body.on_ground
    est.send_extpos = lambda pkt: est.enqueue_position(*struct.unpack("<fff", pkt))
    rows = []
    for t_ms in range(1, DURATION_MS + 1):
        est.d1 = _truth(body, t_ms / 1000.0)
        if t_ms == 500:
            est.initial_x, est.initial_yaw = 0.02, 0.01
            est.reset_requested = 1
        est.record()
        if t_ms % SAMPLE_MS == 0:
            rows.append((est.x, est.y, est.z, est.vx, est.vy, est.vz, est.roll, est.pitch, est.yaw,
                         *est.quaternion(), est.gyro_x, est.gyro_y, est.gyro_z, *est.acc_body(),
                         *(est.kalman_state(i) for i in range(9)), *(est.kalman_var(i) for i in range(9)),
                         *(est.kalman_q(i) for i in range(4))))
    return np.array(rows)


@pytest.mark.parametrize("case", sorted(CASES))
def test_estimate_matches_the_recorded_reference(case):
    got = _fly(**CASES[case])
    ref = np.load(REFERENCE)[case]
    assert got.shape == ref.shape
    assert np.isfinite(got).all()
    # the flight does what it scripts: the estimate follows the 1 m step and the 0.5 m height
    assert got[60, 0] == pytest.approx(1.0, abs=0.1) and got[40, 2] == pytest.approx(0.5, abs=0.02)
    np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-10)


if __name__ == "__main__":
    np.savez_compressed(REFERENCE, **{name: _fly(**case) for name, case in CASES.items()})
    print(f"recorded {REFERENCE}")
