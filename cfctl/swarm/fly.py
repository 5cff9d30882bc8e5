"""Fly a `SwarmPlan`: every vehicle's own link, preflight, runner and log, on one clock.

Order: the shared-radio budget (preflight), every link opened in the mission's order, every
vehicle's own preflight, then one thread per runner, driven by the swarm's clock
(`cfctl.swarm.clock`) with the swarm's rules applied after every step (`cfctl.swarm.guard`).
The log directory gets one flight log per vehicle (``<name>.csv`` and its sidecar, as
``cfctl fly`` writes), the separation over time (``swarm.csv``) and the swarm's sidecar
(``swarm.meta.yaml``: the vehicles, their outcomes, the rule, its events, the closest approach,
estimated and true). The sidecar is written before the first take-off and again at the end.
"""

from __future__ import annotations

import contextlib
import csv
import threading
import time
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from rich.console import Console

from cfcore.errors import AbortKind, LinkError, SafetyAbort
from cfctl.flight import FlightResult, collector_skips_objects_alive_at_start
from cfctl.flightlog import LogWriteError, replace_file, sidecar_text, software_versions
from cfctl.outcome import Outcome
from cfctl.preflight import Status, check_shared_radios
from cfctl.session import check_before_flight, make_runner, open_flight_link
from cfctl.swarm.clock import LockstepClock, RealtimeClock
from cfctl.swarm.guard import SEPARATION_COLUMNS, SignalFlag, SwarmGuard
from cfctl.swarm.plan import SwarmPlan

SWARM_META = "swarm.meta.yaml"
SWARM_CSV = "swarm.csv"
_SEVERITY = (Outcome.INTERRUPTED, Outcome.TERMINATED, Outcome.ERROR, Outcome.LINK_LOST, Outcome.ABORTED)
"""Which vehicle's outcome is the swarm's: the first of these any vehicle has, else completed."""


@dataclass
class SwarmResult:
    outcome: Outcome
    reason: str
    log_dir: Path
    results: dict[str, FlightResult | None]
    events: list[dict[str, object]] = field(default_factory=list)
    closest: dict[str, object] = field(default_factory=dict)
    closest_true: dict[str, object] = field(default_factory=dict)

    @property
    def exit_code(self) -> int:
        return self.outcome.exit_code


class _SeparationLog:
    """``swarm.csv``, a row per step, line-buffered (complete up to the last step)."""

    def __init__(self, path: Path) -> None:
        try:
            self._f = open(path, "w", newline="", buffering=1, encoding="utf-8")
        except OSError as exc:
            raise LogWriteError(f"{path}: cannot write: {exc.strerror or exc}") from None
        self._w = csv.writer(self._f)
        self._w.writerow(SEPARATION_COLUMNS)

    def write(self, row) -> None:
        self._w.writerow([f"{v:.6g}" if isinstance(v, float) else v for v in row])

    def close(self) -> None:
        self._f.close()


def fly_swarm(plan: SwarmPlan, *, console: Console | None = None, live: bool = False) -> SwarmResult:
    err = console or Console(stderr=True)
    for note in plan.members[0].plan.notes:
        err.print(f"[yellow]warning:[/] {note}")
    if plan.preflight:
        budget = check_shared_radios([(m.name, m.plan.target.uri) for m in plan.members], plan.rate,
                                     plan.members[0].plan.telemetry)
        if budget.status is Status.NO_GO:
            err.print(budget.line())
            raise SafetyAbort("preflight: no-go (see above; --skip-preflight to fly anyway)",
                              AbortKind.PREFLIGHT)
    plan.log_dir.mkdir(parents=True, exist_ok=True)
    links: list = []
    try:
        for m in plan.members:
            links.append(open_flight_link(m.plan))
        for m, link in zip(plan.members, links, strict=True):
            place_estimate(link, m.start, m.yaw_rad)
            check_before_flight(link, m.plan, err)
        return _fly(plan, links, err, live)
    finally:
        for link in links:
            try:
                link.close()
            except Exception:  # noqa: BLE001 - one link failing to close must not keep the others open
                pass


ESTIMATE_ORIGIN = ("kalman.initialX", "kalman.initialY", "kalman.initialZ", "kalman.initialYaw")


def place_estimate(link, start: tuple[float, float, float], yaw_rad: float) -> bool:
    """Start the vehicle's Kalman estimate where it stands, as cflib's swarm examples do
    (``kalman.initialX/Y/Z`` [m], ``kalman.initialYaw`` [rad], then ``kalman.resetEstimation``):
    a Flow deck measures motion only, so without this every vehicle believes it starts at the
    origin and the swarm shares no frame. False when the firmware has no Kalman parameters."""
    try:
        link.get_param(ESTIMATE_ORIGIN[0])
    except LinkError:
        return False
    for name, value in zip(ESTIMATE_ORIGIN, (*start, yaw_rad), strict=True):
        link.set_param(name, value)
    try:
        link.set_param("kalman.resetEstimation", 1)
    except LinkError:  # reads back 0 when the estimator has already reset (FW estimator_kalman.c)
        pass
    return True


