"""Where the simulated battery voltage departs from the real flights', and a current model tried.

    PYTHONPATH=. python bench/voltage_residuals.py --craciun CRACIUN --crazypad CRAZYPAD

CRACIUN holds the Crăciun dataset's ``Real_path/`` (and ``Planned_trajectories/``), CRAZYPAD the
CrazyPAD uSD logs below it (``data/`` ships a subset of both; data/README.md). Three studies, each
on flights its vehicle file was not fitted on, printed as tables (docs/model.md §1.8 quotes them):

1. **Motor start** (CrazyPAD: PWM and ``pm.vbatMV`` in one 100 Hz log block). The real voltage
   minus the SITL battery's (`bench/battery_fit.py`'s drive: the logged PWM through the motor model,
   the airframe's vehicle file) over the first 0.6 s of every motor start, as the extra current
   it implies (÷ the file's R0): median and quartiles over the starts. The table current follows
   the command at once; a brushed motor spinning up from rest draws more (no back-EMF yet). Then
   that pulse (peak and decay, `StartPulseBattery`) with the voltage reported one 10 ms sample
   late, fitted on the logs' training half (`bench/battery_fit.py` `split`) and judged on the other.
2. **The take-off's share of a replay's error** (Crăciun). Per held-out flight, the RMSE over
   0–3 s after motor start and after, of the battery driven by the thrust the real path needed
   (`bench/battery_fit.py`) and of ``cfctl replay`` (the SITL flying the replayed mission with
   the firmware's PID, whose take-off draws its own current).
3. **Constant-power motor current** (Crăciun): I = I0 + P(T)/V_bat, P(T) = V_s·(I_table − I0) at
   the supply voltage V_s BC2015 measured each row at (docs/model.md §1.4(a)) — a PWM-driven motor
   making a thrust draws the same power whatever the pack's voltage — against the table's current
   (held at that voltage), each fitted per pack on the same training flights (R0, R1, τ1, γ;
   `bench/battery_fit.py` `fit_packs`) and judged on the same held-out ones.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "bench")]

import battery_fit as bf  # noqa: E402
import validation  # noqa: E402

from cfcore import battery as cb  # noqa: E402
from cfcore.battery_fit import levenberg_marquardt  # noqa: E402
from cfcore.units import grams_force  # noqa: E402
from cfctl.replay import LIFTOFF_M, fly_replay, motors_on, plan_replay  # noqa: E402
from cfctl.replay_metrics import LOW_VOLTAGE_V, median_abs, rmse, trailing_means, vbat_metrics  # noqa: E402
from sitl.battery import battery_params  # noqa: E402
from sitl.vehicle_file import vehicle_config  # noqa: E402

START_WINDOW_S = 0.6
"""How long after each motor start study 1 looks [s]."""
START_STEP_S = 0.02
"""Its table's row spacing [s]."""
TAKEOFF_S = 3.0
"""Study 2's take-off window after motor start [s]."""
NEAR_LOW_V = 0.05
"""Study 3: how close to the 3.2 V threshold the trailing 1 s mean counts as at it [V]."""
SUPPLY_V = (4.01, 3.98, 3.95, 3.88, 3.80, 3.71, 3.65, 3.56, 3.40, 3.30, 3.30)
"""BC2015's supply voltage at each `cfcore.battery.CURRENT_TABLE` row [V] (docs/model.md §1.4(a);
the extrapolated 80 g row is held at the last measured 3.30 V)."""


def vehicle_params(group: str):
    """`ModelParams` of the vehicle file named after a pack or airframe."""
    return vehicle_config(validation.VEHICLES / f"{group}.yaml").model


def fitted_on_its_file(f: bf.Flight) -> bool:
    """Whether the vehicle file of ``f``'s pack or airframe was fitted on it (`validation.fitted_on`:
    ``flight 7`` is ``craciun_7`` there, ``normal_flight/E8_log01`` is ``normal_flight-E8_log01``)."""
    name = f"craciun_{f.name.split()[-1]}" if f.name.startswith("flight ") else f.name.replace("/", "-")
    return name in validation.fitted_on(validation.VEHICLES / f"{f.group}.yaml")


