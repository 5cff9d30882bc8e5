"""``cfctl reproduce [fig3|fig4|fig5|fig6|fig7|fig8|fig11|all] [--out DIR] [--json]``.

Runs the paper's ideal-setting simulations (Sec. 5.1, Figs 7–8) and its step experiment (Fig. 11:
`cfctl fly missions/paper_step.yaml` on the ``flowdeck`` and ``ideal`` SITL profiles), writes the
PNG figures to DIR (needs matplotlib; without it the summary is printed and the figures are
skipped) and prints a summary: settling times per axis (1 cm / 0.01 rad and 1 mm / 0.001 rad), observer errors,
peak inputs and u1 chattering.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

from cfcore.errors import InputError
from cfctl.commands.argtypes import real
from cfctl.outputpath import output_dir

CHOICES = ("fig3", "fig4", "fig5", "fig6", "fig7", "fig8", "fig11", "all")


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser("reproduce", help="the paper's figures and a summary table",
                              description=__doc__.splitlines()[0])
    p.add_argument("figure", nargs="?", default="all", choices=CHOICES,
                   help="one of the paper's figures, or all of them (default all)")
    p.add_argument("--out", default="figures", metavar="DIR", help="output folder (default ./figures)")
    p.add_argument("--mass", type=real(0.0, 1.0, "kg", lo_open=True), default=0.027,
                   help="vehicle/controller mass [kg] (0.027)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    return p


def _f(x: float, unit: str = "") -> str:
    if isinstance(x, float) and math.isinf(x):
        return "never"
    return f"{x:.3g}{unit}"


def _design_runs(s: dict, fig: str) -> list[dict]:
    """The summaries of ``fig`` (fig7, fig8): its own-bound design, then the equal-gains ones."""
    runs = [s[fig]] if fig in s else []
    return runs + list(s.get(f"{fig}_equal_gains", {}).values())


def _gains_line(r: dict) -> str:
    g = r["gains"]
    return "; ".join(f"{law} α1 {g[law]['alpha1']:.3g} α2 {g[law]['alpha2']:.3g} β2 {g[law]['beta2']:.3g} "
                     f"(bound {g[law]['bound_29_s']:.3g} s)" for law in ("ftsmc", "switching"))


def _render(s: dict) -> None:
    from rich.console import Console
    from rich.table import Table

    con = Console()
    if not con.is_terminal:
        con = Console(width=160)
    if "sec51" in s:
        r = s["sec51"]
        t = Table(title=f"Sec. 5.1 (Figs 3-6): bounds (29) {r['bound_29_s']:.4g} s, "
                        f"(48) {r['bound_48_s']:.4g} s")
        for c in ("axis", "settle 1 cm|0.01 rad", "settle 1 mm|0.001 rad", "max |e| after 5 s",
                  "max observer error after 5 s"):
            t.add_column(c, justify="right")
        for ax, d in r["axes"].items():
            unit = "m" if ax in "xyz" else "rad"
            obs = d.get("obs_err_after_mps2", d.get("obs_err_after_radps2"))
            err = d.get("max_abs_err_after_m", d.get("max_abs_err_after_rad"))
            t.add_row(ax, _f(d["settle_0.01_s"], " s"), _f(d["settle_0.001_s"], " s"), _f(err, f" {unit}"),
                      _f(obs))
        con.print(t)
        peaks = ", ".join(f"{v:.3g}" for v in r["peak_torque_nm"])
        con.print(f"peak u1 {r['peak_u1_n']:.4g} N, peak |M| {peaks} N·m, "
                  f"u1 total variation after 5 s {r['u1_tv_per_s_after']:.3g} N/s")
    for r in _design_runs(s, "fig7"):
        con.print(f"[bold]Fig. 7[/]: {r['design_text']}\n  {_gains_line(r)}")
        t = Table()
        for c in ("law", "v_x(0) \\[m/s]", "settle 1 cm", "settle 1 mm", "overshoot \\[m]"):
            t.add_column(c, justify="right")
        for c in r["cases"]:
            t.add_row(c["law"], f"{c['vx0_mps']:g}", _f(c["settle_0.01_s"], " s"),
                      _f(c["settle_0.001_s"], " s"), _f(c["peak_overshoot_m"]))
        con.print(t)
    runs8 = [(r, "surface (25) as printed") for r in _design_runs(s, "fig8")]
    if "fig8_smoothed_surface" in s:
        runs8.insert(1, (s["fig8_smoothed_surface"], "sat(e/1 mm) in (25)"))
    for r, surface in runs8:
        con.print(f"[bold]Fig. 8[/] ({surface}, u1 after {r['t_from_s']:g} s): {r['design_text']}\n"
                  f"  {_gains_line(r)}")
        t = Table()
        for c in ("law", "settle 1 cm", "settle 1 mm", "TV of u1 \\[N/s]", "peak u1 \\[N]"):
            t.add_column(c, justify="right")
        for law in ("ftsmc", "switching"):
            d = r[law]
            t.add_row(law, _f(d["settle_0.01_s"], " s"), _f(d["settle_0.001_s"], " s"),
                      _f(d["u1_tv_per_s_after"]), _f(d["u1_peak_n"]))
        con.print(t)
        con.print(f"chattering ratio (switching / FTSMC): {r['chattering_ratio_switching_over_ftsmc']:.3g}")
    if "fig11" in s:
        from cfctl.commands.fig11_table import render_fig11

        render_fig11(con, s["fig11"])
    if s.get("figures"):
        con.print("figures: " + ", ".join(s["figures"]))
    if s.get("figures_skipped"):
        con.print("[yellow]matplotlib not installed: figures skipped[/]")


def _jsonable(x):
    if isinstance(x, float) and (math.isinf(x) or math.isnan(x)):
        return None
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    return x


def run(args: argparse.Namespace) -> int:
    from cfctl.reproduce import reproduce

    if not (args.mass > 0 and math.isfinite(args.mass)):
        raise InputError("--mass", str(args.mass), "must be a positive mass in kg")
    out = output_dir(args.out, "--out") if args.out else None
    s = reproduce(args.figure, out, mass_kg=args.mass)
    if args.json:
        print(json.dumps(_jsonable(s)))
    else:
        _render(s)
        sys.stdout.flush()
    return 0
