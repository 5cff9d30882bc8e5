"""YAML missions → a reference trajectory ``Reference(t)`` in SI.

A mission file (``version: 1``) names a start point and a list of segments flown one after the
other; each segment starts where the previous one ended. Optional ``takeoff`` and ``landing``
blocks are flown by the firmware's high-level commander around the mission, so a real flight
starts and ends on the ground; the mission's own controller flies the segments.

Segment kinds (all times in seconds, positions in metres, yaw in radians):

``hold``       keep the current point for ``duration_s``.
``step``       jump to the given coordinates (others unchanged) and hold for ``duration_s``.
``steps``      piecewise-constant axes: ``x: [[t, value], …]`` (times increasing from 0),
               as the paper's step trajectory (Sec. 5.3) is written.
``cosine``     ``axis = offset + amplitude·cos(omega·t + phase)`` per axis, with exact ṗ and p̈
               (the paper's simulation trajectory, Sec. 5.1).
``waypoints``  minimum-jerk (or ``smoothing: linear``) moves through ``points``, each with its
               own ``duration_s``.
``takeoff`` / ``land``  minimum-jerk vertical move to ``height_m`` flown by the mission's
               controller (as opposed to the high-level commander's ``takeoff``/``landing``).
``idle``       motors off for ``duration_s``, on the ground (the reference there must be at most
               ``IDLE_MAX_Z_M`` high): the runner sends stop setpoints instead of the controller's
               commands, as a flight with a pause on the ground between two take-offs does.

Validation errors name the file, the field path and the reason (`cfcore.errors.InputError`).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from cfcore import units
from cfcore.control.types import Reference
from cfcore.errors import InputError
from cfcore.separation import FIRMWARE_HORIZON_S, FIRMWARE_RADII_M, Ellipsoid, separation
from cfctl.shipped import shipped_file

AXES = ("x", "y", "z", "yaw")
SEGMENT_KINDS = ("hold", "step", "steps", "cosine", "waypoints", "takeoff", "land", "idle")
IDLE_MAX_Z_M = 0.1
"""Highest reference [m] at which an ``idle`` segment may stop the motors (on the ground)."""

# --- schema ----------------------------------------------------------------------------------------


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


MAX_MISSION_S = 3600.0
"""Longest mission [s]: a CF2.0 battery lasts ~7 min; the bound keeps a typo such as
``duration_s: 1e12`` from running (and logging) without end."""
PositiveTime = Annotated[float, Field(gt=0.0, le=MAX_MISSION_S, allow_inf_nan=False)]
Finite = Annotated[float, Field(allow_inf_nan=False)]
Heading = Annotated[float, Field(ge=-2 * math.pi, le=2 * math.pi, allow_inf_nan=False)]
"""A yaw reference [rad]: within one turn either way."""
Coordinate = Annotated[float, Field(ge=-100.0, le=100.0, allow_inf_nan=False)]
"""A position [m] in a room or a field (the geofence then narrows it)."""
PhaseTime = Annotated[float, Field(gt=0.0, le=60.0, allow_inf_nan=False)]
"""Duration of a take-off or landing [s]."""


class Point(_Strict):
    x: Finite | None = None
    y: Finite | None = None
    z: Finite | None = None
    yaw: Heading | None = None


class Start(_Strict):
    x: Finite = 0.0
    y: Finite = 0.0
    z: Finite = 0.25
    yaw: Heading = 0.0


class HoldSegment(_Strict):
    kind: Literal["hold"]
    duration_s: PositiveTime


class IdleSegment(_Strict):
    kind: Literal["idle"]
    duration_s: PositiveTime


class StepSegment(Point):
    kind: Literal["step"]
    duration_s: PositiveTime


StepList = list[tuple[Finite, Finite]]


class StepsSegment(_Strict):
    kind: Literal["steps"]
    duration_s: PositiveTime
    x: StepList | None = None
    y: StepList | None = None
    z: StepList | None = None
    yaw: StepList | None = None

    @field_validator("x", "y", "z", "yaw")
    @classmethod
    def _monotonic(cls, v: StepList | None) -> StepList | None:
        if v is None:
            return v
        if not v:
            raise ValueError("needs at least one [time, value] pair")
        times = [t for t, _ in v]
        if times[0] != 0.0:
            raise ValueError("the first step must be at time 0")
        for a, b in zip(times, times[1:], strict=False):
            if b <= a:
                raise ValueError(f"times must increase strictly (got {a} then {b})")
        return v

    @model_validator(mode="after")
    def _within(self) -> StepsSegment:
        for axis in AXES:
            steps = getattr(self, axis)
            if steps and steps[-1][0] >= self.duration_s:
                raise ValueError(f"{axis}: step at {steps[-1][0]} s is not before duration_s")
        return self


class CosineAxis(_Strict):
    amplitude: Coordinate
    omega_radps: Annotated[float, Field(ge=-100.0, le=100.0, allow_inf_nan=False)] = 1.0
    phase_rad: Finite = 0.0
    offset: Coordinate = 0.0


class CosineSegment(_Strict):
    kind: Literal["cosine"]
    duration_s: PositiveTime
    x: CosineAxis | None = None
    y: CosineAxis | None = None
    z: CosineAxis | None = None
    yaw: CosineAxis | None = None


class Waypoint(Point):
    duration_s: PositiveTime


class WaypointsSegment(_Strict):
    kind: Literal["waypoints"]
    smoothing: Literal["min_jerk", "linear"] = "min_jerk"
    points: list[Waypoint] = Field(min_length=1)


class VerticalSegment(_Strict):
    kind: Literal["takeoff", "land"]
    height_m: Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
    duration_s: PositiveTime


Segment = Annotated[
    HoldSegment | StepSegment | StepsSegment | CosineSegment | WaypointsSegment | VerticalSegment
    | IdleSegment,
    Field(discriminator="kind"),
]


class HlPhase(_Strict):
    """A phase flown by the firmware's high-level commander."""

    height_m: Annotated[float, Field(ge=0.0, le=3.0, allow_inf_nan=False)] = 0.25
    duration_s: PhaseTime = 2.0


