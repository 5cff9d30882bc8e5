"""Fit the SITL's battery model to real flights, per pack, and judge it on flights it was not fitted on.

Each real flight's current drives `sitl.battery.Battery` (the class the SITL steps, at the
power-management period of 10 ms), started at the flight's own rest voltage (``vbat0``). The
parameters R0, R1, τ1 and the warp γ of the charge table's charge axis are fitted, the capacity
held at 250 mAh (`PACK_NAMES`; Levenberg–Marquardt in log-parameters on the per-flight mean
squared voltage error from motor start, each flight weighted alike) on training flights, and the
`cfctl.replay_metrics` metrics are reported on held-out flights — never on a flight a reported
parameter was fitted on.

CF2.0 — the Crăciun flights (Crăciun, R., *Crazyflie 2.0 battery data*, Gheorghe Asachi Technical
University of Iași, CC BY-SA 4.0; paper doi:10.1007/978-3-031-87537-3_10): CSV files
``Real_path/Real_path_N.csv`` with Kalman x, y, z [m] and battery voltage [V] every 10 ms, ≈ 1 s on
the ground first, the log ending in the air. No motor command is logged, so the thrust is the one
the path needed: T = m·|a + g·ẑ| with a from the smoothed path, from motor start on (on the ground
a = 0, so T = m·g), and the current is the BC2015 table's at that thrust (`sitl.battery.current_draw`).

The flights were flown on more than one pack and the dataset does not say which. `pack_of` assigns
each flight to a pack by its in-flight sample-to-sample voltage noise (`voltage_noise`, a property
of the trace that is not one of the judged metrics; it falls in two groups with an empty gap between
them): a pack is a vehicle, and is fitted on its own training flights (every other flight of that
pack in the dataset's order) and judged on its own held-out ones. Reported beside it, on the same
held-out flights:

* ``before``: the SITL's former ohmic model (R 0.15 Ω, 250 mAh);
* ``shared``: one parameter set fitted on every pack's training flights together;
* ``sitl_defaults``: the SITL's defaults as they stand;
* ``first_2s``: what a user without a pack id gets — R0 read from the take-off step of the judged
  flight itself (`takeoff_step_per_ampere`, inside its first 2 s), times a gain fitted with the
  other parameters on the training flights; its RMSE is computed from 2 s after motor start on,
  and so are the shared defaults' beside it (``sitl_defaults_from_2s``);
* ``self_fit``: each judged flight fitted on itself — in sample, so not a validation: the floor of
  this model's structure on that flight, against which the held-out figures and the targets read.

CF2.1 — the CrazyPAD uSD-card logs (Masalimov et al., *Data* 2024, 9, 79, doi:10.3390/data9060079),
read with `cfctl.importers.usdlog`: ``pm.vbatMV`` and the motors' PWM ``pwm.mX_pwm`` at 100 Hz, a
landing and 5 s on the ground half way. Each motor's thrust is the SITL's own motor model at the
logged PWM and voltage (`sitl.motors.Motors.static_force`: duty × V_bat through the legacy
propeller's curve), the current the BC2015 table's at their sum. R0, R1, τ1 and γ are fitted
(capacity held: a 26 s flight moves the charge by ≈ 5 %) on every other log of each airframe, and
judged on the rest with the post-landing recovery (`cfctl.replay_metrics.recovery`) added; the
damaged-propeller logs (their current read through the intact curve) are also reported apart.

What the voltage cannot separate: on the CF2.0 the current is known only up to a scale (vehicle mass
and the deck current are not stated; ``--mass``), so R0 and R1 are determined as R·I and the
capacity as Q/I; the capacity and γ trade along a ridge. The deck current is held at 0.

    python bench/battery_fit.py --data PATH [--crazypad PATH] [--vehicles DIR] [--json out.json]

PATH holds ``Real_path/`` (or one folder below it does); the CrazyPAD PATH holds the dataset's
uSD logs anywhere below it (``…/motor_data/<condition>/E8_log00``). JSON on stdout, the tables on
stderr; ``--vehicles DIR`` writes one vehicle file per pack and airframe (`write_vehicle`).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import re
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cfcore import battery_fit
from cfcore.battery_fit import VoltageTrace
from cfctl.replay_metrics import median_abs, recovery, rmse, vbat_metrics
from cfcore.battery import simulate_vbat
from sitl.battery import battery_params, current_draw
from sitl.model import ModelParams
from sitl.motors import Motors

DT_S = 0.01
"""Sample period of the logs and the SITL's power-management period [s]."""
MASS_KG = 0.034
"""Assumed take-off mass of the logged CF2.0 [kg]: CF2.0 27 g (Bitcraze) + Loco, Multi-ranger
and Qi decks ≈ 7 g (UNCONFIRMED: the dataset does not state it; see the module doc for what a
wrong mass does)."""
SMOOTH_S = 0.3
"""σ of the Gaussian the path is smoothed with before it is differentiated twice [s] (the Kalman
positions come in 0.01 m steps)."""
STEP_WINDOW_S = (0.05, 0.25)
"""Where after motor start the take-off step is read [s]: the spun-up motors, before the
polarisation has built (FW ``health.batterySag`` reads the sag of a motor run the same way)."""
FROM_S = 2.0
"""The first-2-s alternative reads the judged flight up to here after motor start [s] and its
RMSE is computed after it."""
PACK_NOISE_V = 3.4e-3
"""`pack_of`: a flight whose in-flight voltage noise is at least this is pack B [V] (the 46 flights
fall at 2.3–3.2 mV and 3.6–4.8 mV; nothing in between)."""
NOISE_SKIP_S = 1.0
"""`voltage_noise` skips this much after motor start (the take-off transient) [s]."""
OHMIC_BEFORE = dict(battery_r_int_ohm=0.15, battery_capacity_mah=250.0, battery_r1_ohm=0.0,
                    battery_soc_exponent=1.0, battery_extra_current_a=0.0)
