"""``cfctl preflight URI``: the go/no-go checks before a flight, one line each."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from rich.console import Console

from cfcore.errors import InputError
from cfcore.link.telemetry import telemetry_blocks
from cfctl.commands.argtypes import CONTROLLER_HELP, MODE_HELP, add_motor_log_hz
from cfctl.preflight import PreflightOptions, print_checks


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("preflight", help="go/no-go checks before a flight",
                       description="Firmware and thrust map, decks, battery, estimator, link "
                                   "latency and loss, log budget, onboard app, supervisor. "
                                   "Exit 0 when every check passes, 1 otherwise.")
    p.add_argument("uri", nargs="?", default=None,
                   help="sitl://, udp://HOST:PORT, radio://0/80/2M/E7E7E7E7E7, usb://0 "
                        "(default $CFCTL_URI or sitl://)")
    p.add_argument("--mode", choices=["host", "onboard"], default="host",
                   help=MODE_HELP + " (default host): the flight the checks are for")
    p.add_argument("--controller", choices=["ftsmc", "pid"], default="ftsmc",
                   help=CONTROLLER_HELP + " (default ftsmc)")
    p.add_argument("--rate", type=float, default=100.0, help="control rate of the flight [Hz]")
    p.add_argument("--min-vbat", type=float, default=3.8, help="lowest resting battery voltage [V]")
    add_motor_log_hz(p)
    p.add_argument("--params", default=None,
                   help="controller parameter file whose gains a simulated vehicle's onboard app "
                        "flies in --mode onboard, as `cfctl fly` installs it (default "
                        "firmware_params/paper.yaml; a real Crazyflie flies the app it was built with)")
    return p


def options_from(args) -> PreflightOptions:
    if not 1.0 <= args.rate <= 500.0:
        raise InputError("--rate", str(args.rate), "must be between 1 and 500 Hz")
    if not 3.0 <= args.min_vbat <= 4.2:
        raise InputError("--min-vbat", str(args.min_vbat), "must be between 3.0 and 4.2 V")
    return PreflightOptions(mode=args.mode, controller=args.controller, rate_hz=args.rate,
                            min_vbat_v=args.min_vbat, blocks=telemetry_blocks(args.motor_log_hz))


def run(args) -> int:
    from cfctl.link import default_uri, parse_target
    from cfctl.preflight import go, probe_for, run_checks

    opts = options_from(args)
    target = parse_target(args.uri or default_uri())
    link = target.open(onboard_gains=_onboard_gains(args, target), blocks=opts.blocks)
    try:
        checks = run_checks(probe_for(link), opts)
    finally:
        link.close()
    print_checks(checks, Console())
    sys.stdout.flush()
    return 0 if go(checks) else 1


def _onboard_gains(args, target):
    """The gains `cfctl fly --mode onboard` would install in a simulated vehicle's app
    (`cfctl.session.fly_plan`), so that preflight checks the vehicle the flight would fly; None
    for host mode, the PID, or a real link (its firmware has the app it was built with)."""
    if args.mode != "onboard" or args.controller != "ftsmc" or not target.simulated:
        return None
    from cfctl.controllers import load_controller_params
    from cfctl.params import default_params_path

    path = Path(args.params) if args.params else default_params_path()
    return load_controller_params(path, notes=[]).gains
