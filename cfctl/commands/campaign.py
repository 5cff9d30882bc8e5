"""``cfctl campaign MISSION``: many full SITL flights over drawn vehicles and conditions."""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
from dataclasses import replace
from pathlib import Path

from rich.console import Console
from rich.table import Table
from rich.text import Text

from cfcore.engine import SCHEDULER_ENV
from cfcore.errors import InputError
from cfctl.campaign import (
    CONTROLLERS,
    OUTCOMES,
    PARAMS_FACTOR,
    CampaignConfig,
    CampaignResult,
    campaign_target,
    check_flight_options,
    parse_factor,
)
from cfctl.commands.argtypes import MODE_HELP, integer
from cfctl.commands.engine_args import add_engine_arguments, engine_options, print_summary, progress_bar
from cfctl.flight import Mode
from cfctl.mission import load_mission
from cfctl.outputpath import output_dir, output_file
from cfctl.params import default_params_path

MAX_FLIGHTS = 1_000_000
"""Most draws of one campaign: every flight's summary stays in memory until the end (≈ 4 kB
measured on a `FlightSummary`, 8 GB at this limit with both controllers), and each is a full SITL
flight; a typo such as ``--n 1000000000000`` is refused instead of running until killed."""
FLIGHTS_WHY = "every flight's summary is kept in memory (≈ 4 kB each): 1e6 flights is ≈ 4 GB"
MAX_SEED = 2**63 - 1


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("campaign", help="many full SITL flights over varied vehicles and conditions",
                       description="Fly MISSION N times in the SITL (each flight exactly `cfctl fly`), "
                                   "each with its own draw of the varied sitl:// options, and report "
                                   "success rates, step metrics, worst cases and sensitivities.")
    p.add_argument("mission", help="mission file, e.g. missions/paper_step.yaml")
    p.add_argument("--n", type=integer(1, MAX_FLIGHTS, why=FLIGHTS_WHY), default=100,
                   help="number of draws (default 100)")
    p.add_argument("--seed", type=integer(0, MAX_SEED), default=0, help="campaign seed (default 0)")
    p.add_argument("--vary", action="append", default=[], metavar="NAME=LO..HI|NAME=A,B,C",
                   help="a varied factor: any sitl:// option (e.g. mass=0.027..0.033, "
                        "latency_ms=0..20, disturbance=none,gust) or params=FILE,FILE; repeatable")
    p.add_argument("--uri", default="sitl://", help="base sitl:// URI with the fixed options "
                                                    "(default sitl://); a factor overrides it")
    p.add_argument("--mode", choices=[m.value for m in Mode], default="host",
                   help=MODE_HELP + " (default host)")
    p.add_argument("--controller", choices=[*CONTROLLERS, "both"], default="ftsmc",
                   help="ftsmc, pid, or both (every draw flown by each: a paired comparison)")
    p.add_argument("--params", default=None,
                   help="controller parameter file (default firmware_params/paper.yaml)")
    p.add_argument("--band-pct", type=float, default=2.0,
                   help="settling band in %% of the step (default 2, as cfctl report)")
    add_engine_arguments(p)
    p.add_argument("--index", type=integer(0, MAX_SEED), default=None,
                   help="fly only flight INDEX of the campaign with --seed (re-run a worst case)")
    p.add_argument("--log", default=None, metavar="PATH.csv",
                   help="with --index: write that flight's CSV (and sidecar) here")
    p.add_argument("--logs", default=None, metavar="DIR",
                   help="keep every flight's CSV and sidecar in DIR (on each worker's file system)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="write summary.json, flights.csv and the figures (rmse_hist.png, "
                        "sensitivity.png) there")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    return p


def build_config(args: argparse.Namespace) -> CampaignConfig:
    """Arguments → a validated `CampaignConfig` (every bad value → `InputError`, exit 2)."""
    from cfctl.controllers import load_controller_params

    if args.n < 1:
        raise InputError("--n", str(args.n), "must be ≥ 1")
    if not args.band_pct > 0:
        raise InputError("--band-pct", str(args.band_pct), "must be > 0")
    if args.log and args.index is None:
        raise InputError("--log", args.log, "names one flight's CSV: give --index too (or --logs DIR)")
    check_output_paths(args)
    mission = load_mission(args.mission)
    if mission.spec.simulation.model == "ideal":
        raise InputError(args.mission, "simulation.model",
                         "'ideal' missions run in the paper's ideal setting only (cfctl reproduce)")
    base = campaign_target(args.uri)
    factors = tuple(parse_factor(v, base) for v in args.vary)
    names = [f.name for f in factors]
    for name in names:
        if names.count(name) > 1:
            raise InputError("--vary", name, "factor given twice")
    default_path = str(Path(args.params) if args.params else default_params_path())
    n, first = args.n, 0
    if args.index is not None:
        if args.index < 0:
            raise InputError("--index", str(args.index), "must be ≥ 0")
        n, first = 1, args.index
    controllers = CONTROLLERS if args.controller == "both" else (args.controller,)
    cfg = CampaignConfig(mission=mission, params={}, params_path=default_path, n=n,
                         seed=args.seed, factors=factors, base_uri=args.uri, base=base, mode=args.mode,
                         controllers=controllers, first_index=first, logs_dir=args.logs,
                         log_path=args.log, band_pct=args.band_pct, rerun_flags=rerun_flags(args))
    check_flight_options(cfg)  # before the parameter files print their notes
    quiet = Console(stderr=True)
    files = [default_path] + [v for f in factors if f.name == PARAMS_FACTOR for v in f.values]
    params = {path: load_controller_params(path, console=quiet) for path in dict.fromkeys(files)}
    return replace(cfg, params=params)


def check_output_paths(args: argparse.Namespace) -> None:
    """``--out``, ``--logs`` and ``--log`` checked before anything flies (`InputError`): a file
    where a directory is named, or a missing parent, would otherwise fail after every flight
    (``--out``) or fail every flight (``--logs``). ``--logs`` on a Dask scheduler's workers is
    their file system's, not this one's: not checked here."""
    if args.out:
        output_dir(args.out, "--out")
    remote = getattr(args, "engine", "process") == "dask" and \
        (getattr(args, "scheduler", None) or os.environ.get(SCHEDULER_ENV))
    if args.logs and not remote:
        output_dir(args.logs, "--logs")
    if args.log:
        output_file(args.log, "--log")


def rerun_flags(args: argparse.Namespace) -> str:
    """The flags that decide a flight's draw and setting (for the re-run commands)."""
    out = [f"--vary {v}" for v in args.vary]
    if args.uri != "sitl://":
        out.append(f"--uri '{args.uri}'")
    if args.mode != "host":
        out.append(f"--mode {args.mode}")
    if args.params:
        out.append(f"--params {args.params}")
    return " ".join(out)


SHOWN = {"rmse_m": ("RMSE", 100.0, "cm"), "max_error_m": ("max |e|", 100.0, "cm"),
         "max_tilt_deg": ("max tilt", 1.0, "°"), "true_rmse_m": ("true RMSE", 100.0, "cm"),
         "drift_m": ("drift", 100.0, "cm"), "worst_settling_s": ("worst settle", 1.0, "s"),
         "aborted": ("aborted", 1.0, "0/1")}
"""How each outcome is shown: (label, scale from its SI value, unit), the same in every table and figure."""


def _f(v, fmt: str = ".2f", scale: float = 1.0) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "—"
    return format(v * scale, fmt)


def _table(title: str, columns: list[str], caption: str | None = None) -> Table:
    t = Table(title=title, caption=caption)
    for i, c in enumerate(columns):
        t.add_column(c, justify="left" if i == 0 else "right", no_wrap=i == 0)
    return t


def render(summary: dict) -> list:
    c = summary["config"]
    factors = ", ".join(f"{f['name']}" for f in c["factors"]) or "none"
    head = (f"campaign: {c['mission']}, {c['n']} draws, seed {c['seed']}, {c['mode']} mode, "
            f"varied: {factors}")
    out = []
    t = _table(head, ["controller", "flights", "completed", "success", "aborted by reason"])
    for name, s in summary["controllers"].items():
        why = ", ".join(f"{k} {v}" for k, v in s["aborted_by_reason"].items()) or "—"
        t.add_row(name, str(s["flights"]), str(s["completed"]), f"{100 * s['success_rate']:.1f} %", why)
    out.append(t)
    t = _table("whole mission (completed flights): ‖p − p_ref‖ and tilt",
               ["controller", "RMSE p50 cm", "p90", "max", "max |e| p50 cm", "max", "tilt p50 °", "max"])
    for name, s in summary["controllers"].items():
        r, e, a = (s["mission"][k] for k in ("rmse_m", "max_error_m", "max_tilt_deg"))
        t.add_row(name, _f(r.get("p50_m"), scale=100), _f(r.get("p90_m"), scale=100),
                  _f(r.get("max_m"), scale=100), _f(e.get("p50_m"), scale=100),
                  _f(e.get("max_m"), scale=100), _f(a.get("p50_deg"), ".1f"), _f(a.get("max_deg"), ".1f"))
    out.append(t)
    t = _table("the same flights judged by the true state (SITL ground truth)",
               ["controller", "true RMSE p50 cm", "p90", "max", "drift p50 cm", "p90", "max",
                "true tilt max °"],
               caption="drift: ‖estimate − truth‖ at the end; the controller only sees the estimate")
    for name, s in summary["controllers"].items():
        r, d, a = (s["mission"][k] for k in ("true_rmse_m", "drift_m", "max_true_tilt_deg"))
        t.add_row(name, _f(r.get("p50_m"), scale=100), _f(r.get("p90_m"), scale=100),
                  _f(r.get("max_m"), scale=100), _f(d.get("p50_m"), scale=100),
                  _f(d.get("p90_m"), scale=100), _f(d.get("max_m"), scale=100),
                  _f(a.get("max_deg"), ".1f"))
    out.append(t)
    t = _table("per step (completed flights): p50 / p90", ["step", "ctrl", "rise s", "OS %", "settle s",
                                                           "not settled", "RMSE cm"],
               caption=f"settling band {c['settling_band_pct']:g} % of the step; rise 10–90 %")
    for name, s in summary["controllers"].items():
        for key, d in s["steps"].items():
            t.add_row(f"{key} {d['step_m']:+.2f} m @{d['t_step_s']:.1f}s", name,
                      _p50_p90(d["rise_time_s"], "s"), _p50_p90(d["overshoot_pct"], "pct", fmt=".1f"),
                      _p50_p90(d["settling_time_s"], "s"), str(d["settling_time_s"]["undefined"]),
                      _p50_p90(d["rmse_m"], "m", 100.0))
    out.append(t)
    worst = [(name, w) for name, s in summary["controllers"].items() for w in s["worst"]]
    if worst:
        example = worst[0][1]["rerun"]
        t = _table("worst flights (aborted first, then largest RMSE)",
                   ["ctrl #", "outcome", "RMSE cm", "true cm", "drift cm", "tilt °", "draws"])
        for name, w in worst:
            draws = " ".join(f"{k}={_short(v)}" for k, v in w["draws"].items())
            t.add_row(f"{name} {w['index']}", w["kind"], _f(w["rmse_m"], scale=100),
                      _f(w["true_rmse_m"], scale=100), _f(w["drift_m"], scale=100),
                      _f(w["max_tilt_deg"], ".1f"), draws)
        out.append(t)
        out.append(Text(f"fly #{worst[0][1]['index']} again alone: {example['campaign']}\n"
                        f"  or: {example['fly']}\n  (every listed flight's commands: \"rerun\" in the JSON)"))
    sens = [(n, s["sensitivity"]) for n, s in summary["controllers"].items() if s["sensitivity"]]
    if sens:
        t = _table("sensitivity: Spearman ρ of each outcome with each factor (sets: median per value)",
                   ["factor", "ctrl", *(f"{SHOWN[k][0]} [ρ | {SHOWN[k][2]}]" for k in OUTCOMES)],
                   caption="* |ρ| > 1.96/√(n−1): unlikely (5 %) if the outcome did not depend on the factor")
        for name, sv in sens:
            for fac, entry in sv.items():
                cells = []
                for k in OUTCOMES:
                    e = entry[k]
                    if "spearman" in e:
                        cells.append(_f(e["spearman"], "+.2f") + ("*" if e["significant_5pct"] else ""))
                    else:
                        scale = SHOWN[k][1]
                        cells.append(" ".join(f"{v}:{_f(m['median'], '.3g', scale)}" for v, m in e.items()))
                t.add_row(fac, name, *cells)
        out.append(t)
    cmp_ = summary.get("ftsmc_vs_pid")
    if cmp_:
        t = _table(f"FTSMC − PID on the same {cmp_['pairs']} draws ({cmp_['both_completed']} both "
                   f"completed; only FTSMC {cmp_['only_ftsmc_completed']}, only PID "
                   f"{cmp_['only_pid_completed']})", ["outcome", "median Δ", "mean Δ", "FTSMC lower",
                                                     "PID lower"])
        for k in ("rmse_m", "max_error_m", "max_tilt_deg", "true_rmse_m", "drift_m"):
            label, scale, unit = SHOWN[k]
            if k in cmp_:
                d = cmp_[k]
                t.add_row(f"{label} [{unit}]", _f(d["median_difference"], "+.2f", scale),
                          _f(d["mean_difference"], "+.2f", scale), str(d["ftsmc_lower"]),
                          str(d["pid_lower"]))
        out.append(t)
    return out


def _p50_p90(dist: dict, unit: str, scale: float = 1.0, fmt: str = ".2f") -> str:
    return f"{_f(dist.get(f'p50_{unit}'), fmt, scale)} / {_f(dist.get(f'p90_{unit}'), fmt, scale)}"


def _short(v) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def cost_line(summary: dict) -> str:
    k = summary["cost"]
    where = f" ({k['engine']} at {k['scheduler']})" if k.get("scheduler") else f" ({k['engine']})"
    return (f"{k['flights']} flights in {k['wall_s']:.1f} s wall on {k['workers']} worker(s){where}; "
            f"{_f(k['cpu_s_per_flight'])} CPU s and {_f(k['sim_s_per_flight'], '.1f')} simulated s per "
            f"flight ({_f(k['realtime_factor_per_core'], '.0f')}× real time per core): 10 000 flights "
            f"in 1 h need ≈ {_f(k['workers_for_10000_flights_in_1_h'], '.1f')} workers")


def write_outputs(out: Path, res: CampaignResult, summary: dict, console: Console) -> None:
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").write_text(json.dumps(summary, indent=2, allow_nan=False) + "\n")
    factor_names = [f.name for f in res.cfg.factors]
    step_keys = sorted({f"{s.axis}{s.index}" for f in res.flights for s in f.steps})
    with (out / "flights.csv").open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["index", "controller", *factor_names, "sitl_seed", "outcome", "kind", "reason",
                    "rmse_m", "max_error_m", "max_tilt_deg", "true_rmse_m", "drift_m",
                    "max_true_tilt_deg", "sim_s", "cpu_s",
                    *(f"{k}_settling_s" for k in step_keys), "uri"])
        for f in res.flights:
            d = dict(f.draws)
            st = {f"{s.axis}{s.index}": s.settling_time_s for s in f.steps}
            w.writerow([f.index, f.controller, *(d.get(n, "") for n in factor_names), d.get("seed", ""),
                        f.outcome, f.kind, f.reason,
                        *(_csv(x) for x in (f.rmse_m, f.max_error_m, f.max_tilt_deg, f.true_rmse_m,
                                            f.drift_m, f.max_true_tilt_deg, f.sim_s, f.cpu_s)),
                        *(_csv(st.get(k, math.nan)) for k in step_keys), f.uri])
    try:
        import numpy as np

        from cfctl.plot import plot_histogram, plot_scatter

        title = f"campaign {res.cfg.mission.name}: {res.cfg.n} draws, seed {res.cfg.seed}"
        rmse = {f"{c} RMSE [m]": np.array([f.value("rmse_m") for f in res.of(c)])
                for c in res.cfg.controllers}
        plot_histogram(rmse, {}, out / "rmse_hist.png", title=title, xlabel="mission RMSE ‖p − p_ref‖ [m]")
        numeric = [f for f in res.cfg.factors if f.numeric]
        if numeric:
            first = res.of(res.cfg.controllers[0])
            inputs = {_with_unit(f.name, res.cfg.base.option_unit(f.name)):
                      np.array([float(dict(x.draws)[f.name]) for x in first]) for f in numeric}
            samples = {f"{c} {SHOWN[k][0]} [{SHOWN[k][2]}]": SHOWN[k][1] * np.array([x.value(k) for x in res.of(c)])
                       for c in res.cfg.controllers for k in ("rmse_m", "max_tilt_deg")}
            plot_scatter(samples, inputs, {}, out / "sensitivity.png", title=title, marker_size=6.0)
    except InputError as exc:
        console.print(f"[yellow]no figures:[/] {exc.reason}")