"""The SITL's battery before the first fit: V_oc − 0.15 Ω·I, 250 mAh (the "before" of the report)."""
FIT_NAMES = ("battery_r_int_ohm", "battery_r1_ohm", "battery_tau1_s", "battery_capacity_mah",
             "battery_soc_exponent")
"""The `ModelParams` fields `fit` can fit (fitted in log space: all positive)."""
PACK_NAMES = ("battery_r_int_ohm", "battery_r1_ohm", "battery_tau1_s", "battery_soc_exponent")
"""Fitted per pack (and shared): the capacity is held at the nominal 250 mAh — with γ free it runs
along the ridge the two make (fits of both reach > 10⁴ mAh and γ > 10 with the same held-out
figures), so one of them is held."""
STEP_GAIN = "r0_per_step_ohm"
"""Pseudo-parameter of the first-2-s model: R0 = gain × the flight's take-off step per ampere."""
CF21_NAMES = ("battery_r_int_ohm", "battery_r1_ohm", "battery_tau1_s", "battery_soc_exponent")
"""Fitted on the CF2.1 (capacity held at 250 mAh: a 26 s flight moves the charge by ≈ 5 %)."""
CF21_TAU_HELD = ("battery_r_int_ohm", "battery_r1_ohm", "battery_soc_exponent")
"""The same with τ1 held at the SITL's default (a 5 s rest barely shows a τ1 of tens of seconds)."""
X0 = {"battery_r_int_ohm": 0.15, "battery_r1_ohm": 0.05, "battery_tau1_s": 10.0,
      "battery_capacity_mah": 200.0, "battery_soc_exponent": 1.2, STEP_GAIN: 0.8}
"""Where every fit starts."""
OPTION_OF = {"battery_r_int_ohm": "r_int", "battery_r1_ohm": "r1", "battery_tau1_s": "tau1",
             "battery_capacity_mah": "capacity_mah", "battery_soc_exponent": "soc_exponent"}
"""`ModelParams` field → its ``sitl://`` option (`sitl.config.OPTIONS`), the vehicle files' keys."""


Flight = VoltageTrace
"""One flight's voltage, thrust and motor start on the 10 ms grid (`cfcore.battery_fit`)."""


# --- data: CF2.0 (Crăciun) ----------------------------------------------------------------------
def find_real_path(data: Path) -> Path:
    """``data/Real_path`` or the one ``data/*/Real_path``."""
    if (data / "Real_path").is_dir():
        return data / "Real_path"
    hits = sorted(data.glob("*/Real_path"))
    if not hits:
        raise SystemExit(f"no Real_path/ in {data} or one folder below")
    return hits[0]


def motor_start_index(v: np.ndarray) -> int:
    """`cfcore.battery_fit.motor_start_index`; every flight of the dataset has one."""
    i = battery_fit.motor_start_index(v)
    if i is None:
        raise ValueError("no motor start found")
    return i