class Landing(_Strict):
    height_m: Annotated[float, Field(ge=0.0, le=3.0, allow_inf_nan=False)] = 0.0
    duration_s: PhaseTime = 2.0


class Geofence(_Strict):
    x: tuple[Coordinate, Coordinate] = (-3.0, 3.0)
    y: tuple[Coordinate, Coordinate] = (-3.0, 3.0)
    z: tuple[Coordinate, Coordinate] = (-0.1, 2.5)

    @model_validator(mode="after")
    def _ordered(self) -> Geofence:
        for axis in ("x", "y", "z"):
            lo, hi = getattr(self, axis)
            if lo >= hi:
                raise ValueError(f"{axis}: lower bound {lo} must be below upper bound {hi}")
        return self


class InitialState(_Strict):
    x: Finite = 0.0
    y: Finite = 0.0
    z: Finite = 0.0
    vx: Finite = 0.0
    vy: Finite = 0.0
    vz: Finite = 0.0


class Simulation(_Strict):
    """Settings only a simulator can honour (ignored, with a warning, on real hardware)."""

    model: Literal["cf2", "ideal"] = "cf2"
    disturbance: str = "none"
    initial_state: InitialState | None = None


VEHICLE_NAME = r"^[A-Za-z0-9][A-Za-z0-9_-]{0,31}$"
"""A swarm vehicle's name: it names its log file, so letters, digits, ``_`` and ``-`` only."""


