"""A swarm mission as a plan: one checked `FlightPlan` per vehicle, and where the swarm's log goes.

Each vehicle is reached through, in this order: the command line's ``--uri`` (given once per
vehicle, in the mission's order), its own ``uri:``, or its slot on the in-process virtual swarm
(``slot:``, default its place in the list) — a ``sitl://`` vehicle standing at its ``start``,
facing its formation's heading, seeded by its ``seed:`` or its slot, with the command line's
``sitl://`` options (or ``$CFCTL_URI``'s) on top. A swarm flies either wholly in process (one
clock, lock-step) or wholly over links (each in real time); a mix is refused.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from cfcore.errors import InputError
from cfcore.link.registry import LinkTarget, parse_target
from cfcore.link.telemetry import TELEMETRY_BLOCKS, LogBlock
from cfctl.flight import FlightOptions, Mode
from cfctl.mission import Mission, SeparationRule, placed, start_heading, start_position
from cfctl.session import FlightPlan, plan_flight

VIRTUAL_SLOTS = 16
"""Vehicles the in-process world holds: the range over which its cost is measured to grow
linearly (bench/bench_swarm.py). More vehicles: serve them (`cfctl sitl serve --count N`)."""


@dataclass(frozen=True)
class SwarmMember:
    name: str
    plan: FlightPlan
    start: tuple[float, float, float]
    """Where it stands before take-off [m]: its estimate's origin is placed there."""
    yaw_rad: float


@dataclass(frozen=True)
class SwarmPlan:
    """A swarm flight, checked: every vehicle's plan, the separation rule, the log directory."""

    mission: Mission
    members: tuple[SwarmMember, ...]
    rule: SeparationRule
    log_dir: Path
    lockstep: bool
    """All vehicles in process on one clock (else each over its own link, in real time)."""
    preflight: bool = True

    @property
    def rate(self) -> float:
        return self.members[0].plan.rate


def plan_swarm(mission: Mission, load_params, default_params: Path, *, uris: Sequence[str] = (),
               base: LinkTarget | str = "sitl://", mode: Mode = Mode.HOST, controller: str = "ftsmc",
               log_dir: Path, rate_hz: float | None = None, link_timeout_s: float = 0.5,
               preflight: bool = True, notes: tuple[str, ...] = (),
               telemetry: tuple[LogBlock, ...] = TELEMETRY_BLOCKS,
               rest_s: float = FlightOptions.rest_s) -> SwarmPlan:
    """Check a swarm mission into a `SwarmPlan`; an `InputError` names the mission field or the
    option at fault. ``load_params(path)`` reads a controller parameter file (cached per path);
    ``base`` is the virtual swarm's vehicle (a target, or a ``sitl://`` URI parsed once)."""
    vehicles = mission.spec.vehicles
    if not vehicles:
        raise InputError(mission.path, "vehicles", "not a swarm mission (no vehicles)")
    if uris and len(uris) != len(vehicles):
        raise InputError("--uri", " ".join(uris), f"given {len(uris)} times for {len(vehicles)} vehicles "
                         f"({', '.join(v.name for v in vehicles)}): give one per vehicle, in that order")
    if isinstance(base, str):
        base = parse_target(base)
    targets = [_target(mission, i, uris[i] if uris else None, base) for i in range(len(vehicles))]
    simulated = {t.simulated for t in targets}
    if len(simulated) > 1:
        raise InputError(mission.path, "vehicles", "a swarm flies either all in process (sitl://) or "
                         "all over links (udp://, radio://): not a mix")
    seen: dict[str, int] = {}
    for i, t in enumerate(targets):
        if not t.simulated:
            if t.uri in seen:
                why = f"{vehicles[i].name} and {vehicles[seen[t.uri]].name} have the same URI {t.uri}"
                if uris:
                    raise InputError("--uri", t.uri, why)
                raise InputError(mission.path, f"vehicles[{i}].uri", why)
            seen[t.uri] = i
    members = []
    for i, (v, target) in enumerate(zip(vehicles, targets, strict=True)):
        params_path = Path(v.params) if v.params else default_params
        try:
            params = load_params(params_path)
        except InputError as exc:
            if not v.params:
                raise
            raise InputError(mission.path, f"vehicles[{i}].params", str(exc)) from None
        plan = plan_flight(placed(mission, v), params, params_path, target=target, mode=mode,
                           controller=v.controller or controller, log_path=log_dir / f"{v.name}.csv",
                           rate_hz=rate_hz, link_timeout_s=link_timeout_s, preflight=preflight,
                           meta={"swarm": {"vehicle": v.name, "index": i, "of": len(vehicles)}},
                           notes=notes if i == 0 else (), telemetry=telemetry, rest_s=rest_s)
        members.append(SwarmMember(v.name, plan, start_position(mission, v), start_heading(mission, v)))
    return SwarmPlan(mission, tuple(members), mission.spec.separation, Path(log_dir),
                     lockstep=targets[0].simulated, preflight=preflight)


def _target(mission: Mission, i: int, cli_uri: str | None, base: LinkTarget) -> LinkTarget:
    v = mission.spec.vehicles[i]
    slot = i if v.slot is None else v.slot
    if cli_uri is not None or v.uri is not None:
        target = (parse_target(cli_uri, "--uri") if cli_uri is not None
                  else parse_target(v.uri, f"{mission.path}: vehicles[{i}].uri"))
        return _placed(target, mission, i, slot) if target.simulated else target
    if slot >= VIRTUAL_SLOTS:
        field = f"vehicles[{i}].slot" if v.slot is not None else "vehicles"
        raise InputError(mission.path, field, f"{v.name} needs slot {slot}; the in-process virtual swarm "
                         f"has {VIRTUAL_SLOTS} (0-{VIRTUAL_SLOTS - 1}): serve more with "
                         "`cfctl sitl serve --count N` and give --uri per vehicle")
    if not base.simulated:
        raise InputError(mission.path, f"vehicles[{i}]", f"{v.name} has no uri and the default link "
                         f"{base.uri} is not the virtual swarm: give --uri once per vehicle")
    return _placed(base, mission, i, slot)


def _placed(base, mission: Mission, i: int, slot: int):
    """A simulated vehicle standing at vehicle ``i``'s start, facing its heading, with its seed
    (its own, or the URI's seed plus its slot)."""
    v = mission.spec.vehicles[i]
    x, y, _ = start_position(mission, v)
    base_seed = 0
    if base.given("seed"):
        base_seed = int(base.check_option("seed", dict(base.options)["seed"], base.uri))
    seed = base_seed + slot if v.seed is None else v.seed
    return base.with_options({"x0": x, "y0": y, "seed": seed,
                              "yaw0": start_heading(mission, v)},
                             f"{mission.path}: vehicles[{i}]")


__all__ = ["VIRTUAL_SLOTS", "SwarmMember", "SwarmPlan", "plan_swarm"]