def thrust_demand(pos: np.ndarray, i_motor: int, mass_kg: float, dt_s: float = DT_S) -> np.ndarray:
    """`cfcore.battery_fit.thrust_demand` with this script's smoothing."""
    return battery_fit.thrust_demand(pos, i_motor, mass_kg, dt_s, SMOOTH_S)


def load_flight(path: Path, mass_kg: float = MASS_KG) -> Flight:
    a = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    v = a[:, 3]
    i0 = motor_start_index(v)
    t = np.arange(len(v)) * DT_S
    return Flight(path.stem.replace("Real_path_", "flight "), t, v, thrust_demand(a[:, :3], i0, mass_kg),
                  float(t[i0]), float(np.mean(v[:i0])))


def flight_number(path: Path) -> int:
    m = re.search(r"(\d+)$", path.stem)
    return int(m.group(1)) if m else 0


def load_flights(data: Path, mass_kg: float = MASS_KG) -> list[Flight]:
    """The CF2.0 flights in the dataset's order, each labelled with its pack (`pack_of`)."""
    files = sorted(find_real_path(data).glob("*.csv"), key=flight_number)
    return [dataclasses.replace(f, group=pack_of(f)) for f in (load_flight(p, mass_kg) for p in files)]


# --- the packs ----------------------------------------------------------------------------------
def voltage_noise(f: Flight, skip_s: float = NOISE_SKIP_S) -> float:
    """Sample-to-sample voltage noise in flight [V]: std of the first difference / √2, from
    ``skip_s`` after motor start to the end."""
    d = np.diff(f.v[f.t >= f.t_motor_s + skip_s])
    return float(np.std(d) / math.sqrt(2.0))


def pack_of(f: Flight, threshold_v: float = PACK_NOISE_V) -> str:
    """``craciun_pack_b`` if the flight's `voltage_noise` is at least ``threshold_v``, else
    ``craciun_pack_a``: the rule that splits the CF2.0 flights into packs. It reads none of the
    judged metrics (RMSE, end voltage, sag, 3.2 V time) and nothing of a fit."""
    return "craciun_pack_b" if voltage_noise(f) >= threshold_v else "craciun_pack_a"


def takeoff_step_per_ampere(f: Flight, window_s: tuple[float, float] = STEP_WINDOW_S) -> float:
    """The pack's resistance as the take-off step shows it [Ω]: (rest voltage − mean voltage over
    ``window_s`` after motor start) / (mean current there − the idle current)."""
    lo, hi = window_s
    w = (f.t >= f.t_motor_s + lo) & (f.t < f.t_motor_s + hi)
    di = float(np.mean([current_draw(x) for x in f.thrust_n[w]])) - current_draw(0.0)
    return (f.v_rest - float(np.mean(f.v[w]))) / di


def split(flights: list[Flight]) -> tuple[list[Flight], list[Flight]]:
    """Within each group, every other flight in the dataset's order: its positions 0, 2, 4 …
    train, 1, 3, 5 … judge (each list in the dataset's order)."""
    train, held = [], []
    for g in dict.fromkeys(f.group for f in flights):
        mine = [f for f in flights if f.group == g]
        train += mine[0::2]
        held += mine[1::2]
    order = {id(f): k for k, f in enumerate(flights)}
    return sorted(train, key=lambda f: order[id(f)]), sorted(held, key=lambda f: order[id(f)])


# --- data: CF2.1 (CrazyPAD uSD logs) ------------------------------------------------------------
CF21_MODEL = ModelParams()
"""The motor model the CF2.1 currents are read through: the SITL's defaults (legacy propellers,
the CF2.x's stock ones; 8-bit PWM)."""
INTACT = ("normal_flight", "add_weight")
"""CrazyPAD conditions whose propellers are intact (the damaged ones' current is read through the
intact propeller's curve too; their rows are also reported apart)."""


def cf21_thrust(pwm: np.ndarray, vbat: np.ndarray, params: ModelParams = CF21_MODEL) -> np.ndarray:
    """Total static thrust [N] per sample of the four motors at PWM ``pwm`` (n, 4) and supply
    ``vbat`` (n,): the SITL's `Motors.static_force` (duty × V_bat through the propeller's curve)."""
    m = Motors(params, DT_S, float(vbat[0]))
    out = np.empty(len(vbat))
    for k, (row, v) in enumerate(zip(pwm.tolist(), vbat.tolist())):
        m.set_vbat(v)
        out[k] = sum(m.static_force(int(p)) for p in row)
    return out