class SwarmVehicle(_Strict):
    """One vehicle of a swarm mission: where it is reached, where it stands, how it flies."""

    name: str = Field(pattern=VEHICLE_NAME)
    uri: str | None = None
    """Its link (``radio://…``, ``udp://…``); None: a slot of the in-process virtual swarm."""
    slot: Annotated[int, Field(ge=0)] | None = None
    """Its slot on the virtual swarm (default: its place in the list)."""
    offset: tuple[Coordinate, Coordinate, Coordinate] = (0.0, 0.0, 0.0)
    """Added to the shared reference [m], after ``rotate_deg``."""
    rotate_deg: Annotated[float, Field(ge=-360.0, le=360.0, allow_inf_nan=False)] = 0.0
    """Turns the shared reference (positions about the origin, and headings) about z."""
    start: tuple[Coordinate, Coordinate] | None = None
    """Where it stands on the ground before take-off (x, y) [m]; default: below the start of
    its own reference."""
    params: str | None = None
    """Its own controller parameter file (default: the command line's)."""
    controller: Literal["ftsmc", "pid"] | None = None
    seed: Annotated[int, Field(ge=0, le=2**63 - 1)] | None = None
    """Seed of its simulation (default: its slot)."""

    @model_validator(mode="after")
    def _one_address(self) -> SwarmVehicle:
        if self.uri is not None and self.slot is not None:
            raise ValueError("give a uri or a slot, not both")
        return self


class SeparationRule(_Strict):
    """The swarm's separation rule (`cfcore.separation`): each vehicle's ellipsoid, how far ahead
    it is checked, and what a predicted conflict makes every flying vehicle do."""

    radii_m: tuple[Annotated[float, Field(gt=0.0, le=5.0)], Annotated[float, Field(gt=0.0, le=5.0)],
                   Annotated[float, Field(gt=0.0, le=5.0)]] = FIRMWARE_RADII_M
    horizon_s: Annotated[float, Field(ge=0.0, le=10.0)] = FIRMWARE_HORIZON_S
    action: Literal["land", "hold"] = "land"
    """land: each vehicle lands where it is; hold: holds its position ``hold_s``, then lands."""
    hold_s: Annotated[float, Field(ge=0.0, le=60.0)] = 2.0

    @property
    def shape(self) -> Ellipsoid:
        return Ellipsoid(*self.radii_m)


class MissionFile(_Strict):
    version: Literal[1]
    name: str = Field(min_length=1, max_length=200)
    description: str = ""
    start: Start = Start()
    takeoff: HlPhase | None = None
    landing: Landing | None = None
    geofence: Geofence = Geofence()
    max_tilt_deg: Annotated[float, Field(gt=0.0, le=80.0)] = 35.0
    control_rate_hz: Annotated[float, Field(ge=1.0, le=500.0)] = 100.0
    simulation: Simulation = Simulation()
    segments: list[Segment] = Field(min_length=1)
    vehicles: list[SwarmVehicle] | None = Field(None, min_length=1, max_length=64)
    """A swarm: every vehicle flies the segments, each through its own formation transform."""
    separation: SeparationRule = SeparationRule()
    """The swarm's separation rule (vehicles only)."""

    @model_validator(mode="after")
    def _bounded(self) -> MissionFile:
        total = sum(sum(p.duration_s for p in seg.points) if isinstance(seg, WaypointsSegment)
                    else seg.duration_s for seg in self.segments)
        if total > MAX_MISSION_S:
            raise ValueError(f"the segments last {total:g} s, over the {MAX_MISSION_S:g} s a "
                             "mission may last")
        return self


# --- trajectory pieces -----------------------------------------------------------------------------


