"""The sensors + Kalman estimator alone, on the true motion of a recorded flight.

`record_flight` flies the bench's 25 s step mission (`bench_sitl.steps`, position setpoints at
100 Hz to the stock PID) with ``estimator=kalman`` and keeps, per 1 ms tick, the rigid body's
state, the supervisor's ``isFlying`` and the disturbance the estimator was given. `replay` feeds
that motion to a fresh `KalmanEstimator` (IMU, Flow deck, EKF; same seed) and returns the CPU
time [s] of its ``record`` calls: the loop's own cost (setting the body's attributes) is timed
without the estimator and subtracted. The estimator only reads the body, so the replayed
estimate is the flight's own (``final`` reports it as a check).
"""

from __future__ import annotations

import struct
import time

from sitl.config import SitlConfig
from sitl.firmware.estimator_kalman import KalmanEstimator
from sitl.sensors.flow import FlowParams
from sitl.sensors.imu import ImuParams
from sitl.sensors.zrange import RangeParams
from sitl.vehicle import VirtualCrazyflie

BODY = ("x", "y", "z", "vx", "vy", "vz", "ph", "th", "ps", "p", "q", "r", "on_ground", "fz_body")
"""The `sitl.dynamics.RigidBody` attributes the estimator and its sensors read."""


class _Body:
    __slots__ = BODY


def record_flight(steps, duration_s: float, uri: str = "sitl://?profile=ideal&estimator=kalman") -> list[tuple]:
    """Per tick: (body state tuple, isFlying, D1) of a vehicle flight of ``steps(t)`` setpoints."""
    v = VirtualCrazyflie(SitlConfig.from_uri(uri))
    est, body, ticks = v.estimator, v.body, []
    record = est.record

    def recording() -> None:
        ticks.append((tuple(getattr(body, a) for a in BODY), est.is_flying(), est.d1))
        record()

    est.record = recording
    for k in range(int(round(duration_s * 100))):
        v.router.receive(0x7C, bytes((7,)) + struct.pack("<ffff", *steps(k * 0.01), 0.0))
        v.step(10)
    return ticks


def replay(ticks: list[tuple], seed: int = 0) -> tuple[float, tuple[float, float, float]]:
    """CPU seconds of the estimator over ``ticks`` and its final position estimate [m]."""
    times = []
    for with_estimator in (False, True):
        b = _Body()
        for a, val in zip(BODY, ticks[0][0], strict=True):
            setattr(b, a, val)
        est = KalmanEstimator(b, 9.81, seed, ImuParams(), FlowParams(), RangeParams(), None)  # type: ignore[arg-type]
        flying = [False]
        est.is_flying = lambda flag=flying: flag[0]
        record = est.record if with_estimator else (lambda: None)
        t0 = time.process_time()
        for state, fly, d1 in ticks:
            (b.x, b.y, b.z, b.vx, b.vy, b.vz, b.ph, b.th, b.ps, b.p, b.q, b.r, b.on_ground,
             b.fz_body) = state
            flying[0] = fly
            est.d1 = d1
            record()
        times.append(time.process_time() - t0)
    return times[1] - times[0], (est.x, est.y, est.z)