def load_usdlog_flight(path: Path, name: str, group: str) -> Flight:
    """One CrazyPAD log, on a 10 ms grid (voltage interpolated, PWM held)."""
    from cfctl.importers.usdlog import import_usdlog

    c = import_usdlog(path).columns
    ts = c["t_s"]
    pwm = np.stack([c[f"m{i}_pwm"] for i in range(1, 5)], axis=1)
    t = np.arange(0.0, ts[-1], DT_S)
    held = np.clip(np.searchsorted(ts, t, side="right") - 1, 0, len(ts) - 1)
    v = np.interp(t, ts, c["vbat_v"])
    pwm = pwm[held]
    thrust = cf21_thrust(pwm, v)
    on = pwm.sum(axis=1) > 0
    edges = np.nonzero(np.diff(on.astype(int)))[0] + 1
    if not on.any() or on[0]:
        raise ValueError(f"{path}: no motor start after a rest")
    t_motor = float(t[edges[0]])
    grounded = tuple((float(t[a]), float(t[b])) for a, b in zip(edges[1::2], edges[2::2]))
    return Flight(name, t, v, thrust, t_motor, float(np.mean(v[t < t_motor])), grounded, group)


def load_crazypad(data: Path) -> list[Flight]:
    """Every ``E*_logNN`` under ``data`` (condition = its folder), grouped by airframe, sorted by
    condition and log number."""
    files = sorted(p for p in data.rglob("E*_log*") if p.is_file() and p.suffix == ""
                   and "controller_data" not in p.parts)
    if not files:
        raise SystemExit(f"no CrazyPAD uSD logs (E*_logNN) below {data}")
    return [load_usdlog_flight(p, f"{p.parent.name}/{p.name}", "crazypad_" + p.name.split("_")[0].lower())
            for p in files]


def intact(f: Flight) -> bool:
    return f.name.startswith(INTACT)


# --- the SITL's battery over a flight -----------------------------------------------------------
@dataclass(frozen=True)
class Rule:
    """The battery parameters of a flight: ``params`` for every flight, or with ``step_gain``
    set, R0 = step_gain × that flight's `takeoff_step_per_ampere` (the first-2-s model)."""

    params: ModelParams
    step_gain: float | None = None
    step_window_s: tuple[float, float] = STEP_WINDOW_S

    def for_flight(self, f: Flight) -> ModelParams:
        p = dataclasses.replace(self.params, battery_vbat0=f.v_rest)
        if self.step_gain is None:
            return p
        r0 = self.step_gain * takeoff_step_per_ampere(f, self.step_window_s)
        return dataclasses.replace(p, battery_r_int_ohm=r0)


def _rule(x: ModelParams | Rule) -> Rule:
    return x if isinstance(x, Rule) else Rule(x)


def simulate(flight: Flight, params: ModelParams | Rule) -> np.ndarray:
    """V_bat per sample: the SITL's battery (`cfcore.battery`, parameters as `sitl.battery` takes
    them), started at the flight's rest voltage."""
    return simulate_vbat(flight.thrust_n, battery_params(_rule(params).for_flight(flight)), flight.v_rest)


def with_theta(base: ModelParams | Rule, theta: np.ndarray, names: tuple[str, ...] = FIT_NAMES) -> Rule:
    r = _rule(base)
    vals = {n: float(math.exp(min(x, 30.0))) for n, x in zip(names, theta)}  # a runaway stays finite
    gain = vals.pop(STEP_GAIN, r.step_gain)
    return Rule(dataclasses.replace(r.params, **vals), gain, r.step_window_s)


def residuals(flights: list[Flight], params: ModelParams | Rule) -> list[np.ndarray]:
    """Per flight: (simulated − logged) from motor start, / √n (so Σ r² = Σ per-flight MSE)."""
    r = _rule(params)
    return [battery_fit.trace_residuals([f], battery_params(r.for_flight(f)))[0] for f in flights]


@dataclass
class Fit:
    rule: Rule
    theta: np.ndarray
    cost: float
    """Σ over flights of the per-flight MSE [V²] at the fit."""
    iterations: int
    names: tuple[str, ...] = FIT_NAMES

    @property
    def params(self) -> ModelParams:
        return self.rule.params

    def values(self) -> dict[str, float]:
        """The fitted values by name."""
        return {n: float(math.exp(x)) for n, x in zip(self.names, self.theta)}