# --- 1. motor start ----------------------------------------------------------------------------
def motor_start_currents(flights: list[bf.Flight]) -> np.ndarray:
    """(starts, samples): the extra current [A] the real voltage implies over the SITL battery's,
    from one sample before each motor start to `START_WINDOW_S` after, every 10 ms."""
    n = int(round(START_WINDOW_S / bf.DT_S))
    rows = []
    for f in flights:
        p = vehicle_params(f.group)
        resid = f.v - bf.simulate(f, p)
        for s in (f.t_motor_s, *(on for _off, on in f.grounded)):
            i = int(round(s / bf.DT_S))
            if i >= 1 and i + n <= len(resid):
                rows.append(-resid[i - 1:i + n] / p.battery_r_int_ohm)
    return np.array(rows)


def motor_start_error_share(flights: list[bf.Flight], window_s: float = 0.2) -> list[float]:
    """Per flight: the share of its squared voltage error in flight (the SITL battery's, as
    `motor_start_currents`) that lies within ``window_s`` after a motor start."""
    out = []
    for f in flights:
        d = bf.simulate(f, vehicle_params(f.group)) - f.v
        near = np.zeros(len(f.t), dtype=bool)
        for s in (f.t_motor_s, *(on for _off, on in f.grounded)):
            near |= (f.t >= s) & (f.t < s + window_s)
        flying = f.t >= f.t_motor_s
        out.append(float(np.sum(d[flying & near] ** 2) / np.sum(d[flying] ** 2)))
    return out


class StartPulseBattery(cb.Battery):
    """`cfcore.battery.Battery` with a spin-up current: ``peak_a`` at each motor start from rest
    (total thrust 0 → > 0), decaying with ``tau_s``."""

    __slots__ = ("peak_a", "tau_s", "_spin", "_off", "_base_extra")

    def __init__(self, p: cb.BatteryParams, soc0: float, peak_a: float, tau_s: float) -> None:
        super().__init__(p, soc0)
        self.peak_a, self.tau_s = peak_a, tau_s
        self._spin, self._off, self._base_extra = 0.0, True, p.extra_current

    def update(self, dt_s: float, total_thrust_n: float) -> float:
        if total_thrust_n > 0.0 and self._off:
            self._spin = self.peak_a
        self._off = total_thrust_n <= 0.0
        self._extra_a = self._base_extra + self._spin
        v = super().update(dt_s, total_thrust_n)
        self._spin *= math.exp(-dt_s / self.tau_s)
        return v


def simulate_with(battery, f: bf.Flight, params, *extra) -> np.ndarray:
    """V_bat per sample of ``f`` with a `cfcore.battery.Battery` subclass ``battery`` (its
    arguments after the charge: ``extra``), as `bench/battery_fit.py` `simulate` drives the model."""
    p = battery_params(bf._rule(params).for_flight(f))
    b = battery(p, cb.soc_from_rest_voltage(f.v_rest, p), *extra)
    return np.fromiter((b.update(bf.DT_S, x) for x in f.thrust_n.tolist()), float, len(f.thrust_n))


def simulate_start_pulse(f: bf.Flight, params, peak_a: float, tau_s: float, lag: int) -> np.ndarray:
    """The measured V_bat of ``f`` with a start pulse, reported ``lag`` samples late."""
    v = simulate_with(StartPulseBattery, f, params, peak_a, tau_s)
    return np.concatenate([np.full(lag, v[0]), v[:len(v) - lag]]) if lag else v


def start_pulse_fit(pad: list[bf.Flight], craciun: list[bf.Flight]) -> dict:
    """The pulse (peak, τ) with a one-sample lag fitted on the CrazyPAD logs the airframes' files
    were fitted on (their batteries held), and on the others the median RMSE without either, with
    the lag alone and with both; on the Crăciun flights their pack files were not fitted on,
    without and with the pulse (their motor start is read from the voltage itself, so no lag)."""
    train = [f for f in pad if fitted_on_its_file(f)]
    held = [f for f in pad if not fitted_on_its_file(f)]

    def errors(fl: list[bf.Flight], peak: float, tau: float, lag: int) -> list[np.ndarray]:
        out = []
        for f in fl:
            sim = simulate_start_pulse(f, vehicle_params(f.group), peak, tau, lag)
            d = (sim - f.v)[f.t >= f.t_motor_s]
            out.append(d / math.sqrt(len(d)))
        return out

    theta, _c, _it = levenberg_marquardt(lambda th: errors(train, math.exp(th[0]), math.exp(th[1]), 1),
                                         np.log([1.0, 0.06]))
    peak, tau = (float(math.exp(x)) for x in theta)

    def med(fl: list[bf.Flight], pk: float, lag: int) -> float:
        return float(np.median([math.sqrt(float(r @ r)) for r in errors(fl, pk, tau, lag)]))

    held20 = [f for f in craciun if not fitted_on_its_file(f)]
    return {"peak_a": peak, "tau_s": tau, "train": len(train), "held": len(held),
            "cf21": {"neither": med(held, 0.0, 0), "lag": med(held, 0.0, 1), "both": med(held, peak, 1)},
            "cf20_held": len(held20), "cf20": {"neither": med(held20, 0.0, 0), "pulse": med(held20, peak, 0)}}


