"""Batched simulator throughput: vehicle-steps per second at N = 1, 100, 1 000, 10 000 (one core).

A vehicle-step is one 1 ms tick: the FTDO-FTSMC cascade (both loops) plus one RK4 step of the
ideal model (2)–(5) with the Sec. 5.1 disturbance. Two implementations run in the same process:

* ``optimised`` — `sitl.batch` (preallocated (12, N) state, in-place ufuncs, shared trig);
* ``plain``     — the same equations written as straightforward numpy (a derivative function
  returning a new stacked array, temporaries everywhere), defined below;
* ``numba``     — the compiled kernel `sitl.batch_numba` (``BatchSim(backend="numba")``: the
  same closed loop including the settling bookkeeping), if numba is installed. Its JIT compile
  (or on-disk cache load) is timed separately (``numba_first_call_s``) and excluded from the rates;
  ``--parallel`` adds the ``prange`` variant at the largest N on all of numba's threads.

Also the plant alone (``plant``: RK4 of (2)–(5) with fixed commands) for the numpy forms. Prints
one JSON object (stdout) and a table (stderr). Run: ``python bench/bench_batch.py [--quick]``.
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import platform
import sys
import time
from dataclasses import replace

import numpy as np

from cfctl.control.gains import IDEAL_LIMITS, FtsmcGains
from sitl.batch import BatchReference, BatchSim, IdealBatch, SineDisturbance

SIZES = (1, 100, 1000, 10_000)
DT = 1e-3


# ------------------------------------------------------------------------------------------------
# plain numpy baseline (same model and controller, no attention to temporaries)
# ------------------------------------------------------------------------------------------------

class PlainSim:
    """Straightforward vectorised numpy: the ideal model and the cascade, no preallocation."""

    def __init__(self, gains: FtsmcGains, X0: np.ndarray, p_d: np.ndarray):
        self.g = gains
        self.X = X0.copy()
        self.p_d = p_d
        self.t = 0.0
        n = X0.shape[1]
        self.Y1 = np.zeros((3, n))
        self.D1 = np.zeros((3, n))
        self.Y2 = np.zeros((3, n))
        self.D2 = np.zeros((3, n))
        self.filt = None

    @staticmethod
    def spow(x, a):
        return np.sign(x) * np.abs(x) ** a

    def smc(self, s, e, ev):
        b = s.beta_s + e ** 2
        S = ev + s.alpha_s * b ** 1.5 * np.sign(e)
        u = (-s.alpha_r * self.spow(S, s.m / s.n) - s.beta_r * self.spow(S, s.p / s.q)
             - 3 * s.alpha_s * np.sqrt(b) * ev * np.abs(e))
        return S, u

    @staticmethod
    def observe(o, Y, D, delta, f, dt):
        nrm = np.linalg.norm(delta, axis=0)
        with np.errstate(divide="ignore", invalid="ignore"):
            c = np.where(nrm > 0, -o.k1 * nrm ** (o.mu - 1) - o.k2 * nrm ** (o.lam - 1), 0.0)
        c = np.where((c * dt < -1) & (nrm > 1), -1 / dt, c)
        return Y + dt * (c * delta + D + f), D - o.k3 * dt * np.sign(delta)

    def deriv(self, x, u1, M, t):
        g = self.g
        ixx, iyy, izz = g.inertia
        ph, th, ps = x[6], x[7], x[8]
        p, q, r = x[9], x[10], x[11]
        d = 0.5 * np.sin(2 * t) * np.ones((6, 1))
        a = u1 / g.mass_kg
        ax = a * (np.sin(ph) * np.sin(ps) + np.cos(ph) * np.cos(ps) * np.sin(th)) + d[0]
        ay = a * (np.cos(ph) * np.sin(th) * np.sin(ps) - np.cos(ps) * np.sin(ph)) + d[1]
        az = a * np.cos(ph) * np.cos(th) - g.g + d[2]
        dph = p + np.sin(ph) * np.tan(th) * q + np.cos(ph) * np.tan(th) * r
        dth = np.cos(ph) * q - np.sin(ph) * r
        dps = (np.sin(ph) * q + np.cos(ph) * r) / np.cos(th)
        b0 = d[3] - np.sin(th) * d[5]
        b1 = np.cos(ph) * d[4] + np.sin(ph) * np.cos(th) * d[5]
        b2 = -np.sin(ph) * d[4] + np.cos(ph) * np.cos(th) * d[5]
        dp = ((iyy - izz) * q * r + M[0]) / ixx + b0
        dq = ((izz - ixx) * p * r + M[1]) / iyy + b1
        dr = ((ixx - iyy) * p * q + M[2]) / izz + b2
        return np.stack([x[3], x[4], x[5], ax, ay, az, dph, dth, dps, dp, dq, dr])

    def rk4(self, u1, M):
        x, t, h = self.X, self.t, DT
        k1 = self.deriv(x, u1, M, t)
        k2 = self.deriv(x + h / 2 * k1, u1, M, t + h / 2)
        k3 = self.deriv(x + h / 2 * k2, u1, M, t + h / 2)
        k4 = self.deriv(x + h * k3, u1, M, t + h)
        self.X = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        self.t = t + h

    def control(self):
        g, x = self.g, self.X
        e, ev = x[0:3] - self.p_d, x[3:6]
        S1, ustar = self.smc(g.pos_smc, e, ev)
        u = ustar - self.D1 + np.array([[0.0], [0.0], [g.g]])
        u[2] = np.maximum(u[2], g.limits.min_u3_mps2)
        un = np.linalg.norm(u, axis=0)
        ps = x[8]
        pitch_d = np.arctan((u[0] * np.cos(ps) + u[1] * np.sin(ps)) / u[2])
        roll_d = np.arcsin(np.clip((u[0] * np.sin(ps) - u[1] * np.cos(ps)) / un, -1, 1))
        ph, th = x[6], x[7]
        applied = un * np.stack([np.sin(ph) * np.sin(ps) + np.cos(ph) * np.cos(ps) * np.sin(th),
                                 np.cos(ph) * np.sin(th) * np.sin(ps) - np.cos(ps) * np.sin(ph),
                                 np.cos(ph) * np.cos(th)])
        self.Y1, self.D1 = self.observe(g.pos_obs, self.Y1, self.D1, self.Y1 - ev,
                                        applied - np.array([[0.0], [0.0], [g.g]]), DT)
        # attitude: command filter, W Ω, F, law, M = I W⁻¹ τ
        tgt = np.stack([roll_d, pitch_d])
        if self.filt is None:
            self.filt = np.stack([tgt, np.zeros_like(tgt)])
        f, fd = self.filt
        w, z = g.filter_omega_radps, g.filter_zeta
        nf, nfd = f.copy(), fd.copy()
        for _ in range(4):
            nfd = nfd + DT / 4 * (w * w * (tgt - nf) - 2 * z * w * nfd)
            nf = nf + DT / 4 * nfd
        fdd = (nfd - fd) / DT
        p, q, r = x[9], x[10], x[11]
        tth, sec = np.tan(th), 1 / np.cos(th)
        eul_rate = np.stack([p + np.sin(ph) * tth * q + np.cos(ph) * tth * r,
                             np.cos(ph) * q - np.sin(ph) * r,
                             (np.sin(ph) * q + np.cos(ph) * r) * sec])
        eT = np.stack([ph - f[0], th - f[1], (ps + math.pi) % (2 * math.pi) - math.pi])
        eO = eul_rate - np.stack([fd[0], fd[1], np.zeros_like(ph)])
        ixx, iyy, izz = g.inertia
        gy = np.stack([(izz - iyy) * q * r / ixx, (ixx - izz) * r * p / iyy, (iyy - ixx) * p * q / izz])
        Wg = np.stack([gy[0] + np.sin(ph) * tth * gy[1] + np.cos(ph) * tth * gy[2],
                       np.cos(ph) * gy[1] - np.sin(ph) * gy[2],
                       (np.sin(ph) * gy[1] + np.cos(ph) * gy[2]) * sec])
        a_ = np.cos(ph) * q - np.sin(ph) * r
        b_ = np.sin(ph) * q + np.cos(ph) * r
        Wd = np.stack([tth * a_ * eul_rate[0] + b_ * sec ** 2 * eul_rate[1],
                       -b_ * eul_rate[0],
                       sec * a_ * eul_rate[0] + b_ * sec * tth * eul_rate[1]])
        F = Wg - Wd + np.stack([fdd[0], fdd[1], np.zeros_like(ph)])
        S2, tstar = self.smc(g.att_smc, eT, eO)
        tau = F + tstar - self.D2
        M = np.stack([ixx * (tau[0] - np.sin(th) * tau[2]),
                      iyy * (np.cos(ph) * tau[1] + np.sin(ph) * np.cos(th) * tau[2]),
                      izz * (-np.sin(ph) * tau[1] + np.cos(ph) * np.cos(th) * tau[2])])
        self.Y2, self.D2 = self.observe(g.att_obs, self.Y2, self.D2, self.Y2 - eO, tau - F, DT)
        self.filt = np.stack([nf, nfd])
        return g.mass_kg * un, M

    def step(self):
        u1, M = self.control()
        self.rk4(u1, M)


# ------------------------------------------------------------------------------------------------

def _initial(n: int) -> np.ndarray:
    rng = np.random.default_rng(0)
    X = np.zeros((12, n))
    X[0:3] = rng.uniform(-0.5, 0.5, (3, n))
    X[3:6] = rng.uniform(-1.0, 1.0, (3, n))
    X[6:8] = rng.uniform(-0.1, 0.1, (2, n))
    return X


def _rate(fn, n: int, steps: int, repeats: int) -> float:
    """Best-of-``repeats`` vehicle-steps/s of ``steps`` calls of ``fn``."""
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(steps):
            fn()
        best = min(best, time.perf_counter() - t0)
    return n * steps / best


def _numba_rate(gains, X0: np.ndarray, p_d: np.ndarray, steps: int, repeats: int,
                threads: int = 1) -> float:
    """Best-of-``repeats`` vehicle-steps/s of the compiled kernel over ``steps`` ticks (one call)."""
    from sitl.batch_numba import advance

    n = X0.shape[1]
    plant = IdealBatch(n, disturbance=SineDisturbance())
    plant.X[...] = X0
    sim = BatchSim(plant, gains, BatchReference.hold(p_d), backend="numba")
    advance(sim, 1, threads=threads)
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        advance(sim, steps, run_n=10**9, threads=threads)
        best = min(best, time.perf_counter() - t0)
    return n * steps / best


def _numba_first_call() -> float | None:
    """Seconds of the first kernel call in this process (compile, or load of numba's cache)."""
    try:
        from sitl import batch_numba
    except ImportError:
        return None
    batch_numba.warm_up()
    return batch_numba.compile_seconds.get("serial")


def bench(sizes=SIZES, budget_vsteps: float = 2e6, repeats: int = 3, numba_budget: float = 1e7,
          parallel: bool = False) -> dict:
    gains = replace(FtsmcGains(), limits=IDEAL_LIMITS)
    p_d = np.zeros((3, 1))
    rows = []
    first_call = _numba_first_call()
    with np.errstate(all="ignore"):
        for n in sizes:
            steps = int(max(20, min(2000, budget_vsteps / n)))
            X0 = _initial(n)
            plant = IdealBatch(n, disturbance=SineDisturbance())
            plant.X[...] = X0
            sim = BatchSim(plant, gains, BatchReference.hold(p_d))
            sim.step()
            closed_opt = _rate(sim.step, n, steps, repeats)
            u1 = np.full(n, gains.mass_kg * gains.g)
            M = np.zeros((3, n))
            plant_opt = _rate(functools.partial(plant.step, DT, u1, M), n, steps, repeats)
            plain = PlainSim(gains, X0, p_d)
            plain.step()
            closed_plain = _rate(plain.step, n, steps, repeats)
            plant_plain = _rate(functools.partial(plain.rk4, u1, M), n, steps, repeats)
            row = {"n": n, "steps": steps,
                   "closed_loop_optimised": closed_opt, "closed_loop_plain": closed_plain,
                   "closed_loop_ratio": closed_opt / closed_plain,
                   "plant_optimised": plant_opt, "plant_plain": plant_plain,
                   "plant_ratio": plant_opt / plant_plain}
            if first_call is not None:
                nsteps = int(max(20, min(20000, numba_budget / n)))
                row["numba_steps"] = nsteps
                row["closed_loop_numba"] = _numba_rate(gains, X0, p_d, nsteps, repeats)
                row["numba_vs_optimised"] = row["closed_loop_numba"] / closed_opt
                row["numba_vs_plain"] = row["closed_loop_numba"] / closed_plain
            rows.append(row)
        par = None
        if parallel and first_call is not None:
            import numba

            n = max(sizes)
            threads = numba.get_num_threads()
            t0 = time.perf_counter()
            rate = _numba_rate(gains, _initial(n), p_d, int(max(20, min(20000, numba_budget / n))),
                               repeats, threads=threads)
            par = {"n": n, "threads": threads, "closed_loop_numba_parallel": rate,
                   "wall_s_incl_compile": time.perf_counter() - t0}
    out = {"benchmark": "bench_batch", "unit": "vehicle-steps/s (1 ms tick, one core)",
           "python": platform.python_version(), "numpy": np.__version__,
           "machine": platform.processor() or platform.machine(), "results": rows}
    if first_call is not None:
        import numba

        out["numba"] = numba.__version__
        out["numba_first_call_s"] = first_call
    if par is not None:
        out["parallel"] = par
    return out


def check_plain_matches(n: int = 8, steps: int = 300) -> float:
    """Largest |X_plain − X_optimised| after ``steps`` ticks (the baseline computes the same thing)."""
    gains = replace(FtsmcGains(), limits=IDEAL_LIMITS)
    X0 = _initial(n)
    plant = IdealBatch(n, disturbance=SineDisturbance())
    plant.X[...] = X0
    sim = BatchSim(plant, gains, BatchReference.hold(np.zeros((3, 1))))
    plain = PlainSim(gains, X0, np.zeros((3, 1)))
    with np.errstate(all="ignore"):
        for _ in range(steps):
            sim.step()
            plain.step()
    return float(np.max(np.abs(plain.X - plant.X)))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller budget, one repeat")
    ap.add_argument("--parallel", action="store_true",
                    help="also the prange kernel at the largest N on all of numba's threads")
    args = ap.parse_args(argv)
    diff = check_plain_matches()
    res = bench(budget_vsteps=3e5 if args.quick else 2e6, repeats=1 if args.quick else 3,
                numba_budget=1e6 if args.quick else 1e7, parallel=args.parallel)
    res["plain_vs_optimised_max_abs_diff"] = diff
    print(json.dumps(res))
    from rich.console import Console
    from rich.table import Table

    t = Table(title="bench_batch: vehicle-steps/s, one core (ideal model + FTDO-FTSMC cascade, 1 ms)")
    cols = ["N", "closed loop", "plain", "ratio", "plant only", "plain", "ratio"]
    has_numba = "numba_first_call_s" in res
    if has_numba:
        cols += ["numba", "vs numpy", "vs plain"]
    for c in cols:
        t.add_column(c, justify="right")
    for r in res["results"]:
        cells = [str(r["n"]), f"{r['closed_loop_optimised']:.3g}", f"{r['closed_loop_plain']:.3g}",
                 f"{r['closed_loop_ratio']:.2f}×", f"{r['plant_optimised']:.3g}",
                 f"{r['plant_plain']:.3g}", f"{r['plant_ratio']:.2f}×"]
        if has_numba:
            cells += [f"{r['closed_loop_numba']:.3g}", f"{r['numba_vs_optimised']:.2f}×",
                      f"{r['numba_vs_plain']:.2f}×"]
        t.add_row(*cells)
    Console(stderr=True).print(t)
    if has_numba:
        Console(stderr=True).print(f"numba {res['numba']}: first kernel call (JIT compile or cache load) "
                                   f"{res['numba_first_call_s']:.2f} s, not in the rates")
    if "parallel" in res:
        pr = res["parallel"]
        Console(stderr=True).print(f"numba prange, N = {pr['n']}, {pr['threads']} threads: "
                                   f"{pr['closed_loop_numba_parallel']:.3g} vehicle-steps/s")
    Console(stderr=True).print(f"plain baseline vs optimised after 300 ticks: max |ΔX| = {diff:.2e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