def fit(flights: list[Flight], base: ModelParams | Rule, x0: dict[str, float],
        names: tuple[str, ...] = FIT_NAMES, max_iter: int = 30, tol: float = 1e-7) -> Fit:
    """Levenberg–Marquardt in log-parameters from ``x0`` (name → value;
    `cfcore.battery_fit.levenberg_marquardt`)."""
    theta, cost, it = battery_fit.levenberg_marquardt(
        lambda th: residuals(flights, with_theta(base, th, names)),
        np.log(np.array([x0[n] for n in names], dtype=float)), max_iter, tol)
    return Fit(with_theta(base, theta, names), theta, cost, it, names)


def bootstrap_intervals(flights: list[Flight], f: Fit, n_boot: int = 30, seed: int = 1,
                        max_iter: int = 8) -> dict[str, tuple[float, float]]:
    """95 % percentile intervals by resampling the training flights with replacement and refitting
    (each refit starts at the fit ``f``; ``n_boot`` replicates — few, so the ends are rough)."""
    rng = np.random.default_rng(seed)
    start = f.values()
    draws = []
    for _ in range(n_boot):
        sample = [flights[i] for i in rng.integers(0, len(flights), len(flights))]
        b = fit(sample, f.rule, start, f.names, max_iter=max_iter, tol=1e-5)
        draws.append(list(b.values().values()))
    lo, hi = np.percentile(np.array(draws), [2.5, 97.5], axis=0)
    return {k: (float(a), float(c)) for k, a, c in zip(f.names, lo, hi)}


# --- judging ------------------------------------------------------------------------------------
METRICS = ("vbat_rmse_v", "vbat_end_error_v", "sag_error_v", "low_voltage_time_error_s")
RECOVERY = "recovery_error_v"


def judge(flights: list[Flight], params: ModelParams | Rule, from_s: float = 0.0) -> list[dict]:
    """`vbat_metrics` per flight (the RMSE from ``from_s`` after motor start when > 0) and, for a
    flight with a stretch on the ground, the error of the recovery in the first one."""
    rows = []
    for f in flights:
        sim = simulate(f, params)
        m = vbat_metrics(f.t, f.v, sim, f.t_motor_s).as_dict()
        if from_s > 0.0:
            late = f.t >= f.t_motor_s + from_s
            m["vbat_rmse_v"] = rmse(sim[late], f.v[late])
        if f.grounded:
            off, on = f.grounded[0]
            real = recovery(f.t, f.v, off, on)
            m.update(recovery_v=real, **{RECOVERY: recovery(f.t, sim, off, on) - real})
        rows.append({"flight": f.name, "group": f.group, **m})
    return rows


def medians(rows: list[dict], keys: tuple[str, ...] = METRICS) -> dict[str, float | None]:
    """Median of each metric (of |x| for the signed ones)."""
    return {k: median_abs([r.get(k) for r in rows]) for k in keys}


def by_group(rows: list[dict], keys: tuple[str, ...] = METRICS) -> dict[str, dict]:
    """`medians` per group and over all rows (``all``), with the number of flights."""
    out = {}
    for g in [*dict.fromkeys(r["group"] for r in rows), "all"]:
        mine = [r for r in rows if g in ("all", r["group"])]
        out[g] = {"flights": len(mine), **medians(mine, keys)}
    return out


# --- the reports --------------------------------------------------------------------------------
def fit_packs(flights: list[Flight], n_boot: int = 0,
              log: Callable[[str], None] = lambda _msg: None) -> dict[str, dict]:
    """Per pack (``Flight.group``): R0, R1, τ1 and γ fitted on its training flights (`split`),
    the capacity held at 250 mAh, and `judge` on its held-out ones; with ``n_boot`` bootstrap
    intervals. {pack: {train, judged, fitted, ci95, fit_rms_v, held_out}}."""
    train, held = split(flights)
    before = dataclasses.replace(ModelParams(), **OHMIC_BEFORE)
    x0 = {n: X0[n] for n in PACK_NAMES}
    per_pack = {}
    for g in dict.fromkeys(f.group for f in flights):
        tr = [f for f in train if f.group == g]
        ju = [f for f in held if f.group == g]
        log(f"fitting {g} on {len(tr)} flights …")
        fp = fit(tr, before, x0, PACK_NAMES)
        ci = bootstrap_intervals(tr, fp, n_boot) if n_boot else {}
        per_pack[g] = {"train": [f.name for f in tr], "judged": [f.name for f in ju],
                       "fitted": fp.values(), "ci95": ci, "fit_rms_v": math.sqrt(fp.cost / len(tr)),
                       "held_out": judge(ju, fp.rule)}
    return per_pack


