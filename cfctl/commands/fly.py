"""``cfctl fly MISSION``: fly a YAML mission over any link, log it, show it live."""

from __future__ import annotations

import argparse
import re
import sys
from datetime import datetime, timezone
from pathlib import Path

from rich.console import Console

from cfcore import units
from cfcore.errors import InputError
from cfcore.link.telemetry import telemetry_blocks
from cfctl.commands.argtypes import CONTROLLER_HELP, MODE_HELP, add_motor_log_hz, real
from cfctl.flight import MAX_REST_S, FlightOptions, Mode
from cfctl.link import default_uri, parse_target
from cfctl.mission import Mission, load_mission
from cfctl.outputpath import output_dir, output_file
from cfctl.params import default_params_path
from cfctl.session import fly_plan, plan_flight


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("fly", help="fly a mission (default: in the SITL)",
                       description="Fly a YAML mission; one CSV row per control tick.")
    p.add_argument("mission", help="mission file, e.g. missions/paper_step.yaml")
    p.add_argument("--uri", action="append", default=None,
                   help="sitl://[?opts], udp://HOST:PORT, radio://0/80/2M/E7E7E7E7E7, usb://0 "
                        "(default $CFCTL_URI or sitl://); a swarm mission takes one per vehicle, "
                        "in its order (default: its vehicles' own, or the in-process virtual swarm)")
    p.add_argument("--mode", choices=[m.value for m in Mode], default="host",
                   help=MODE_HELP)
    p.add_argument("--controller", choices=["ftsmc", "pid"], default="ftsmc",
                   help=CONTROLLER_HELP + " (default ftsmc)")
    p.add_argument("--params", default=None,
                   help="controller parameter file (default firmware_params/paper.yaml)")
    p.add_argument("--log", default=None, help="CSV path (default logs/<mission>-<UTC time>.csv); "
                   "a swarm: a directory (default logs/<mission>-<UTC time>/)")
    p.add_argument("--rate", type=real(1.0, 500.0, "Hz"), default=None,
                   help="control rate in Hz (default: mission's)")
    add_motor_log_hz(p)
    p.add_argument("--link-timeout", type=real(0.05, 10.0, "s"), default=0.5,
                   help="seconds without telemetry before the flight is stopped (default 0.5)")
    p.add_argument("--rest", type=real(0.0, MAX_REST_S, "s"), default=FlightOptions.rest_s,
                   help=f"seconds logged at rest before arming, motors off (default "
                        f"{FlightOptions.rest_s:g}: the rest voltage `cfctl identify` fits the battery from)")
    p.add_argument("--no-live", action="store_true", help="no live view (for scripts)")
    p.add_argument("--skip-preflight", action="store_true",
                   help="fly without the go/no-go checks of `cfctl preflight`")
    return p


LOG_DIR = Path("logs")
_UNSAFE_NAME = re.compile(r"[^A-Za-z0-9_.-]+")


def safe_log_stem(name: str) -> str:
    """A mission name as a file name: letters, digits, ``_.-`` only, no leading dot, ≤ 64
    characters (``../../x`` → ``x``; the name is the user's, the directory is ours)."""
    stem = _UNSAFE_NAME.sub("_", name).strip("._-")[:64]
    return stem or "mission"


def _log_path(arg: str | None, mission: Mission) -> Path:
    if arg:
        return output_file(arg, "--log")
    return LOG_DIR / f"{_stamped(mission)}.csv"


def _stamped(mission: Mission) -> str:
    return f"{safe_log_stem(mission.name)}-{datetime.now(timezone.utc).strftime('%Y%m%d-%H%M%S')}"


def run(args: argparse.Namespace) -> int:
    from cfctl.controllers import load_controller_params

    mission = load_mission(args.mission)
    params_path = Path(args.params) if args.params else default_params_path()
    notes: list[str] = []
    err = Console(stderr=True)
    live = not args.no_live and err.is_terminal
    if mission.spec.vehicles is not None:
        return _fly_swarm(args, mission, params_path, err, live)
    uris = args.uri or []
    if len(uris) > 1:
        raise InputError("--uri", " ".join(uris), f"{mission.path} flies one vehicle: give --uri once "
                         "(a swarm mission lists its vehicles)")
    target = parse_target(uris[0] if uris else default_uri())
    params = load_controller_params(params_path, notes=notes)
    plan = plan_flight(mission, params, params_path, target=target, mode=Mode(args.mode),
                       controller=args.controller, log_path=_log_path(args.log, mission), rate_hz=args.rate,
                       link_timeout_s=args.link_timeout, preflight=not args.skip_preflight,
                       notes=tuple(notes), telemetry=telemetry_blocks(args.motor_log_hz), rest_s=args.rest)
    result = fly_plan(plan, console=err, live=live)
    _print_result(result, err)
    return result.exit_code


def _fly_swarm(args: argparse.Namespace, mission: Mission, params_path: Path, err: Console,
               live: bool) -> int:
    from cfctl.controllers import load_controller_params
    from cfctl.swarm import fly_swarm, plan_swarm

    notes: list[str] = []
    loaded: dict[Path, object] = {}

    def load(path: Path):
        if path not in loaded:
            loaded[path] = load_controller_params(path, notes=notes)
        return loaded[path]

    log_dir = output_dir(args.log, "--log") if args.log else LOG_DIR / _stamped(mission)
    plan = plan_swarm(mission, load, params_path, uris=args.uri or (), base=default_uri(),
                      mode=Mode(args.mode), controller=args.controller, log_dir=log_dir,
                      rate_hz=args.rate, link_timeout_s=args.link_timeout,
                      preflight=not args.skip_preflight, telemetry=telemetry_blocks(args.motor_log_hz),
                      rest_s=args.rest)
    for note in dict.fromkeys(notes):  # the parameter files' warnings, once each
        err.print(f"[yellow]warning:[/] {note}")
    result = fly_swarm(plan, console=err, live=live)
    _print_outcome(result, err)
    for name, r in result.results.items():
        err.print(f"  {name}: " + (f"{r.outcome.value} ({r.rows} rows, max tilt "
                                   f"{units.deg(r.max_tilt_rad):.1f}°) {r.log_path}" if r else "error"))
    closest = result.closest
    if closest.get("pair"):
        err.print(f"closest: {closest['pair']} at separation {closest['separation']:.2f} "
                  f"({closest['distance_m']:.2f} m) at t = {closest['t_s']:.2f} s; log: {result.log_dir}")
    sys.stdout.flush()
    return result.exit_code


def _print_outcome(result, console: Console) -> None:
    """The outcome line of a flight or a swarm (green when it exits 0), with its reason."""
    style = "green" if result.exit_code == 0 else "red"
    console.print(f"[{style}]{result.outcome.value}[/]" + (f": {result.reason}" if result.reason else ""))


def _print_result(result, console: Console) -> None:
    _print_outcome(result, console)
    console.print(f"log: {result.log_path} ({result.rows} rows), max tilt "
                  f"{units.deg(result.max_tilt_rad):.1f}°"
                  + (f", {result.overruns} late ticks skipped" if result.overruns else ""))
    sys.stdout.flush()