def print_start_pulse(r: dict) -> None:
    print(f"\nStart pulse fitted on the {r['train']} CrazyPAD logs of the files' fits (one-sample lag): "
          f"peak {r['peak_a']:.2f} A, τ {r['tau_s'] * 1e3:.0f} ms. Held-out median vbat RMSE, "
          f"CrazyPAD ({r['held']}): neither {r['cf21']['neither']:.4f} V, "
          f"lag alone {r['cf21']['lag']:.4f} V, "
          f"pulse + lag {r['cf21']['both']:.4f} V; "
          f"Crăciun ({r['cf20_held']}): none {r['cf20']['neither']:.4f} V, pulse {r['cf20']['pulse']:.4f} V")


def print_motor_start(c: np.ndarray, flights: int) -> None:
    k = int(round(START_STEP_S / bf.DT_S))
    print(f"\n1. Motor start, CrazyPAD: {len(c)} motor starts in the {flights} logs their files were not "
          "fitted on; extra current "
          "(real − simulated voltage) / −R0 [A]\n")
    print("| after motor start [ms] | median | quartiles |\n| --- | --- | --- |")
    for j in range(0, c.shape[1], k):
        q1, med, q3 = np.percentile(c[:, j], [25, 50, 75])
        print(f"| {(j - 1) * 10:d} | {med:+.2f} | {q1:+.2f}, {q3:+.2f} |")
    t = (np.arange(c.shape[1]) - 1) * bf.DT_S
    med = np.median(c, axis=0)
    pulse = (t > 0.0) & (med > 0.0)
    first = np.flatnonzero(pulse)
    end = first[0] + int(np.argmax(~pulse[first[0]:])) if len(first) else 0
    charge = float(np.sum(med[first[0]:end]) * bf.DT_S) if len(first) else 0.0
    print(f"\nmedian pulse: peak {med.max():.2f} A at {t[int(np.argmax(med))] * 1e3:.0f} ms, positive "
          f"until {t[end] * 1e3:.0f} ms, charge {charge * 1e3:.0f} mC")


# --- 2. the take-off's share -------------------------------------------------------------------
def windowed_rmse(t: np.ndarray, real: np.ndarray, sim: np.ndarray, t_motor: float
                  ) -> tuple[float, float, float]:
    """RMSE [V] over (motor start …, 0–`TAKEOFF_S`, after `TAKEOFF_S`)."""
    tt = t - t_motor
    a, b = (tt >= 0.0) & (tt < TAKEOFF_S), tt >= TAKEOFF_S
    return rmse(sim[tt >= 0.0], real[tt >= 0.0]), rmse(sim[a], real[a]), rmse(sim[b], real[b])


def takeoff_share(craciun: Path, tmp: Path) -> list[dict]:
    """Per held-out Crăciun flight: the windowed RMSEs of the path-driven battery and of the replay."""
    entries, _src, _imp = validation.collect([craciun], tmp)
    real_path = bf.find_real_path(craciun)
    rows = []
    for e in entries:
        if e.dataset != "craciun" or e.name in validation.fitted_on(e.vehicle):
            continue
        f = bf.load_flight(real_path / f"Real_path_{e.name.rsplit('_', 1)[1]}.csv")
        bench = windowed_rmse(f.t, f.v, bf.simulate(f, vehicle_params(e.group)), f.t_motor_s)
        rp = plan_replay(e.log, vehicle=e.vehicle)
        sim = fly_replay(rp).sim
        on = motors_on(sim)
        t_sim = sim["t_s"] - sim["t_s"][np.flatnonzero(on)[0]] + rp.t_motor_s
        real = rp.log
        ok = np.isfinite(real["vbat_v"]) & (real["t_s"] <= t_sim[-1])
        t = real["t_s"][ok]
        replay = windowed_rmse(t, real["vbat_v"][ok], np.interp(t, t_sim, sim["vbat_v"]), rp.t_motor_s)
        lift_real = lift_off(real["t_s"], real["z_m"] - rp.ground_z_m, rp.t_motor_s)
        lift_sim = lift_off(t_sim, sim["z_m"], rp.t_motor_s)
        rows.append({"flight": e.name, "pack": e.group, "bench": bench, "replay": replay,
                     "lift_off_s": (lift_real, lift_sim)})
    return rows