def _with_unit(name: str, unit: str) -> str:
    """An axis label: the factor and its unit (``[–]`` for a pure number, so none looks forgotten)."""
    return f"{name} [{unit or '–'}]"


def _csv(v: float) -> str:
    return "" if not math.isfinite(v) else repr(v)


def run(args: argparse.Namespace) -> int:
    from cfctl.campaign import run_campaign
    from cfctl.commands.sweep import _json_safe

    engine = engine_options(args)
    cfg = build_config(args)
    err = Console(stderr=True)
    with progress_bar("campaign", cfg.n * len(cfg.controllers), err) as progress:
        res = run_campaign(cfg, engine, progress=progress)
    summary = _json_safe(res.summary())
    if args.out:
        write_outputs(Path(args.out), res, summary, err)
    logs = [f"log: {f.log_path}" for f in res.flights if f.log_path and cfg.log_path]
    print_summary(summary, args.json, render, 160, cost_line(summary), *logs)
    return _exit_code(res, err)


def _exit_code(res, console: Console) -> int:
    """0, unless every flight was refused before take-off (a preflight no-go, bad input): then
    the campaign measured nothing and exits 1, naming the first refusal."""
    refused = [f for f in res.flights if f.kind in ("preflight", "error") and f.rows == 0]
    if res.flights and len(refused) == len(res.flights):
        console.print(f"[red]no flight took off:[/] all {len(refused)} refused "
                      f"(#{refused[0].index}: {refused[0].reason})")
        return 1
    return 0