@dataclass(frozen=True)
class _Piece:
    """One axis-wise trajectory piece on [t0, t1): ``eval(τ)`` → (p, v, a) per axis in AXES."""

    t0: float
    t1: float
    start: tuple[float, float, float, float]
    end: tuple[float, float, float, float]
    kind: str
    params: object = None

    @cached_property
    def _step_times(self) -> tuple[list[float], ...]:
        """Step times per axis of a "steps" piece (``eval`` runs at the control rate)."""
        return tuple([t for t, _ in steps] if steps is not None else [] for steps in self.params)

    def eval(self, tau: float) -> list[tuple[float, float, float]]:
        if self.kind in ("const", "idle"):
            return [(p, 0.0, 0.0) for p in self.start]
        if self.kind == "steps":
            out = []
            for i, steps in enumerate(self.params):
                if steps is None:
                    out.append((self.start[i], 0.0, 0.0))
                else:
                    k = bisect.bisect_right(self._step_times[i], tau) - 1
                    out.append((steps[max(k, 0)][1], 0.0, 0.0))
            return out
        if self.kind == "cosine":
            out = []
            for i, c in enumerate(self.params):
                if c is None:
                    out.append((self.start[i], 0.0, 0.0))
                else:
                    ph = c.omega_radps * tau + c.phase_rad
                    out.append((c.offset + c.amplitude * math.cos(ph),
                                -c.amplitude * c.omega_radps * math.sin(ph),
                                -c.amplitude * c.omega_radps ** 2 * math.cos(ph)))
            return out
        # min_jerk / linear move from start to end over the piece's duration
        dur = self.t1 - self.t0
        s = min(max(tau / dur, 0.0), 1.0)
        if self.kind == "linear":
            shape, dshape, ddshape = s, 1.0 / dur, 0.0
        else:
            shape = s ** 3 * (10.0 - 15.0 * s + 6.0 * s * s)
            dshape = 30.0 * s * s * (1.0 - s) ** 2 / dur
            ddshape = 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s) / dur ** 2
        return [(a + (b - a) * shape, (b - a) * dshape, (b - a) * ddshape)
                for a, b in zip(self.start, self.end, strict=True)]


def _with(point: tuple[float, ...], obj) -> tuple[float, float, float, float]:
    return tuple(getattr(obj, ax) if getattr(obj, ax, None) is not None else point[i]
                 for i, ax in enumerate(AXES))


def _build_pieces(m: MissionFile) -> list[_Piece]:
    pieces: list[_Piece] = []
    t = 0.0
    cur = (m.start.x, m.start.y, m.start.z, m.start.yaw)

    def add(kind: str, dur: float, end, params=None) -> None:
        nonlocal t, cur
        pieces.append(_Piece(t, t + dur, cur, end, kind, params))
        t += dur
        cur = end

    for seg in m.segments:
        if isinstance(seg, HoldSegment):
            add("const", seg.duration_s, cur)
        elif isinstance(seg, IdleSegment):
            add("idle", seg.duration_s, cur)
        elif isinstance(seg, StepSegment):
            cur = _with(cur, seg)
            add("const", seg.duration_s, cur)
        elif isinstance(seg, StepsSegment):
            steps = tuple(getattr(seg, ax) for ax in AXES)
            end = tuple(s[-1][1] if s else cur[i] for i, s in enumerate(steps))
            add("steps", seg.duration_s, end, steps)
        elif isinstance(seg, CosineSegment):
            axes = tuple(getattr(seg, ax) for ax in AXES)
            piece = _Piece(t, t + seg.duration_s, cur, cur, "cosine", axes)
            end = tuple(p for p, _, _ in piece.eval(seg.duration_s))
            pieces.append(_Piece(t, t + seg.duration_s, cur, end, "cosine", axes))
            t += seg.duration_s
            cur = end
        elif isinstance(seg, WaypointsSegment):
            for wp in seg.points:
                add(seg.smoothing, wp.duration_s, _with(cur, wp))
        elif isinstance(seg, VerticalSegment):
            add("min_jerk", seg.duration_s, (cur[0], cur[1], seg.height_m, cur[3]))
    return pieces


