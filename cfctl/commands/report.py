"""``cfctl report LOG.csv [--json | --csv] [--compare OTHER.csv]``: step metrics of a flight log."""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys

from rich.console import Console
from rich.markup import escape
from rich.table import Table

from cfcore import units
from cfcore.errors import InputError
from cfctl.commands.argtypes import real
from cfctl.report import LogReport, StepMetrics, analyse_path, pair_steps


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("report", help="step metrics of a flight log (rise, overshoot, settling, RMSE)",
                       description="Per reference step of the mission: 10-90 % rise time, overshoot, "
                                   "settling time, RMSE and final error, per axis.")
    p.add_argument("log", help="flight log CSV (any backend), or a swarm's log directory")
    p.add_argument("--compare", metavar="OTHER.csv", default=None,
                   help="second log (e.g. SITL vs real) shown side by side")
    fmt = p.add_mutually_exclusive_group()
    fmt.add_argument("--json", action="store_true", help="print one JSON object to stdout")
    fmt.add_argument("--csv", action="store_true",
                     help="print both tables as one CSV to stdout (SI units; step 'all' = whole mission)")
    band = p.add_mutually_exclusive_group()
    band.add_argument("--band-pct", type=real(0.0, 100.0, "%", lo_open=True), default=2.0,
                      help="settling band in %% of the step size (default 2)")
    band.add_argument("--band-m", type=real(0.0, 10.0, "m", lo_open=True), default=None,
                      help="absolute settling band in metres (e.g. 0.05), instead of --band-pct")
    p.add_argument("--min-step", type=real(0.0, 10.0, "m", lo_open=True), default=0.01,
                   help="smallest reference jump treated as a step [m] (default 0.01)")
    return p


def _analyse(path: str, args: argparse.Namespace) -> LogReport:
    if args.band_m is not None and not args.band_m > 0:
        raise InputError("--band-m", str(args.band_m), "must be > 0")
    if not args.band_pct > 0:
        raise InputError("--band-pct", str(args.band_pct), "must be > 0")
    return analyse_path(path, band_m=args.band_m, band_pct=args.band_pct, min_step_m=args.min_step)


def _f(v: float, scale: float = 1.0, fmt: str = ".3f") -> str:
    return "—" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v * scale, fmt)


METRICS = (
    ("rise s", "rise_time_s", 1.0, ".3f"),
    ("OS %", "overshoot_pct", 1.0, ".1f"),
    ("settle s", "settling_time_s", 1.0, ".3f"),
    ("RMSE cm", "rmse_m", 100.0, ".2f"),
    ("final cm", "final_error_m", 100.0, ".2f"),
)


def _step_label(s: StepMetrics) -> str:
    return f"{s.axis}{s.index} {s.start_m:+.2f}→{s.target_m:+.2f} m @{s.t_step_s:.1f}s"


def render(rep: LogReport, other: LogReport | None = None) -> Table:
    """The metrics as a rich table (two columns per metric with ``other``)."""
    title = f"{rep.path} ({rep.backend}, {rep.mission_rows} mission rows)"
    if other is not None:
        title += f"  vs  {other.path} ({other.backend})"
    table = Table(title=title, caption=f"settling band: {rep.band}; rise 10–90 %; OS = overshoot",
                  show_lines=False)
    table.add_column("step", no_wrap=True)
    for name, *_ in METRICS:
        if other is None:
            table.add_column(name, justify="right")
        else:
            table.add_column(f"{name} A", justify="right")
            table.add_column("B", justify="right")
    if other is None:
        for s in rep.steps:
            table.add_row(_step_label(s), *(_f(getattr(s, k), sc, fm) for _, k, sc, fm in METRICS))
    else:
        for a, b in pair_steps(rep, other):
            ref = a or b
            cells = []
            for _, k, sc, fm in METRICS:
                cells.append(_f(getattr(a, k), sc, fm) if a else "—")
                cells.append(_f(getattr(b, k), sc, fm) if b else "—")
            table.add_row(_step_label(ref), *cells)
    return table


def render_axes(rep: LogReport, other: LogReport | None = None) -> Table:
    table = Table(title="whole mission tracking error")
    table.add_column("axis")
    table.add_column(r"RMSE \[cm]" + (" A" if other else ""), justify="right")
    table.add_column(r"max |e| \[cm]" + (" A" if other else ""), justify="right")
    if other:
        table.add_column(r"RMSE \[cm] B", justify="right")
        table.add_column(r"max |e| \[cm] B", justify="right")
    for ax in rep.axis_rmse_m:
        row = [ax, _f(rep.axis_rmse_m[ax], 100, ".2f"), _f(rep.axis_max_error_m[ax], 100, ".2f")]
        if other:
            row += [_f(other.axis_rmse_m.get(ax, math.nan), 100, ".2f"),
                    _f(other.axis_max_error_m.get(ax, math.nan), 100, ".2f")]
        table.add_row(*row)
    return table


def render_estimate_error(rep: LogReport, label: str = "") -> Table:
    """Estimate − truth per quantity (cm, cm/s, degrees); ``label`` (A, B) names the log."""
    table = Table(title=f"estimate error{' ' + label if label else ''} "
                        "(estimate − ground truth, mission rows)")
    for name in ("quantity", "RMS", "max |e|", "drift at end", "unit"):
        table.add_column(name, justify="left" if name in ("quantity", "unit") else "right")
    for e in rep.estimate_error:
        scale, unit = (units.deg(1.0), "°") if e.column.endswith("_rad") else (
            (100.0, "cm/s") if e.column.endswith("_mps") else (100.0, "cm"))
        table.add_row(e.column.rsplit("_", 1)[0], _f(e.rms, scale, ".2f"), _f(e.max_abs, scale, ".2f"),
                      _f(e.drift, scale, "+.2f"), unit)
    return table


