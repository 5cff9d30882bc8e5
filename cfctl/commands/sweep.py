"""``cfctl sweep``: Monte-Carlo settling times against the fixed-time bounds (29) and (48)."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

from cfcore.control.gains import FtsmcGains
from cfcore.errors import InputError
from cfctl.commands.argtypes import integer, real
from cfctl.commands.engine_args import (
    add_engine_arguments,
    engine_options,
    print_summary,
    print_worker_notes,
    progress_bar,
)
from cfctl.outputpath import output_dir
from sitl.batch import BACKENDS
from sitl.sweep import MODELS, Case, SweepConfig, SweepRanges, gains_for, run_sweep

MAX_VEHICLES = 10_000_000
"""Largest sweep: its results take 73 B per vehicle with two bands per loop (measured on the
`SweepResult` arrays), 0.73 GB at this limit before the summary's sorting copies; well inside a
24 GiB machine, and a typo such as ``--n 1000000000`` is refused instead of swapping."""
VEHICLES_WHY = "results take 73 B per vehicle: 1e7 vehicles is 0.73 GB"
MAX_DURATION_S = 3600.0
"""Longest simulated time per vehicle."""
MAX_STEPS = 10_000_000
"""duration × rate per vehicle."""


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("sweep", help="Monte-Carlo settling times vs the fixed-time bounds",
                       description="Simulate many initial conditions at once (batched simulator) "
                                   "and compare the settling times with the bounds (29), (48).")
    p.add_argument("--n", type=integer(1, MAX_VEHICLES, why=VEHICLES_WHY), default=10_000,
                   help="number of initial conditions (default 10000)")
    p.add_argument("--model", choices=MODELS, default="ideal",
                   help="ideal: the paper's model (torques applied, no limits); cf2: Crazyflie 2.0 "
                        "motors (mixer, saturation, lag); translational: system (11), perfect attitude")
    p.add_argument("--params", default=None, help="params YAML (default: the paper's Tables 1-3)")
    p.add_argument("--target", type=real(0.01, 1e4, "s"), default=None, metavar="SECONDS",
                   help="design the gains to a SECONDS bound first (cfcore.control.bounds.design)")
    p.add_argument("--seed", type=integer(0, 2**63 - 1), default=0,
                   help="seed of the drawn initial conditions (default 0: the same draws every run)")
    p.add_argument("--duration", type=real(0.0, MAX_DURATION_S, "s", lo_open=True), default=10.0,
                   help="simulated seconds (default 10)")
    p.add_argument("--rate", type=real(10.0, 100_000.0, "Hz"), default=1000.0,
                   help="control and RK4 rate [Hz] (default 1000)")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="write summary.json, settling.npz and the figures (settling_hist.png, "
                        "settling_vs_initial.png) there")
    add_engine_arguments(p)
    p.add_argument("--chunk", type=integer(1, 1_000_000), default=2000,
                   help="most vehicles per chunk (default 2000)")
    p.add_argument("--backend", choices=BACKENDS, default="auto",
                   help="simulator of each chunk: c (compiled with the host C compiler, vehicles in "
                        "SIMD lanes), numpy, or auto (default: c where a C compiler is found, else "
                        "numpy; translational always numpy); the same computation up to last-bit "
                        "differences (docs/sweep.md)")
    p.add_argument("--case", default=None, metavar="JSON",
                   help='run one given initial condition, e.g. \'{"p0":[1,0,0],"v0":[9,0,0]}\'')
    p.add_argument("--index", type=integer(0, MAX_VEHICLES - 1), default=None,
                   help="run only vehicle INDEX of the sweep with --seed (re-run a worst case)")
    r = SweepRanges()
    p.add_argument("--pos-err", type=real(0.0, 100.0, "m"), default=r.pos_err_m, help="max ‖e_p(0)‖ [m]")
    p.add_argument("--speed", type=real(0.0, 100.0, "m/s"), default=r.speed_mps, help="max ‖v(0)‖ [m/s]")
    p.add_argument("--tilt", type=real(0.0, 1.5, "rad"), default=r.tilt_rad, help="max |φ(0)|, |θ(0)| [rad]")
    p.add_argument("--yaw", type=real(0.0, 3.15, "rad"), default=r.yaw_rad, help="max |ψ(0)| [rad]")
    p.add_argument("--body-rate", type=real(0.0, 100.0, "rad/s"), default=r.rate_radps,
                   help="max |ω_i(0)| [rad/s]")
    p.add_argument("--dist-amplitude", type=real(0.0, 100.0), default=r.dist_amplitude,
                   help="disturbance amplitude A (0 = none; default 0.5 as Sec. 5.1)")
    p.add_argument("--phases", choices=("random", "zero"), default=r.phases,
                   help="disturbance phases: random per channel, or zero (d(0) = 0)")
    p.add_argument("--pos-tol", default="0.01,0.001", help="bands of ‖e_p‖ [m], comma separated")
    p.add_argument("--att-tol", default="0.01,0.001", help="bands of ‖e_Θ‖ [rad], comma separated")
    p.add_argument("--L1", type=real(0.0, 1e3), default=None, help="|ḋ| bound for (29) (default A·ω)")
    p.add_argument("--L2", type=real(0.0, 1e3), default=None, help="|ḋ| bound for (48) (default A·ω)")
    return p


def build_config(args: argparse.Namespace) -> tuple[SweepConfig, int | None]:
    """Arguments → (config, workers)."""
    if args.duration * args.rate > MAX_STEPS:
        raise InputError("--duration", f"{args.duration:g}", f"{args.duration:g} s at --rate "
                         f"{args.rate:g} Hz is over {MAX_STEPS:g} steps per vehicle")
    ranges = SweepRanges(args.pos_err, args.speed, args.tilt, args.yaw, args.body_rate,
                         args.dist_amplitude, SweepRanges().dist_omega_radps, args.phases)
    if args.params:
        from cfctl.params import load_params

        base = load_params(args.params).gains
    else:
        base = FtsmcGains()
    lw = ranges.dist_amplitude * ranges.dist_omega_radps
    L1 = args.L1 if args.L1 is not None else lw
    L2 = args.L2 if args.L2 is not None else lw
    if args.target is not None:
        from cfcore.control.bounds import design

        base = design(args.target, L1, L2, base)
    gains = gains_for(args.model, base)
    cases = None
    first = 0
    n = args.n
    if args.case is not None:
        cases = (Case.from_json(args.case),)
        n = 1
    elif args.index is not None:
        first, n = args.index, 1
    cfg = SweepConfig(n=n, model=args.model, gains=gains, seed=args.seed, duration_s=args.duration,
                      tick_hz=args.rate, ranges=ranges, L1=L1, L2=L2, cases=cases, first_index=first,
                      pos_tol=_tols("--pos-tol", args.pos_tol), att_tol=_tols("--att-tol", args.att_tol),
                      rerun_flags=rerun_flags(args), backend=args.backend)
    return cfg, args.workers


def rerun_flags(args: argparse.Namespace) -> str:
    """The flags that change the gains, the model or the sampling (for re-run commands)."""
    out = [f"--model {args.model}", f"--duration {args.duration:g}"]
    if args.params:
        out.append(f"--params {args.params}")
    if args.target is not None:
        out.append(f"--target {args.target:g}")
    if args.rate != 1000.0:
        out.append(f"--rate {args.rate:g}")
    r = SweepRanges()
    for flag, val, default in (("--pos-err", args.pos_err, r.pos_err_m), ("--speed", args.speed, r.speed_mps),
                               ("--tilt", args.tilt, r.tilt_rad), ("--yaw", args.yaw, r.yaw_rad),
                               ("--body-rate", args.body_rate, r.rate_radps),
                               ("--dist-amplitude", args.dist_amplitude, r.dist_amplitude)):
        if val != default:
            out.append(f"{flag} {val:g}")
    if args.phases != r.phases:
        out.append(f"--phases {args.phases}")
    for flag, val in (("--L1", args.L1), ("--L2", args.L2)):
        if val is not None:
            out.append(f"{flag} {val:g}")
    for flag, val in (("--pos-tol", args.pos_tol), ("--att-tol", args.att_tol)):
        if val != "0.01,0.001":
            out.append(f"{flag} {val}")
    return " ".join(out)


def _tols(flag: str, text: str) -> tuple[float, ...]:
    try:
        vals = tuple(float(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise InputError(flag, text, "not a comma-separated list of numbers") from None
    if not vals or len(vals) > 8 or any(not 0 < v <= 10 for v in vals):
        raise InputError(flag, text, "1 to 8 bands, each > 0 and ≤ 10")
    return vals


def _f(v, fmt=".3f") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "—"
    return format(v, fmt)


def _label(key: str) -> str:
    """``position@0.01m`` → ``pos 0.01 m``."""
    loop, band = key.split("@")
    unit = "rad" if band.endswith("rad") else "m"
    return f"{loop[:3]} {band[: -len(unit)]} {unit}"


def render(summary: dict) -> list:
    c = summary["config"]
    b = summary["bounds_s"]
    t = Table(title=f"sweep: {c['n']} initial conditions, model {c['model']}, seed {c['seed']}, "
                    f"{c['duration_s']:g} s",
              caption=f"bounds: (29) position {b['position_29']:.3f} s, (48) attitude "
                      f"{b['attitude_48']:.3f} s; ρ = Spearman rank correlation of the settling "
                      f"time with ‖e_p(0)‖, ‖v(0)‖")
    for col in ("band", "settled", "not", "p50 s", "p90 s", "p99 s", "max s", "bound",
                "> bnd", "ρ e_p0", "ρ v0"):
        t.add_column(col, justify="right" if col != "band" else "left", no_wrap=True)
    for key, d in summary["loops"].items():
        corr = d["correlation"]
        t.add_row(_label(key), str(d["settled"]), str(d["not_settled"]), _f(d.get("p50_s"), ".2f"),
                  _f(d.get("p90_s"), ".2f"), _f(d.get("p99_s"), ".2f"), _f(d.get("max_s"), ".2f"),
                  _f(d["bound_s"], ".2f"), str(d["exceed_bound"]),
                  _f(corr.get("spearman_ep0"), "+.2f"), _f(corr.get("spearman_ev0"), "+.2f"))
    w = Table(title="worst case per loop and band (re-run alone with the command)")
    w.add_column("band", no_wrap=True)
    w.add_column(r"t_s \[s]", justify="right")
    w.add_column("‖e_p0‖ m", justify="right")
    w.add_column("‖v0‖ m/s", justify="right")
    w.add_column("command")
    for key, d in summary["loops"].items():
        if "worst" in d:
            wc = d["worst"]
            w.add_row(_label(key), _f(wc["settling_time_s"]), _f(wc["ep0_m"]),
                      _f(wc["ev0_mps"]), wc["rerun_index"] or wc["rerun"])
    f = Table(title="error at the end of the run (vehicles that did not fail)")
    for col in ("loop", "p50", "p90", "p99", "diverged"):
        f.add_column(col, justify="right" if col != "loop" else "left")
    for loop in ("position", "attitude"):
        d = summary.get(f"{loop}_final_error")
        if d:
            f.add_row(f"{loop} [{d['unit']}]", _f(d.get("p50"), ".2g"), _f(d.get("p90"), ".2g"),
                      _f(d.get("p99"), ".2g"), f"{d['diverged']} (> {d['diverged_threshold']:g})")
    return [t, f, w]


def _write_outputs(out: Path, res, summary: dict, console: Console) -> None:
    out.mkdir(exist_ok=True)  # its parent was checked by output_dir
    (out / "summary.json").write_text(json.dumps(summary, indent=2, allow_nan=False) + "\n")
    np.savez_compressed(out / "settling.npz", pos_settle=res.pos_settle, att_settle=res.att_settle,
                        ep0=res.ep0, ev0=res.ev0, eatt0=res.eatt0, failed=res.failed,
                        pos_final=res.pos_final, att_final=res.att_final)
    try:
        from cfctl.plot import plot_histogram, plot_scatter

        b = summary["bounds_s"]
        samples, bounds = {}, {}
        for key in summary["loops"]:
            loop, band = key.split("@")
            tols = res.cfg.pos_tol if loop == "position" else res.cfg.att_tol
            i = [f"{x:g}" for x in tols].index(band.rstrip("mrad"))
            arr = res.pos_settle if loop == "position" else res.att_settle
            samples[key] = arr[i]
            bounds[key] = b["position_29"] if loop == "position" else b["attitude_48"]
        c = summary["config"]
        title = f"settling times, {c['n']} initial conditions, model {c['model']}"
        plot_histogram(samples, bounds, out / "settling_hist.png", title=title)
        inputs = {"‖e_p(0)‖ [m]": res.ep0, "‖v(0)‖ [m/s]": res.ev0}
        plot_scatter(samples, inputs, bounds, out / "settling_vs_initial.png", title=title)
    except InputError as exc:
        console.print(f"[yellow]no histogram:[/] {exc.reason}")


def run(args: argparse.Namespace) -> int:
    if args.out:
        output_dir(args.out, "--out")
    cfg, _ = build_config(args)
    engine = engine_options(args)
    err = Console(stderr=True)
    with progress_bar("sweep", cfg.n, err) as progress:
        res = run_sweep(cfg, chunk=args.chunk, progress=progress, engine=engine)
    print_worker_notes(res.worker_notes, err)
    summary = _json_safe(res.summary())
    if args.out:
        _write_outputs(Path(args.out), res, summary, err)
    where = f" ({res.engine} at {res.scheduler})" if res.scheduler else ""
    print_summary(summary, args.json, render, 132,
                  f"{cfg.n} vehicles × {cfg.duration_s:g} s in {res.wall_s:.1f} s wall on "
                  f"{res.workers} worker(s){where}, {res.backend} backend; "
                  f"{(summary['vehicle_steps_per_s_per_core'] or 0.0) / 1e6:.2f} M vehicle-steps/s "
                  f"per core; failed (non-finite or |φ|,|θ| ≥ π/2): {summary['failed']}")
    return 0


def _json_safe(obj):
    if isinstance(obj, dict):
        return {k: _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, np.generic):
        return _json_safe(obj.item())
    return obj

