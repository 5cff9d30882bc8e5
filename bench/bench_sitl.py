"""SITL real-time factor: the 25 s step mission with full firmware emulation at 1 kHz, one core.

The mission is the paper's Sec. 5.3 steps (x 0→1 at 5 s, y 0→−1 at 10 s, back at 15/20 s, 0.25 m
height) flown by the stock PID from position setpoints streamed at 100 Hz. Measured (best of
``--repeat`` runs, wall clock, one process):

* ``link``      — the whole thing through `sitl.link.SitlLink` (cflib packers, CRTP decoding,
  registry telemetry sampling at the TELEMETRY_BLOCKS periods);
* ``vehicle``   — `VirtualCrazyflie.step` with the same pre-encoded position packets fed to the
  router (physics + motors + battery + firmware, no link);
* ``link_kalman``, ``vehicle_kalman`` — the same two with ``estimator=kalman`` (IMU noise and
  filters, Flow deck flow and range, the firmware's EKF); ``estimator`` = their difference
  from ``vehicle`` (sensors + estimator per simulated ms);
* ``estimator_alone`` — the sensors + EKF alone, replayed on the true motion of a recorded
  ``vehicle_kalman`` flight (`bench/estimator_replay.py`): the same cost without the difference
  of two noisy timings;
* ``physics``   — `RigidBody.step` alone (the hot RK4 of eqs 2–5), hover thrust;
* ``baseline``  — a straightforward scalar RK4 of the same rigid body (`rk4_reference`:
  derivative function returning tuples, generic stage arithmetic) for comparison.

With ``--baseline REV`` the script instead times the estimator rows (``vehicle``,
``vehicle_kalman``, ``link_kalman``) of revision REV and of this tree in fresh interpreters,
alternating per repeat (`bench/baseline_rev.py`), and prints both with their ratios.

Derived: firmware = vehicle − physics, link = link − vehicle (per simulated ms). Times are this
process's CPU time (``time.process_time``: one core, insensitive to other load on a shared
machine); the wall-clock real-time factor of the full flight is reported as well. Prints one
JSON line on stdout and a table on stderr. Run: ``python bench/bench_sitl.py [--repeat 3]``.
"""

from __future__ import annotations

import argparse
import json
import platform
import struct
import sys
import time
from pathlib import Path

from sitl.config import SitlConfig
from sitl.dynamics import RigidBody, rk4_reference
from sitl.link import SitlLink
from sitl.model import ModelParams
from sitl.vehicle import VirtualCrazyflie

DURATION_S = 25.0
_clock = time.process_time
DT_CMD = 0.01


def steps(t: float) -> tuple[float, float, float]:
    return (1.0 if 5.0 <= t < 15.0 else 0.0, -1.0 if 10.0 <= t < 20.0 else 0.0, 0.25)


TRUTH = "sitl://?profile=ideal"
"""The perfect estimate, no radio (``sitl://`` before the Flow-deck vehicle became the default)."""
KALMAN = "sitl://?profile=ideal&estimator=kalman"
"""The same vehicle on the firmware's Kalman and the Flow deck: the difference is the estimator's."""


def run_link(uri: str = TRUTH) -> tuple[float, float, dict]:
    link = SitlLink(uri)
    w0 = time.perf_counter()
    n = int(round(DURATION_S / DT_CMD))
    t0 = _clock()
    for k in range(n):
        x, y, z = steps(k * DT_CMD)
        link.send_position(x, y, z, 0.0)
        link.sleep_until((k + 1) * DT_CMD)
    el = _clock() - t0
    wall = time.perf_counter() - w0
    s = link.state()
    return el, wall, {"final_x_m": s.x_m, "final_y_m": s.y_m, "final_z_m": s.z_m}


def run_vehicle(uri: str = TRUTH) -> float:
    v = VirtualCrazyflie(SitlConfig.from_uri(uri))
    n = int(round(DURATION_S / DT_CMD))
    packets = [bytes((7,)) + struct.pack("<ffff", *steps(k * DT_CMD), 0.0) for k in range(n)]
    receive, step = v.router.receive, v.step
    t0 = _clock()
    for pk in packets:
        receive(0x7C, pk)
        step(10)
    el = _clock() - t0
    v.router.drain()
    return el


def run_physics() -> float:
    p = ModelParams()
    b = RigidBody(p, z=1.0)
    n = int(DURATION_S * 1000)
    step, u1 = b.step, p.weight_n
    t0 = _clock()
    for _ in range(n):
        step(0.001, u1, 0.0, 0.0, 0.0)  # hover: stays airborne, every step integrates
    return _clock() - t0


def run_baseline() -> float:
    p = ModelParams()
    s = (0.0, 0.0, 1.0) + (0.0,) * 9
    n = int(DURATION_S * 1000)
    m = d = (0.0, 0.0, 0.0)
    t0 = _clock()
    for _ in range(n):
        s = rk4_reference(s, 0.001, p.weight_n, m, d, d, p)
    return _clock() - t0


ESTIMATOR_ROWS = (
    "import json, sys, bench_sitl as b\n"
    f"sys.path.append({str(Path(__file__).resolve().parent)!r})\n"
    "from estimator_replay import record_flight, replay\n"
    "ticks = record_flight(b.steps, b.DURATION_S)\n"
    "print(json.dumps({'vehicle': b.run_vehicle(), 'vehicle_kalman': b.run_vehicle(b.KALMAN),"
    " 'link_kalman': b.run_link(b.KALMAN)[0], 'estimator_alone': replay(ticks)[0]}))")
