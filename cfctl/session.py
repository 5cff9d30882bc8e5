"""A flight as a plan: every input checked once into a frozen `FlightPlan`, then flown.

`plan_flight` is where a flight's inputs meet: the mission, the controller's parameters, the
link target (a URI is parsed once, at the edge, by its registered backend), the mode and the
controller, and every rule across them — an ``ideal`` mission is the paper's setting only, a
mission's simulation settings go into a simulated target (the URI's own options win) and are
noted as ignored on a real one, an initial velocity needs the ideal model. `fly_plan` flies a
plan with the one runner (`cfctl.flight.FlightRunner`) and nothing else to decide. ``cfctl fly``
builds its plan from the command line, a campaign from each draw (`cfctl.campaign`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from rich.console import Console

from cfcore.errors import AbortKind, InputError, SafetyAbort
from cfcore.link.registry import LinkTarget, parse_target
from cfcore.link.telemetry import TELEMETRY_BLOCKS, LogBlock, block_periods
from cfctl.controllers import HOST_CONTROLLERS, make_host_controller, params_summary
from cfctl.flight import MAX_REST_S, FlightOptions, FlightResult, FlightRunner, Mode, valid_rest_s
from cfctl.mission import Mission
from cfctl.params import LoadedParams


@dataclass(frozen=True)
class FlightPlan:
    """One flight, checked: what flies, on what, how, and where its log goes."""

    mission: Mission
    params: LoadedParams
    params_path: Path
    target: LinkTarget
    mode: Mode
    controller: str
    log_path: Path
    rate_hz: float | None = None
    """Control rate [Hz]; None = the mission's."""
    link_timeout_s: float = 0.5
    preflight: bool = True
    """Run `cfctl preflight`'s go/no-go first."""
    log_file: bool = True
    """False: the log is kept in memory (`FlightResult.log`) instead of written to ``log_path``."""
    meta: Mapping[str, object] = field(default_factory=dict)
    """Added to the sidecar."""
    notes: tuple[str, ...] = ()
    """Warnings gathered while checking, printed once the flight is about to start."""
    telemetry: tuple[LogBlock, ...] = TELEMETRY_BLOCKS
    """The log blocks the flight requests (`cfcore.link.telemetry.telemetry_blocks`)."""
    rest_s: float = FlightOptions.rest_s
    """Logged at rest before arming [s] (`FlightOptions.rest_s`)."""

    @property
    def rate(self) -> float:
        return self.rate_hz or self.mission.spec.control_rate_hz


def plan_flight(mission: Mission, params: LoadedParams, params_path: Path, *,
                target: LinkTarget | str, mode: Mode = Mode.HOST, controller: str = "ftsmc",
                log_path: Path, rate_hz: float | None = None, link_timeout_s: float = 0.5,
                preflight: bool = True, log_file: bool = True, meta: Mapping[str, object] | None = None,
                notes: tuple[str, ...] = (),
                telemetry: tuple[LogBlock, ...] = TELEMETRY_BLOCKS,
                rest_s: float = FlightOptions.rest_s) -> FlightPlan:
    """Check every input and every rule across them (module docstring); an `InputError` names
    the file or option at fault. Nothing is opened or printed."""
    sim = mission.spec.simulation
    if sim.model == "ideal":
        raise InputError(mission.path, "simulation.model",
                         "'ideal' missions run in the paper's ideal setting only: use "
                         "`cfctl reproduce` (fig3…fig8)")
    if controller not in HOST_CONTROLLERS:
        raise InputError("--controller", controller, f"unknown controller; choose one of {HOST_CONTROLLERS}")
    if not isinstance(target, LinkTarget):
        target = parse_target(target)
    notes = tuple(notes)
    if not valid_rest_s(rest_s):
        raise InputError("--rest", f"{rest_s}", f"the rest before arming must be 0–{MAX_REST_S:g} s")
    if Mode(mode) is Mode.ONBOARD and controller == "ftsmc":
        from cfcore.app.generator import validate

        validate(params.gains, str(params_path))  # the firmware's float32 must hold every gain
    if target.simulated:
        target = with_mission_settings(target, mission)
    elif sim.disturbance != "none" or sim.initial_state:
        notes += ("the mission's simulation settings are ignored on real hardware",)
    return FlightPlan(mission, params, Path(params_path), target, Mode(mode), controller, Path(log_path),
                      rate_hz, link_timeout_s, preflight, log_file, dict(meta or {}), notes, tuple(telemetry),
                      float(rest_s))


def with_mission_settings(target, mission: Mission):
    """The simulated ``target`` with the mission's ``simulation:`` settings where it gives none;
    a setting the vehicle refuses is an `InputError` naming the mission file and its field
    (``simulation.disturbance``, ``simulation.initial_state.x``)."""
    options = simulation_options(mission)
    try:
        return target.with_defaults(options, mission.path)
    except InputError as exc:
        if exc.source != str(mission.path) or exc.field not in options:
            raise
        field = f"initial_state.{exc.field[0]}" if exc.field in ("x0", "y0", "z0") else exc.field
        raise InputError(exc.source, f"simulation.{field}", exc.reason) from None