def craciun_report(data: Path, mass_kg: float, n_boot: int, step_window_s: tuple[float, float],
                   log: Callable[[str], None]) -> dict:
    """The CF2.0 tables: per pack, shared, before, the SITL's defaults and the first-2-s model."""
    flights = load_flights(data, mass_kg)
    train, held = split(flights)
    packs = list(dict.fromkeys(f.group for f in flights))
    out: dict = {
        "dataset": "Craciun CF2.0 battery data (doi:10.1007/978-3-031-87537-3_10)",
        "mass_kg": mass_kg,
        "pack_rule": f"voltage_noise >= {PACK_NOISE_V * 1e3:.1f} mV (from {NOISE_SKIP_S:g} s after motor "
                     "start) -> craciun_pack_b, else craciun_pack_a",
        "flights": [{"flight": f.name, "pack": f.group, "noise_mv": round(voltage_noise(f) * 1e3, 2),
                     "step_per_a_ohm": round(takeoff_step_per_ampere(f, step_window_s), 4),
                     "v_rest": round(f.v_rest, 3),
                     "role": "train" if any(f is x for x in train) else "judged"}
                    for f in flights],
    }
    before = dataclasses.replace(ModelParams(), **OHMIC_BEFORE)
    x0 = {n: X0[n] for n in PACK_NAMES}
    per_pack = fit_packs(flights, n_boot, log)
    rows_pack = [r for g in packs for r in per_pack[g]["held_out"]]
    log(f"fitting one shared set on {len(train)} flights …")
    fs = fit(train, before, x0, PACK_NAMES)
    log("fitting the first-2-s model …")
    step_rule = Rule(before, 1.0, step_window_s)
    names2 = (STEP_GAIN, *PACK_NAMES[1:])
    f2 = fit(train, step_rule, {n: X0[n] for n in names2}, names2)
    log(f"fitting each of the {len(held)} judged flights on itself (the in-sample floor) …")
    self_fit = [judge([f], fit([f], before, x0, PACK_NAMES).rule)[0] for f in held]
    rows = {"before": judge(held, before), "shared_fit": judge(held, fs.rule),
            "sitl_defaults": judge(held, ModelParams()), "per_pack": rows_pack,
            "first_2s": judge(held, f2.rule, FROM_S),
            "sitl_defaults_from_2s": judge(held, ModelParams(), FROM_S),
            "per_pack_from_2s": [r for g in packs
                                 for r in judge([f for f in held if f.group == g],
                                                Rule(dataclasses.replace(before, **per_pack[g]["fitted"])),
                                                FROM_S)],
            "self_fit": self_fit}
    out.update(per_pack=per_pack, shared_fit=fs.values(), first_2s_fit=f2.values(),
               step_window_s=list(step_window_s),
               sitl_defaults={n: getattr(ModelParams(), n) for n in FIT_NAMES},
               held_out_medians={k: by_group(r) for k, r in rows.items()},
               held_out_rows=rows)
    return out


def crazypad_report(data: Path, n_boot: int, log: Callable[[str], None]) -> dict:
    """The CF2.1 table: R0, R1, τ1 and γ fitted on every other log of each airframe, judged on
    the rest with the recovery; beside it the same with τ1 held at the SITL's 6.4 s."""
    flights = load_crazypad(data)
    train, held = split(flights)
    base = ModelParams()
    keys = (*METRICS, RECOVERY)
    out: dict = {"dataset": "CrazyPAD (doi:10.3390/data9060079), motor_data",
                 "train": [f.name for f in train], "judged": [f.name for f in held]}
    rows = {"sitl_defaults": judge(held, base)}
    for label, names in (("fit", CF21_NAMES), ("fit_tau1_held", CF21_TAU_HELD)):
        log(f"fitting the CF2.1 ({label}) on {len(train)} flights …")
        f = fit(train, base, {n: X0[n] for n in names}, names)
        out[label] = {"fitted": f.values(), "ci95": bootstrap_intervals(train, f, n_boot) if n_boot else {}}
        rows[label] = judge(held, f.rule)
    for k in list(rows):
        rows[k + "_damaged_props"] = [r for r in rows[k] if not r["flight"].startswith(INTACT)]
    out.update(real_recovery_v=median_abs([r["recovery_v"] for r in rows["sitl_defaults"]]),
               held_out_medians={k: by_group(r, keys) for k, r in rows.items()}, held_out_rows=rows)
    return out