# --- public API ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Mission:
    """A validated mission: its settings and ``reference(t)`` for t ∈ [0, duration_s]."""

    path: str
    spec: MissionFile
    pieces: tuple[_Piece, ...]

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def duration_s(self) -> float:
        return self.pieces[-1].t1

    @cached_property
    def _starts(self) -> list[float]:
        """Start times of the pieces (for the bisection in `reference`)."""
        return [p.t0 for p in self.pieces]

    @cached_property
    def idle_spans(self) -> tuple[tuple[float, float], ...]:
        """The (start, end) mission times [s] of the ``idle`` segments: motors off."""
        return tuple((p.t0, p.t1) for p in self.pieces if p.kind == "idle")

    def motors_off(self, t: float) -> bool:
        """Whether mission time ``t`` is in an ``idle`` segment."""
        return any(t0 <= t < t1 for t0, t1 in self.idle_spans)

    def reference(self, t: float) -> Reference:
        """Desired p, ṗ, p̈, ψ, ψ̇, ψ̈ at mission time ``t`` (clamped to the mission)."""
        t = min(max(t, 0.0), self.duration_s)
        piece = self.pieces[max(bisect.bisect_right(self._starts, t) - 1, 0)]
        (x, y, z, yaw) = piece.eval(t - piece.t0)
        return Reference(p=(x[0], y[0], z[0]), v=(x[1], y[1], z[1]), a=(x[2], y[2], z[2]),
                         yaw=yaw[0], yaw_rate=yaw[1], yaw_acc=yaw[2])

    def sample_points(self, dt: float = 0.05) -> list[tuple[float, float, float]]:
        """Reference positions on a grid, used for the geofence check."""
        n = int(self.duration_s / dt) + 1
        pts = [self.reference(i * dt).p for i in range(n)]
        for piece in self.pieces:  # every piece's end, where the grid may miss a step's target
            pts.append(self.reference(piece.t1).p)
        return pts


@dataclass(frozen=True)
class PlacedMission(Mission):
    """A mission flown through a formation transform: the reference turned by ``rotate_rad``
    about z (positions about the origin, velocities, accelerations and the heading), then moved
    by ``offset``."""

    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotate_rad: float = 0.0

    def reference(self, t: float) -> Reference:
        r = Mission.reference(self, t)
        c, s = math.cos(self.rotate_rad), math.sin(self.rotate_rad)
        ox, oy, oz = self.offset

        def turn(v):
            return (c * v[0] - s * v[1], s * v[0] + c * v[1], v[2])

        px, py, pz = turn(r.p)
        return Reference(p=(px + ox, py + oy, pz + oz), v=turn(r.v), a=turn(r.a),
                         yaw=r.yaw + self.rotate_rad, yaw_rate=r.yaw_rate, yaw_acc=r.yaw_acc)


def placed(mission: Mission, vehicle: SwarmVehicle) -> PlacedMission:
    """``mission`` as ``vehicle`` flies it (its formation transform)."""
    return PlacedMission(mission.path, mission.spec, mission.pieces, tuple(vehicle.offset),
                         units.rad(vehicle.rotate_deg))


def _format_loc(loc: tuple) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def _drop_union_tags(loc: tuple) -> tuple:
    """Pydantic puts the union member's tag after a list index in error locations; users never wrote it."""
    out: list = []
    for part in loc:
        if isinstance(part, str) and out and isinstance(out[-1], int) and (
                part in SEGMENT_KINDS or part.startswith("function-")):
            continue
        out.append(part)
    return tuple(out)


def parse_mission(data: object, source: str = "<mission>") -> Mission:
    """Validate a mission mapping; raise `InputError` naming ``source``, the field and the reason."""
    if not isinstance(data, dict):
        raise InputError(source, "", "a mission file must be a YAML mapping")
    try:
        spec = MissionFile.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = _format_loc(_drop_union_tags(tuple(err["loc"])))
        msg = err["msg"]
        if err["type"] == "extra_forbidden":
            msg = "unknown key"
        elif err["type"] == "missing":
            msg = "required field is missing"
        elif msg.startswith("Value error, "):
            msg = msg[len("Value error, "):]
        raise InputError(source, loc or "(top level)", msg) from None
    mission = Mission(source, spec, tuple(_build_pieces(spec)))
    _check_idle(mission, source)
    if spec.simulation.model == "cf2":
        if spec.vehicles is None:
            _check_geofence(mission, source)
        if spec.vehicles is not None:
            _check_swarm(mission, source)
        for i, vehicle in enumerate(spec.vehicles or ()):
            try:
                _check_geofence(placed(mission, vehicle), source)
            except InputError as exc:
                raise InputError(source, f"vehicles[{i}].offset", f"{vehicle.name}: {exc.reason}") from None
    return mission