def lift_off(t: np.ndarray, z: np.ndarray, t_motor: float) -> float:
    """Seconds from motor start to the first sample `LIFTOFF_M` above the ground (NaN: none)."""
    up = np.flatnonzero((t >= t_motor) & (z > LIFTOFF_M))
    return float(t[up[0]] - t_motor) if len(up) else math.nan


def print_takeoff(rows: list[dict]) -> None:
    print(f"\n2. The take-off's share, Crăciun: {len(rows)} flights held out by their pack file; "
          "vbat RMSE [V]\n")
    w = f"0–{TAKEOFF_S:g} s"
    print(f"| flight | pack | path-driven: all | {w} | after | replay: all | {w} | after "
          "| lift-off [s]: real | replay |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        print(f"| {r['flight']} | {r['pack'][-1].upper()} | "
              + " | ".join(f"{x:.3f}" for x in (*r["bench"], *r["replay"]))
              + " | " + " | ".join(f"{x:.2f}" for x in r["lift_off_s"]) + " |")
    med = [float(np.median([r[k][i] for r in rows])) for k in ("bench", "replay") for i in range(3)]
    lift = [float(np.nanmedian([r["lift_off_s"][i] for r in rows])) for i in range(2)]
    print("| median | | " + " | ".join(f"{x:.3f}" for x in med) + " | "
          + " | ".join(f"{x:.2f}" for x in lift) + " |")


def time_near_low_voltage(f: bf.Flight) -> float:
    """Seconds in flight the trailing 1 s mean spends within `NEAR_LOW_V` of 3.2 V."""
    _ends, mean = trailing_means(f.t, f.v, f.t_motor_s)
    return float(np.sum(np.abs(mean - LOW_VOLTAGE_V) <= NEAR_LOW_V) * bf.DT_S)


# --- 3. constant-power motor current -----------------------------------------------------------
_THRUST_G = tuple(t for t, _ in cb.CURRENT_TABLE)
_IDLE_A = cb.CURRENT_TABLE[0][1]
_MOTOR_POWER_W = tuple(v * (i - _IDLE_A) for v, (_t, i) in zip(SUPPLY_V, cb.CURRENT_TABLE, strict=True))


class ConstantPowerBattery(cb.Battery):
    """`cfcore.battery.Battery` with the motors' current P(T)/V_bat: the terminal voltage solved
    from V = E − R·(I0 + P/V) (E the open-circuit voltage less the decayed polarisation, R = R0 +
    (1 − a)·R1 for this step), the larger root; past the pack's maximum power, V = E'/2."""

    __slots__ = ()

    def update(self, dt_s: float, total_thrust_n: float) -> float:
        if dt_s != self._dt:
            self._dt = dt_s
            self._a = math.exp(-dt_s / self._tau1) if self._tau1 > 0.0 else 0.0
        a = self._a
        p = cb._interp(_THRUST_G, _MOTOR_POWER_W, grams_force(total_thrust_n))
        i0 = _IDLE_A + self._extra_a
        s = self.soc
        r = self._r0 + (1.0 - a) * self._r1
        e = cb.open_circuit_voltage(s if self._gamma == 1.0 else s ** self._gamma) - a * self.v1 - r * i0
        disc = e * e - 4.0 * r * p
        v = 0.5 * (e + math.sqrt(disc)) if disc > 0.0 else 0.5 * e
        i = i0 + (p / v if v > 0.0 else 0.0)
        self.current_a = i
        self.soc = max(0.0, s - i * dt_s / self._cap_as)
        self.v1 = a * self.v1 + (1.0 - a) * self._r1 * i
        self.vbat = v
        return v


def simulate_constant_power(f: bf.Flight, params) -> np.ndarray:
    return simulate_with(ConstantPowerBattery, f, params)