# --- vehicle files ------------------------------------------------------------------------------
def identify_airframe(data: Path, names: list[str], airframe: str) -> dict:
    """`cfctl identify`'s motor efficiencies, effective mass and motor lag of one CrazyPAD airframe
    from its normal-flight logs among ``names`` (``condition/E8_log01``), each imported first:
    {parameters: {mass, tau, fw_release, prop: {value, ci95, source}}, motor_efficiency[_ci95]}."""
    import tempfile

    from cfctl.identify import IdentifyOptions, identify
    from cfctl.importers import import_logs

    mine = sorted(n for n in names if n.startswith("normal_flight/") and n.split("/")[1].startswith(airframe))
    if not mine:
        return {}
    with tempfile.TemporaryDirectory(prefix="identify-") as tmp:
        logs = [import_logs("usdlog", [str(next(data.rglob(n)))], Path(tmp) / n.replace("/", "-"))[0].path
                for n in mine]
        r = identify(logs, IdentifyOptions(fit=("motor_eff", "mass", "tau")))
    where = f"cfctl identify, fitted on {', '.join(mine)}"
    params = {k: {"value": p["value"], "ci95": p["ci95"], "source": f"{where}; {p['source']}"}
              for k, p in r.parameters.items() if k != "motor_eff" and p.get("value") is not None}
    return {"parameters": params, "motor_efficiency": r.motor_efficiency,
            "motor_efficiency_ci95": None if r.motor_efficiency_ci95 is None
            else [list(x) for x in zip(*r.motor_efficiency_ci95)]}



def write_vehicle(path: Path, name: str, source: str, fitted: dict[str, float],
                  ci95: dict[str, tuple[float, float]], fit_source: str,
                  held: dict[str, float] | None = None, mass_kg: float | None = None,
                  motors: dict | None = None) -> None:
    """A vehicle file (``version: 1``; keys = `sitl.config.OPTIONS` names) with the fitted values;
    ``mass_kg``: the mass the current was read at, which the vehicle must fly to draw it;
    ``motors``: `identify_airframe`'s parameters and motor efficiencies."""
    import yaml

    params = {}
    for k, p in ((motors or {}).get("parameters") or {}).items():
        params[k] = p
    if mass_kg is not None:
        params["mass"] = {"value": mass_kg, "ci95": None,
                          "source": "assumed (the dataset states none): the battery's current was read "
                                    "from the thrust the path needed at this mass"}
    for field, value in fitted.items():
        lo_hi = ci95.get(field)
        params[OPTION_OF[field]] = {"value": float(f"{value:.4g}"),
                                    "ci95": None if not lo_hi else [float(f"{x:.4g}") for x in lo_hi],
                                    "source": fit_source}
    for field, value in (held or {}).items():
        params[OPTION_OF[field]] = {"value": value, "ci95": None, "source": "held, not fitted"}
    doc = {"version": 1, "name": name, "source": source, "parameters": params}
    if motors and motors.get("motor_efficiency"):
        doc["motor_efficiency"] = motors["motor_efficiency"]
        doc["motor_efficiency_ci95"] = motors["motor_efficiency_ci95"]
    path.write_text(yaml.safe_dump(doc, sort_keys=False, allow_unicode=True, width=100))


def _fmt(x) -> str:
    return "—" if x is None else f"{x:.3f}" if abs(x) < 10 else f"{x:.1f}"