def start_position(mission: Mission, vehicle: SwarmVehicle) -> tuple[float, float, float]:
    """Where ``vehicle`` stands before take-off: its ``start``, else below its reference's start."""
    if vehicle.start is not None:
        return (vehicle.start[0], vehicle.start[1], 0.0)
    p = placed(mission, vehicle).reference(0.0).p
    return (p[0], p[1], 0.0)


def start_heading(mission: Mission, vehicle: SwarmVehicle) -> float:
    """The yaw [rad] ``vehicle`` stands with: the mission's start yaw turned by its formation."""
    return mission.spec.start.yaw + units.rad(vehicle.rotate_deg)


def _check_swarm(mission: Mission, source: str) -> None:
    """Names, URIs and slots are each one vehicle's; no vehicle starts inside another's ellipsoid."""
    vehicles = mission.spec.vehicles
    for key in ("name", "uri", "slot"):
        seen: dict[object, int] = {}
        for i, v in enumerate(vehicles):
            value = getattr(v, key)
            if value is None:
                continue
            if value in seen:
                raise InputError(source, f"vehicles[{i}].{key}",
                                 f"{value!r} is also vehicles[{seen[value]}]'s {key}")
            seen[value] = i
    shape = mission.spec.separation.shape
    starts = [start_position(mission, v) for v in vehicles]
    for j in range(len(vehicles)):
        for i in range(j):
            sep = separation(starts[i], starts[j], shape)
            if sep < 1.0:
                where = "start" if vehicles[j].start is not None else "offset"
                gap = math.dist(starts[i], starts[j])
                raise InputError(source, f"vehicles[{j}].{where}",
                                 f"{vehicles[j].name} starts {gap:.2f} m from {vehicles[i].name}, "
                                 f"inside the separation ellipsoids (separation {sep:.2f} < 1 with "
                                 f"separation.radii_m {list(mission.spec.separation.radii_m)})")


def _check_idle(mission: Mission, source: str) -> None:
    """Motors stop only on the ground."""
    segments = iter(i for i, seg in enumerate(mission.spec.segments) if isinstance(seg, IdleSegment))
    for piece in mission.pieces:
        if piece.kind == "idle":
            i = next(segments)
            if piece.start[2] > IDLE_MAX_Z_M:
                raise InputError(source, f"segments[{i}]",
                                 f"idle stops the motors: the reference must be on the ground "
                                 f"(z ≤ {IDLE_MAX_Z_M} m), not at z = {piece.start[2]:.3f} m")


def _check_geofence(mission: Mission, source: str) -> None:
    fence = mission.spec.geofence
    for p in mission.sample_points():
        for i, axis in enumerate(("x", "y", "z")):
            lo, hi = getattr(fence, axis)
            if not lo <= p[i] <= hi:
                what = "unsafe altitude" if axis == "z" else "outside the geofence"
                raise InputError(source, "segments",
                                 f"{what}: reference {axis} = {p[i]:.3f} m leaves geofence "
                                 f"[{lo}, {hi}]")
    if mission.spec.takeoff and not fence.z[0] <= mission.spec.takeoff.height_m <= fence.z[1]:
        raise InputError(source, "takeoff.height_m", "unsafe altitude: outside the geofence")


def resolve_mission_path(path: str | Path) -> Path:
    """A mission file by path, or a shipped mission by name (``paper_step`` or ``paper_step.yaml``)."""
    path = Path(path)
    if path.exists() or path.parent != Path("."):
        return path
    name = path.name if path.suffix in (".yaml", ".yml") else f"{path.name}.yaml"
    found = shipped_file("missions", name)
    return found if found.is_file() else path


def load_mission(path: str | Path) -> Mission:
    """Read and validate a mission YAML file (a path, or the name of a shipped mission)."""
    from cfctl.inputfile import load_yaml

    path = resolve_mission_path(path)
    return parse_mission(load_yaml(path), str(path))