"""The estimator rows, as run in either tree (the names exist in the script since the Kalman;
`estimator_replay` is always this tree's, driving the other tree's estimator)."""


def compare_estimator(rev: str, repeat: int) -> int:
    """Estimator rows of ``rev`` against this tree, same run; JSON on stdout, table on stderr."""
    from baseline_rev import interleaved, print_comparison, summary

    base, this = interleaved(rev, ESTIMATOR_ROWS, repeat)
    for r in base + this:
        r["estimator"] = r["vehicle_kalman"] - r["vehicle"]
        del r["vehicle"]
    ms = DURATION_S * 1000.0
    rows = summary(base, this)
    for row in rows.values():
        row["baseline"] *= 1e6 / ms
        row["this"] *= 1e6 / ms
    print_comparison("sitl_estimator_vs_baseline", rev, repeat, rows,
                     (("link_kalman", "full flight, estimator=kalman"),
                      ("vehicle_kalman", "vehicle, estimator=kalman"),
                      ("estimator", "sensors + EKF (by difference)"),
                      ("estimator_alone", "sensors + EKF alone (replayed)")),
                     "µs per simulated ms (best)")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs per measurement (best is kept)")
    ap.add_argument("--baseline", metavar="REV", help="compare the estimator rows with git revision REV")
    args = ap.parse_args(argv)
    if args.baseline:
        return compare_estimator(args.baseline, args.repeat)
    from estimator_replay import record_flight, replay

    best: dict[str, float] = {}
    flight: dict = {}
    ticks = record_flight(steps, DURATION_S)
    for _ in range(max(1, args.repeat)):
        el, wall, flight = run_link()
        best["wall"] = min(best.get("wall", float("inf")), wall)
        el_k, _, flight_k = run_link(KALMAN)
        for name, t in (("link", el), ("vehicle", run_vehicle()), ("physics", run_physics()),
                        ("baseline", run_baseline()), ("link_kalman", el_k),
                        ("vehicle_kalman", run_vehicle(KALMAN)), ("estimator_alone", replay(ticks)[0])):
            best[name] = min(best.get(name, float("inf")), t)
    ms = DURATION_S * 1000.0
    us = {k: v / ms * 1e6 for k, v in best.items()}
    result = {
        "bench": "sitl", "duration_s": DURATION_S, "rate_hz": 1000, "repeat": args.repeat,
        "clock": "process_time",
        "realtime_factor": DURATION_S / best["link"],
        "realtime_factor_wall": DURATION_S / best["wall"],
        "realtime_factor_vehicle": DURATION_S / best["vehicle"],
        "realtime_factor_physics": DURATION_S / best["physics"],
        "realtime_factor_baseline": DURATION_S / best["baseline"],
        "realtime_factor_kalman": DURATION_S / best["link_kalman"],
        "realtime_factor_vehicle_kalman": DURATION_S / best["vehicle_kalman"],
        "us_per_sim_ms": {"total": us["link"], "physics": us["physics"],
                          "firmware": us["vehicle"] - us["physics"], "link": us["link"] - us["vehicle"],
                          "baseline_physics": us["baseline"], "total_kalman": us["link_kalman"],
                          "estimator": us["vehicle_kalman"] - us["vehicle"],
                          "estimator_alone": us["estimator_alone"]},
        "physics_speedup_vs_baseline": best["baseline"] / best["physics"],
        "python": platform.python_version(), "machine": platform.machine(), **flight,
    }
    print(json.dumps(result))
    rows = [("full flight via SitlLink", us["link"], result["realtime_factor"]),
            ("vehicle (physics+firmware)", us["vehicle"], result["realtime_factor_vehicle"]),
            ("  physics (hot RK4)", us["physics"], result["realtime_factor_physics"]),
            ("  firmware (by difference)", us["vehicle"] - us["physics"], float("nan")),
            ("  link (by difference)", us["link"] - us["vehicle"], float("nan")),
            ("baseline scalar RK4", us["baseline"], result["realtime_factor_baseline"]),
            ("full flight, estimator=kalman", us["link_kalman"], result["realtime_factor_kalman"]),
            ("vehicle, estimator=kalman", us["vehicle_kalman"], result["realtime_factor_vehicle_kalman"]),
            ("  sensors + EKF (by difference)", us["vehicle_kalman"] - us["vehicle"], float("nan")),
            ("  sensors + EKF alone (replayed)", us["estimator_alone"], float("nan"))]
    print(f"{'part':30s} {'µs / sim ms':>12s} {'× real time':>12s}", file=sys.stderr)
    for name, u, f in rows:
        print(f"{name:30s} {u:12.2f} {f:12.1f}", file=sys.stderr)
    print(f"wall-clock real-time factor of the full flight: {result['realtime_factor_wall']:.1f}×",
          file=sys.stderr)
    print(f"hot RK4 is {result['physics_speedup_vs_baseline']:.1f}× the baseline; final position "
          f"({flight['final_x_m']:+.3f}, {flight['final_y_m']:+.3f}, {flight['final_z_m']:.3f}) m",
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