def simulation_options(mission: Mission) -> dict[str, object]:
    """The mission's ``simulation:`` settings as options of a simulated vehicle."""
    sim = mission.spec.simulation
    opts: dict[str, object] = {}
    if sim.disturbance != "none":
        opts["disturbance"] = sim.disturbance
    init = sim.initial_state
    if init is not None:
        if (init.vx, init.vy, init.vz) != (0.0, 0.0, 0.0):
            raise InputError(mission.path, "simulation.initial_state",
                             "an initial velocity needs the ideal model (cfctl reproduce)")
        opts.update(x0=float(init.x), y0=float(init.y), z0=float(init.z))
    return opts


def with_target(plan: FlightPlan, target: LinkTarget) -> FlightPlan:
    """``plan`` on another vehicle (a campaign's draw), the mission's settings folded in again."""
    return plan_flight(plan.mission, plan.params, plan.params_path, target=target, mode=plan.mode,
                       controller=plan.controller, log_path=plan.log_path, rate_hz=plan.rate_hz,
                       link_timeout_s=plan.link_timeout_s, preflight=plan.preflight,
                       log_file=plan.log_file, meta=plan.meta, notes=plan.notes, telemetry=plan.telemetry,
                       rest_s=plan.rest_s)


def fly_plan(plan: FlightPlan, *, console: Console | None = None, live: bool = False) -> FlightResult:
    """Fly ``plan``: connect, preflight, the runner, close. Returns the runner's `FlightResult`."""
    err = console or Console(stderr=True)
    for note in plan.notes:
        err.print(f"[yellow]warning:[/] {note}")
    link = open_flight_link(plan)
    try:
        check_before_flight(link, plan, err)
        runner = make_runner(plan, link)
        if live:
            from cfctl.live import LiveView

            with LiveView(lambda: runner.snapshot, title=f"{plan.mission.name} — {link.uri}", console=err):
                return runner.run()
        return runner.run()
    finally:
        link.close()


def _onboard_app(plan: FlightPlan) -> bool:
    return plan.mode is Mode.ONBOARD and plan.controller == "ftsmc"


def open_flight_link(plan: FlightPlan):
    """Connect to the plan's vehicle (a simulated one gets the onboard app's gains)."""
    return plan.target.open(link_loss_timeout_s=plan.link_timeout_s, blocks=plan.telemetry,
                            onboard_gains=plan.params.gains if _onboard_app(plan) else None)


def check_before_flight(link, plan: FlightPlan, console: Console) -> None:
    """The plan's preflight (unless skipped) and, onboard on a real vehicle, its stored gains."""
    if plan.preflight:
        _preflight(link, plan, console)
    if _onboard_app(plan) and not plan.target.simulated:
        check_firmware_gains(link, plan.params, plan.params_path)


def make_runner(plan: FlightPlan, link, *, sleep_until=None, start_gate=None) -> FlightRunner:
    """The runner that flies ``plan`` over the open ``link`` (``sleep_until``: a shared clock;
    ``start_gate``: waited on before the take-off)."""
    host = make_host_controller(plan.controller, plan.params) if plan.mode is Mode.HOST else None
    options = FlightOptions(mode=plan.mode, controller=plan.controller, rate_hz=plan.rate_hz,
                            link_loss_timeout_s=plan.link_timeout_s, rest_s=plan.rest_s)
    meta = {"params": {"path": str(plan.params_path), "values": params_summary(plan.params)},
            "preflight": plan.preflight, "telemetry_ms": block_periods(plan.telemetry), "rest_s": plan.rest_s,
            **plan.meta}
    return FlightRunner(link, plan.mission, plan.log_path, options, host, meta=meta,
                        log_file=plan.log_file, sleep_until=sleep_until, start_gate=start_gate)


def _preflight(link, plan: FlightPlan, console: Console) -> None:
    """`cfctl preflight`'s checks on the flight's own link; a no-go refuses the flight."""
    from cfctl.preflight import PreflightOptions, go, print_checks, probe_for, run_checks

    checks = run_checks(probe_for(link), PreflightOptions(mode=plan.mode.value, controller=plan.controller,
                                                          rate_hz=plan.rate, blocks=plan.telemetry))
    if not go(checks):
        print_checks(checks, console)
        raise SafetyAbort("preflight: no-go (see above; --skip-preflight to fly anyway)", AbortKind.PREFLIGHT)


def check_firmware_gains(link, params: LoadedParams, params_path: Path) -> None:
    """Onboard mode flies the gains stored in the firmware (group ``ctrlFtsmc``), not the file's:
    before take-off every one must read back as the validated file has it."""
    from cfcore.app.names import firmware_param_names
    from cfctl.paramsync import diff

    for row in diff(link, firmware_param_names(params.gains)):
        if row.error:
            raise InputError("--mode", "onboard", f"the firmware cannot give {row.name} ({row.error}); "
                             "flash the app `cfctl export-c` builds")
        if not row.equal:
            raise InputError(str(params_path), row.name, f"the firmware holds {row.firmware_value:g}, "
                             f"the file {row.file_value:g}; `cfctl params push {params_path}` first")


__all__ = ["FlightPlan", "check_before_flight", "check_firmware_gains", "fly_plan", "make_runner",
           "open_flight_link", "plan_flight", "simulation_options", "with_mission_settings", "with_target"]
