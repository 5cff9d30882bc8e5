"""``cfctl identify LOG.csv… [--out vehicle.yaml] [--json]``: fit a vehicle to its flight logs."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from rich.console import Console

from cfcore.errors import InputError
from cfcore.powertrain import FW_RELEASES, PROPS
from cfcore.vehicle_file import write_vehicle_file
from cfctl.commands.argtypes import integer, real
from cfctl.identify import DEFAULT_FIT, FITTABLE, MOTOR_SIGNALS, IdentifyOptions, identify
from cfctl.identify_battery import open_sides


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("identify", help="fit a vehicle (motor efficiencies, mass, motor lag) to flight logs",
                       description="Fit what flight logs determine — per-motor thrust efficiency from "
                                   "the hover command asymmetry, the (effective) mass from the hover "
                                   "thrust, the motor time constant from the vertical response — with "
                                   "95 %% bootstrap intervals and a k-fold holdout over flights; "
                                   "--out writes a vehicle file for sitl://?vehicle=FILE. A parameter "
                                   "the logs cannot determine is exit 2 naming the missing column. "
                                   "See docs/identify.md.")
    p.add_argument("logs", metavar="LOG", nargs="+",
                   help="cfctl flight logs (CSV; `cfctl import` for real ones)")
    p.add_argument("--out", metavar="FILE", default=None, help="write the vehicle file (YAML)")
    p.add_argument("--json", action="store_true", help="print the fit as JSON")
    p.add_argument("--fit", default=None,
                   help=f"parameters to fit, comma list of {', '.join(FITTABLE)} (default: of "
                        f"{','.join(DEFAULT_FIT)} what the logs determine)")
    p.add_argument("--mass", type=real(0.005, 1.0, "kg"), default=None, metavar="KG",
                   help="mass [kg] at which the battery current of a log without motor commands is read "
                        "(from the thrust its path needed); written to the vehicle file")
    p.add_argument("--fw-release", choices=list(FW_RELEASES), default=None,
                   help="firmware release of the logs (default: the sidecar's, else detected from m*_pwm, "
                        "else 2025.02)")
    p.add_argument("--prop", choices=list(PROPS), default=None, help="propellers fitted (default: the "
                   "sidecar's, else legacy)")
    p.add_argument("--motor-signal", choices=list(MOTOR_SIGNALS), default=None,
                   help="what m*_cmd (motor.mX) holds: pwm, the PWM after battery compensation (firmware "
                        "2022.12 and later, the default), or command, the mixer's command (up to 2022.09); "
                        "m*_pwm columns, where logged, are the PWM either way")
    p.add_argument("--baseline", metavar="LOG", nargs="+", default=(),
                   help="normal-condition logs of the same airframe: efficiencies also relative to theirs")
    p.add_argument("--folds", type=integer(2, 50), default=5, help="holdout folds over flights (default 5)")
    p.add_argument("--name", default=None, help="vehicle name in the file (default: the --out file's stem)")
    p.add_argument("--seed", type=integer(0, 2**31 - 1), default=0, help="bootstrap seed (default 0)")
    return p


def run(args: argparse.Namespace) -> int:
    fit = None if args.fit is None else tuple(x.strip() for x in args.fit.split(",") if x.strip())
    if fit is not None and not fit:
        raise InputError("--fit", args.fit, f"name at least one of {', '.join(FITTABLE)}")
    for log in args.logs:
        if not Path(log).is_file():
            raise InputError(log, "", "no such flight log")
    out = Path(args.out) if args.out else None
    if out is not None and not out.parent.is_dir():
        raise InputError("--out", str(out), "its folder does not exist")
    result = identify(args.logs, IdentifyOptions(fit=fit, fw_release=args.fw_release, prop=args.prop,
                                                 motor_signal=args.motor_signal, folds=args.folds,
                                                 seed=args.seed, mass_kg=args.mass,
                                                 baseline=tuple(args.baseline)))
    if out is not None:
        write_vehicle_file(out, result.vehicle_file(args.name or out.stem))
    if args.json:
        print(json.dumps(result.as_json(), indent=1))
        return 0
    con = Console(highlight=False)
    for name, p in result.parameters.items():
        ci = p.get("ci95")
        val = p.get("value")
        if val is None:
            con.print(f"{name}: {p.get('source')}")
        elif ci:
            cut = open_sides(name, ci)
            con.print(f"{name}: {val}  (95 % CI {ci}{', open: these logs do not bound it' if cut else ''})")
        else:
            con.print(f"{name}: {val}")
    for f in result.flights:
        if "motor_efficiency" in f:
            con.print(f"{f['flight']}: {f['hover_s']} s hover, mean cmd {f['mean_cmd']}, "
                      f"efficiency {f['motor_efficiency']}"
                      + (f", vs baseline {f['motor_efficiency_vs_baseline']}"
                         if "motor_efficiency_vs_baseline" in f else ""))
    h = result.holdout
    if h.get("folds"):
        con.print(f"holdout ({h['folds']}-fold over flights): hover command error "
                  f"{h['cmd_error_pct_rms']:.2f} % "
                  f"RMS, asymmetry error {h['asymmetry_error_pct_rms']:.2f} % (equal motors: "
                  f"{h['baseline_asymmetry_error_pct_rms']:.2f} %)")
    b = h.get("battery")
    if isinstance(b, dict) and b.get("folds"):
        con.print(f"holdout ({b['folds']}-fold over flights): battery voltage RMSE median "
                  f"{b['vbat_rmse_v_median'] * 1000:.0f} mV (the simulator's default battery: "
                  f"{b['baseline_vbat_rmse_v_median'] * 1000:.0f} mV)")
    if out is not None:
        con.print(f"wrote {out}")
    return 0