def _fly(plan: SwarmPlan, links: list, err: Console, live: bool) -> SwarmResult:
    names = [m.name for m in plan.members]
    meta = _opening_meta(plan, links)
    meta_path = plan.log_dir / SWARM_META
    _write_sidecar(meta_path, meta)
    sep_log = _SeparationLog(plan.log_dir / SWARM_CSV)
    runners: list = []
    signals = SignalFlag()
    guard = SwarmGuard(names, links, plan.rule, lambda i: runners[i].snapshot.phase, sep_log.write, signals)
    clock_class = LockstepClock if plan.lockstep else RealtimeClock
    clock = clock_class(links, guard.step, guard.pending)
    runners.extend(make_runner(m.plan, link, sleep_until=clock.sleeper(i), start_gate=clock.gate(i))
                   for i, (m, link) in enumerate(zip(plan.members, links, strict=True)))
    errors: list[BaseException | None] = [None] * len(runners)

    def fly_one(i: int) -> None:
        result = None
        try:
            clock.enter(i)
            result = runners[i].run()
        except BaseException as exc:  # noqa: BLE001 - handed to the main thread, re-raised there
            errors[i] = exc
        finally:
            guard.finished(i, result)
            clock.leave(i)

    threads = [threading.Thread(target=fly_one, args=(i,), name=f"cfctl-{name}", daemon=True)
               for i, name in enumerate(names)]
    wall0 = time.monotonic()
    try:
        with signals, collector_skips_objects_alive_at_start(), _live_view(live, plan, runners, err):
            for t in threads:
                t.start()
            clock.run()
            for t in threads:
                t.join()
    finally:
        sep_log.close()
    result = _result(plan, guard)
    meta.update(_closing_meta(result, guard, time.monotonic() - wall0))
    _write_sidecar(meta_path, meta)
    first = next((e for e in errors if e is not None), None)
    if first is not None:  # the runner ended that flight safely, logged it, and re-raised
        raise first
    return result


def _write_sidecar(path: Path, meta: dict[str, object]) -> None:
    try:
        replace_file(path, sidecar_text(meta).encode("utf-8"))
    except OSError as exc:
        raise LogWriteError(f"{path}: cannot write: {exc.strerror or exc}") from None


def _live_view(live: bool, plan: SwarmPlan, runners: list, err: Console):
    if not live:
        return contextlib.nullcontext()
    from cfctl.live import LiveView, render_swarm

    names = [m.name for m in plan.members]
    return LiveView(lambda: list(zip(names, (r.snapshot for r in runners), strict=True)),
                    title=f"{plan.mission.name} — {len(names)} vehicles", console=err,
                    renderer=render_swarm)


def _opening_meta(plan: SwarmPlan, links: list) -> dict[str, object]:
    rule = plan.rule
    return {
        "swarm": plan.mission.name, "mission": plan.mission.path,
        "started_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "lockstep": plan.lockstep,
        "vehicles": [{"name": m.name, "uri": link.uri, "log": m.plan.log_path.name,
                      "mode": m.plan.mode.value, "controller": m.plan.controller,
                      "params": str(m.plan.params_path)}
                     for m, link in zip(plan.members, links, strict=True)],
        "separation": {"radii_m": list(rule.radii_m), "horizon_s": rule.horizon_s,
                       "action": rule.action, "hold_s": rule.hold_s},
        "versions": software_versions(),
        "outcome": "running",
    }


def _result(plan: SwarmPlan, guard: SwarmGuard) -> SwarmResult:
    results = dict(zip((m.name for m in plan.members), guard.results, strict=True))
    outcome, reason = Outcome.COMPLETED, ""
    for candidate in _SEVERITY:
        for name, r in results.items():
            got = r.outcome if r is not None else Outcome.ERROR
            if got is candidate:
                outcome = candidate
                reason = f"{name}: {r.reason}" if r is not None else f"{name}: error"
                break
        if outcome is not Outcome.COMPLETED:
            break
    return SwarmResult(outcome, reason, plan.log_dir, results, list(guard.events),
                       guard.closest.as_dict(), guard.closest_true.as_dict())


def _closing_meta(result: SwarmResult, guard: SwarmGuard, wall_s: float) -> dict[str, object]:
    per_vehicle = {name: ({"outcome": r.outcome.value, "kind": r.kind, "reason": r.reason, "rows": r.rows}
                          if r is not None else {"outcome": Outcome.ERROR.value})
                   for name, r in result.results.items()}
    return {"outcome": result.outcome.value, "reason": result.reason, "exit_code": result.exit_code,
            "outcomes": per_vehicle, "events": result.events,
            "closest": result.closest,
            "closest_true": result.closest_true if guard.closest_true.pair else None,
            "wall_time_s": round(wall_s, 3)}


def log_dir_has_swarm(path: Path) -> bool:
    return (Path(path) / SWARM_META).is_file()


__all__ = ["SWARM_CSV", "SWARM_META", "SwarmResult", "fly_swarm", "log_dir_has_swarm"]