CSV_COLUMNS = ("log", "axis", "step", "t_step_s", "start_m", "target_m", "rise_time_s", "overshoot_pct",
               "settling_time_s", "rmse_m", "final_error_m", "max_abs_error_m")
"""``--csv``: one row per step, then one per axis for the whole mission (step ``all``); empty = n/a."""


def write_csv(out, reports: list[tuple[str, LogReport]]) -> None:
    """Both tables of each report (label A, B) as one CSV, values in SI units and exact."""
    w = csv.writer(out, lineterminator="\n")
    w.writerow(CSV_COLUMNS)

    def cell(v: float) -> object:
        return "" if v is None or (isinstance(v, float) and math.isnan(v)) else v

    for label, rep in reports:
        for s in rep.steps:
            w.writerow([label, s.axis, s.index, s.t_step_s, s.start_m, s.target_m, cell(s.rise_time_s),
                        cell(s.overshoot_pct), cell(s.settling_time_s), cell(s.rmse_m),
                        cell(s.final_error_m), ""])
        for ax in rep.axis_rmse_m:
            w.writerow([label, ax, "all", "", "", "", "", "", "", cell(rep.axis_rmse_m[ax]), "",
                        cell(rep.axis_max_error_m[ax])])


def table_console() -> Console:
    """A terminal's width on a terminal; piped to a file or a pager, as wide as the tables need."""
    con = Console()
    return con if con.is_terminal else Console(width=1000)


def render_swarm(rep) -> Table:
    """A swarm directory: one row per vehicle, the worst marked, then the closest approach."""
    meta = rep.meta
    table = Table(title=f"{rep.path}: {meta.get('swarm', '')} — {meta.get('outcome', '')}",
                  caption=_closest_caption(meta))
    for name in ("vehicle", "outcome", "steps", r"max final \[cm]", r"RMSE \[cm]", r"max |e| \[cm]"):
        table.add_column(name, justify="left" if name in ("vehicle", "outcome") else "right")
    worst = rep.worst.name
    for v in rep.vehicles:
        emax = max(v.report.axis_max_error_m.values(), default=math.nan)
        outcome = v.outcome + (f" ({v.kind})" if v.kind and v.kind != v.outcome else "")
        table.add_row(v.name + (" ← worst" if v.name == worst else ""), outcome, str(len(v.report.steps)),
                      _f(v.max_final_error_m, 100, ".2f"), _f(v.rmse_m, 100, ".2f"), _f(emax, 100, ".2f"))
    return table


def _closest_caption(meta: dict) -> str:
    parts = []
    for key, what in (("closest", "estimates"), ("closest_true", "true positions")):
        c = meta.get(key)
        if isinstance(c, dict) and c.get("pair"):
            parts.append(f"closest ({what}): {c['pair']} separation {c['separation']:.2f} "
                         f"({c['distance_m']:.2f} m) at {c['t_s']:.2f} s")
    for e in meta.get("events") or []:
        parts.append(f"{e.get('rule')} at {float(e.get('t_s', math.nan)):.2f} s"
                     + (f": {e['pair']}" if e.get("pair") else f": {e.get('vehicle', e.get('signal', ''))}"))
    return "; ".join(parts) + "; separation 1 = ellipsoids touching"


def _run_swarm(args: argparse.Namespace) -> int:
    from cfctl.swarm.report import analyse_swarm

    if args.compare or args.csv:
        raise InputError("--compare" if args.compare else "--csv", args.log,
                         "not for a swarm directory (report each vehicle's CSV)")
    rep = analyse_swarm(args.log, band_m=args.band_m, band_pct=args.band_pct, min_step_m=args.min_step)
    if args.json:
        print(json.dumps(rep.as_dict(), allow_nan=False, default=lambda v: None))
        return 0
    table_console().print(render_swarm(rep))
    return 0


def run(args: argparse.Namespace) -> int:
    from cfctl.swarm.report import is_swarm_dir

    if is_swarm_dir(args.log):
        return _run_swarm(args)
    rep = _analyse(args.log, args)
    other = _analyse(args.compare, args) if args.compare else None
    if args.json:
        out = rep.as_dict()
        if other is not None:
            out = {"log": out, "compare": other.as_dict()}
        print(json.dumps(out, allow_nan=False))
        return 0
    if args.csv:
        write_csv(sys.stdout, [("A", rep)] + ([("B", other)] if other is not None else []))
        return 0
    console = table_console()
    if not rep.steps and (other is None or not other.steps):
        console.print("[yellow]no reference steps found[/] in the mission rows "
                      f"(jumps ≥ {args.min_step} m of x_ref_m/y_ref_m/z_ref_m)")
    else:
        console.print(render(rep, other))
    console.print(render_axes(rep, other))
    for label, r in (("A", rep), ("B", other)):
        if r is not None and r.estimate_error:
            console.print(render_estimate_error(r, f"{label}: {escape(str(r.path))}" if other is not None else ""))
    return 0