def _table(title: str, meds: dict[str, dict], keys: tuple[str, ...], err) -> None:
    print(f"\n{title}", file=err)
    print(f"{'model':<30}{'group':<20}{'n':>3}" + "".join(f"{k[:18]:>20}" for k in keys), file=err)
    for model, groups in meds.items():
        for g, m in groups.items():
            cells = "".join(f"{_fmt(m[k]):>20}" for k in keys)
            print(f"{model:<30}{g:<20}{m['flights']:>3}{cells}", file=err)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=Path("data"),
                    help="folder holding Real_path/ (or one folder below it does); default data/")
    ap.add_argument("--crazypad", type=Path, help="folder with the CrazyPAD uSD logs below it (CF2.1)")
    ap.add_argument("--mass", type=float, default=MASS_KG, help="assumed CF2.0 mass [kg]")
    ap.add_argument("--step-window", type=float, nargs=2, default=STEP_WINDOW_S, metavar=("FROM", "TO"),
                    help="where after motor start the take-off step is read [s]")
    ap.add_argument("--boot", type=int, default=20,
                    help="bootstrap refits per fitted set (0 = none; the slow part)")
    ap.add_argument("--vehicles", type=Path, help="write one vehicle file per pack/airframe here")
    ap.add_argument("--json", type=Path, help="also write the JSON here")
    args = ap.parse_args(argv)
    err = sys.stderr
    t0 = time.perf_counter()

    def log(msg: str) -> None:
        print(f"[{time.perf_counter() - t0:6.0f} s] {msg}", file=err)

    out = {"cf20": craciun_report(args.data, args.mass, args.boot, tuple(args.step_window), log)}
    if args.crazypad:
        out["cf21"] = crazypad_report(args.crazypad, args.boot, log)
    out["seconds"] = round(time.perf_counter() - t0, 1)
    text = json.dumps(out, indent=1)
    print(text)
    if args.json:
        args.json.write_text(text + "\n")

    c = out["cf20"]
    print(f"\nCF2.0: mass {args.mass * 1000:.0f} g assumed; packs by {c['pack_rule']}", file=err)
    for g, p in c["per_pack"].items():
        print(f"  {g}: fitted on {', '.join(p['train'])}; judged on {', '.join(p['judged'])}", file=err)
        for n, x in p["fitted"].items():
            lo_hi = p["ci95"].get(n)
            band = "" if not lo_hi else f"   95 % [{lo_hi[0]:.4g}, {lo_hi[1]:.4g}]"
            print(f"    {n:<24} {x:9.4g}{band}", file=err)
    print(f"  shared fit: {c['shared_fit']}\n  first-2-s fit: {c['first_2s_fit']}", file=err)
    _table("CF2.0 held out (RMSE of *_from_2s and first_2s from 2 s after motor start)",
           c["held_out_medians"], METRICS, err)
    if "cf21" in out:
        d = out["cf21"]
        print(f"\nCF2.1: fit {d['fit']['fitted']}\n  τ1 held: {d['fit_tau1_held']['fitted']}\n"
              f"  real recovery, median {d['real_recovery_v']:.3f} V", file=err)
        _table("CF2.1 held out", d["held_out_medians"], (*METRICS, RECOVERY), err)
    if args.vehicles:
        args.vehicles.mkdir(parents=True, exist_ok=True)
        src = ("Craciun, R., Crazyflie 2.0 battery data (CC BY-SA 4.0), doi:10.1007/978-3-031-87537-3_10; "
               f"flights of this pack by bench/battery_fit.py pack_of, mass {args.mass * 1000:.0f} g assumed")
        for g, p in c["per_pack"].items():
            write_vehicle(args.vehicles / f"{g}.yaml", g, src, p["fitted"], p["ci95"],
                          "bench/battery_fit.py, fitted on flights "
                          + ", ".join(x.split()[-1] for x in p["train"]),
                          {"battery_capacity_mah": 250.0}, args.mass)
        if "cf21" in out:
            d = out["cf21"]
            for airframe in sorted({n.split("/")[1].split("_")[0] for n in d["train"]}):
                name = f"crazypad_{airframe.lower()}"
                src21 = ("Masalimov et al., CrazyPAD, Data 2024, 9, 79, doi:10.3390/data9060079 (CF2.1, uSD logs); "
                         f"airframe {airframe}: battery shared by the CF2.1 flights, motors identified on its own")
                write_vehicle(args.vehicles / f"{name}.yaml", name, src21,
                              d["fit_tau1_held"]["fitted"], d["fit_tau1_held"]["ci95"],
                              f"bench/battery_fit.py, fitted on {', '.join(d['train'])}",
                              {"battery_capacity_mah": 250.0, "battery_tau1_s": ModelParams().battery_tau1_s},
                              motors=identify_airframe(args.crazypad, d["train"], airframe))
        log(f"vehicle files in {args.vehicles}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