def constant_power_fit(flights: list[bf.Flight]) -> dict[str, dict]:
    """Per pack: the constant-power battery fitted on the training flights, judged on the held-out."""
    train, held = bf.split(flights)
    before = dataclasses.replace(bf.ModelParams(), **bf.OHMIC_BEFORE)
    names = bf.PACK_NAMES

    def residuals(fl: list[bf.Flight], theta: np.ndarray) -> list[np.ndarray]:
        rule = bf.with_theta(before, theta, names)
        out = []
        for f in fl:
            d = (simulate_constant_power(f, rule) - f.v)[f.t >= f.t_motor_s]
            out.append(d / math.sqrt(len(d)))
        return out

    out = {}
    for g in dict.fromkeys(f.group for f in flights):
        tr = [f for f in train if f.group == g]
        theta, _cost, _it = levenberg_marquardt(lambda th, tr=tr: residuals(tr, th),
                                                np.log([bf.X0[n] for n in names]))
        rule = bf.with_theta(before, theta, names)
        rows = [vbat_metrics(f.t, f.v, simulate_constant_power(f, rule), f.t_motor_s).as_dict()
                for f in held if f.group == g]
        out[g] = {"fitted": {n: float(math.exp(x)) for n, x in zip(names, theta, strict=True)},
                  "held_out": rows}
    return out


def print_constant_power(cp: dict[str, dict], table: dict[str, dict]) -> None:
    print("\n3. Motor current, Crăciun, per pack (fitted on its training flights, medians of |x| over its "
          "held-out ones)\n")
    print("| current | pack | R0 [Ω] | R1 [Ω] | τ1 [s] | γ | n | vbat RMSE | end error | sag error | "
          "3.2 V time error |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for label, res in (("BC2015 table (the model's)", table), ("constant power", cp)):
        for g in [*res, "all"]:
            rows = [r for k in res for r in res[k]["held_out"]] if g == "all" else res[g]["held_out"]
            fit = ("– | – | – | –" if g == "all" else
                   " | ".join(f"{res[g]['fitted'][n]:.3g}" for n in bf.PACK_NAMES))
            meds = [median_abs([r.get(k) for r in rows]) for k in bf.METRICS]
            print(f"| {label} | {g.removeprefix('craciun_')} | {fit} | {len(rows)} | "
                  + " | ".join(_cell(k, m) for k, m in zip(bf.METRICS, meds, strict=True)) + " |")


def _cell(metric: str, m: float | None) -> str:
    return "–" if m is None else f"{m:.1f} s" if metric == "low_voltage_time_error_s" else f"{m:.3f}"


def print_near_low_voltage(flights: list[bf.Flight]) -> None:
    near = [(f.name, f.group, time_near_low_voltage(f), f.t[-1] - f.t_motor_s) for f in flights]
    near = [x for x in near if x[2] > 0.0]
    print(f"\nIn flight, the 1 s mean within {NEAR_LOW_V * 1e3:.0f} mV of {LOW_VOLTAGE_V} V "
          f"({len(near)} of {len(flights)} flights):\n")
    print("| flight | pack | seconds near 3.2 V | of the flight's [s] |\n| --- | --- | --- | --- |")
    for name, g, s_near, dur in near:
        print(f"| {name} | {g[-1].upper()} | {s_near:.1f} | {dur:.1f} |")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--craciun", type=Path, default=ROOT / "data" / "craciun-cf20-battery")
    ap.add_argument("--crazypad", type=Path, default=ROOT / "data" / "crazypad")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    pad = bf.load_crazypad(args.crazypad)
    pad_held = [f for f in pad if not fitted_on_its_file(f)]
    print_motor_start(motor_start_currents(pad_held), len(pad_held))
    share = motor_start_error_share(pad_held)
    q1, med, q3 = np.percentile(share, [25, 50, 75])
    print(f"share of a log's squared voltage error in the 0.2 s after its motor starts: median {med:.0%}, "
          f"quartiles {q1:.0%}, {q3:.0%}")
    print_start_pulse(start_pulse_fit(pad, bf.load_flights(args.craciun)))
    with tempfile.TemporaryDirectory() as tmp:
        print_takeoff(takeoff_share(args.craciun, Path(tmp)))
    flights = bf.load_flights(args.craciun)
    table = bf.fit_packs(flights)
    print_constant_power(constant_power_fit(flights), table)
    print_near_low_voltage(flights)
    print(f"\n({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
