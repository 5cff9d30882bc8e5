"""Go/no-go checks before a flight (``cfctl preflight URI``, and first thing in ``cfctl fly``).

One `Check` per item, each ✓ (go), ✗ (no-go) or – (not applicable, with the reason):

* firmware — the release's thrust map is the one the ground station converts newtons with
  (docs/model.md §1.4(b), §2.5);
* decks — a positioning deck is detected (``deck.bcFlow2``, ``bcFlow``, ``bcLighthouse4``,
  ``bcLoco``, ``bcDWM1000``), or, without one, external position is arriving (``locSrvZ.tick``
  advances: a motion-capture system feeds the vehicle);
* battery — ``pm.vbat`` ≥ ``min_vbat_v`` at rest and ``pm.state`` not low-power or shutdown
  (FW ``pm_stm32f4.c``);
* estimator — ``kalman.varPX/PY/PZ`` steady: max − min < 0.001 over 10 samples (cflib's
  ``reset_estimator`` criterion);
* link — echo round trip ≤ ``max_latency_ms`` and loss ≤ ``max_loss`` over ``pings`` echoes on
  port 15 (docs/protocol.md §4);
* log budget — telemetry plus setpoint packets per second ≤ 450 (cflib's link test floor,
  docs/model.md §4.3);
* app — onboard FTSMC: the ``ctrlFtsmc`` parameter group is in the TOC (`cfctl export-c`);
* supervisor — not locked, crashed or tumbled (FW ``supervisor.c``).

The checks talk to the vehicle through a `Probe` (`cfcore.link.probe`): `CflibProbe` for every
cflib link (radio, USB, UDP), or the probe a link declares itself (the in-process ``sitl://`` link
reads its emulated firmware's tables).
"""

from __future__ import annotations

import re
import statistics
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum

from cfcore import units
from cfcore.link.base import SUP_CAN_FLY, SUP_CRASHED, SUP_LOCKED, SUP_TUMBLED, Link
from cfcore.link.probe import Probe, ProbeSource
from cfcore.link.telemetry import TELEMETRY_BLOCKS, LogBlock, check_radio_budget

RADIO_BUDGET_PACKETS_PER_S = 450.0
"""Packets per second a Crazyradio link sustains at least (cflib's link test asserts > 450)."""
POSITIONING_DECKS = ("bcFlow2", "bcFlow", "bcLighthouse4", "bcLoco", "bcDWM1000")
KALMAN_VARIANCES = ("kalman.varPX", "kalman.varPY", "kalman.varPZ")
VARIANCE_STEADY = 0.001
"""cflib ``reset_estimator``: converged when each variance moves less than this over the window."""
VARIANCE_WINDOW = 10
PM_LOW_POWER, PM_SHUTDOWN = 3, 4
APP_PARAM = "ctrlFtsmc"


class Status(Enum):
    GO = "✓"
    NO_GO = "✗"
    SKIPPED = "–"


@dataclass(frozen=True)
class Check:
    """One line of the preflight report."""

    name: str
    status: Status
    reason: str

    def line(self) -> str:
        return f"{self.status.value} {self.name}: {self.reason}"


@dataclass(frozen=True)
class PreflightOptions:
    """Thresholds of the go/no-go rules (units in the names)."""

    mode: str = "host"
    """``host`` or ``onboard``; onboard with the FTSMC needs the app."""
    controller: str = "ftsmc"
    rate_hz: float = 100.0
    """Control (setpoint) rate the flight will use [Hz]."""
    min_vbat_v: float = 3.8
    """Lowest resting battery voltage to take off with [V] (≈ 20 % on the firmware's LiPo curve)."""
    max_latency_ms: float = 20.0
    max_loss: float = 0.05
    pings: int = 20
    ping_timeout_s: float = 0.5
    variance_period_s: float = 0.1
    blocks: tuple[LogBlock, ...] = TELEMETRY_BLOCKS
    thrust_map: units.ThrustMap = units.DEFAULT_THRUST_MAP


@dataclass(frozen=True)
class Release:
    year: int
    month: int
    patch: int = 0


def parse_release(version: str) -> Release | None:
    """``2025.12.1`` (optionally followed by ``+N``, ``-g<hash>`` …) → `Release`; None otherwise."""
    m = re.match(r"\s*(\d{4})\.(\d{1,2})(?:\.(\d+))?", version)
    if m is None:
        return None
    return Release(int(m[1]), int(m[2]), int(m[3] or 0))


def thrust_map_of(release: Release) -> tuple[str, float | None]:
    """The battery-compensated thrust map of a release: (description, THRUST_MAX [N] or None).

    2025.12.1 and later: BC2025 motor-voltage cubics, THRUST_MAX 0.12 N; 2025.09 up to 2025.12:
    the same cubics with THRUST_MAX 0.1125 N; earlier releases: the 2015 grams-based
    compensation, with no per-motor force scale (docs/model.md §1.4(b), §2.5).
    """
    key = (release.year, release.month, release.patch)
    if key >= (2025, 12, 1):
        return "BC2025 cubic, THRUST_MAX 0.12 N", 0.12
    if key >= (2025, 9, 0):
        return "BC2025 cubic, THRUST_MAX 0.1125 N (2025.09–2025.12)", 0.1125
    return "2015 grams-based compensation (≤ 2025.02)", None


class CflibProbe:
    """A `Probe` over a connected cflib ``Crazyflie`` (``CflibLink.cf``)."""

    def __init__(self, link) -> None:
        self.link = link
        self.cf = link.cf

    def _request(self, port: int, channel: int, data: bytes, match, timeout_s: float):
        from cflib.crtp.crtpstack import CRTPPacket

        got: list = []
        done = threading.Event()

        def on_packet(pk) -> None:
            if pk.channel == channel and match(bytes(pk.data)):
                got.append(bytes(pk.data))
                done.set()

        self.cf.add_port_callback(port, on_packet)
        try:
            pk = CRTPPacket()
            pk.set_header(port, channel)
            pk.data = data
            self.cf.send_packet(pk)
            done.wait(timeout_s)
        finally:
            self.cf.remove_port_callback(port, on_packet)
        return got[0] if got else None

    def firmware_version(self) -> str | None:
        reply = self._request(13, 1, b"\x01", lambda d: d[:1] == b"\x01", 1.0)
        return None if reply is None else reply[1:].split(b"\0")[0].decode("utf-8", "replace")

    def param(self, name: str) -> float | None:
        if self.cf.param.toc.get_element_by_complete_name(name) is None:
            return None
        return float(self.cf.param.get_value(name))

    def param_names(self, group: str) -> list[str]:
        return sorted(self.cf.param.toc.toc.get(group, {}))

    def log_series(self, names: Sequence[str], samples: int, period_s: float) -> list[dict] | None:
        from cflib.crazyflie.log import LogConfig

        if any(self.cf.log.toc.get_element_by_complete_name(n) is None for n in names):
            return None
        conf = LogConfig(name="preflight", period_in_ms=max(10, int(round(period_s * 1000))))
        for n in names:
            conf.add_variable(n, "float")
        rows: list[dict] = []
        done = threading.Event()

        def on_data(_ts, data, _conf) -> None:
            rows.append(dict(data))
            if len(rows) >= samples:
                done.set()

        conf.data_received_cb.add_callback(on_data)
        self.cf.log.add_config(conf)
        conf.start()
        done.wait(samples * period_s + 2.0)
        conf.delete()
        return rows

    def ping(self, count: int, timeout_s: float) -> tuple[list[float], int] | None:
        rtts, lost = [], 0
        for seq in range(count):
            tag = b"cfctl-preflight" + seq.to_bytes(2, "little")
            t0 = time.monotonic()
            if self._request(15, 0, tag, lambda d, tag=tag: d == tag, timeout_s) is None:
                lost += 1
            else:
                rtts.append((time.monotonic() - t0) * 1000.0)
        return rtts, lost

    def supervisor_info(self) -> int:
        return self.link.supervisor_info()


def print_checks(checks: Sequence[Check], console) -> None:
    """One line per check, ✓ green, ✗ red, – dim (a rich ``Console``)."""
    for c in checks:
        style = {"✓": "green", "✗": "red"}.get(c.status.value, "dim")
        console.print(f"[{style}]{c.status.value}[/] {c.name}: {c.reason}", highlight=False)


def probe_for(link: Link) -> Probe:
    """The link's own probe where it declares one (the SITL: its emulated firmware's tables),
    else one over cflib."""
    if isinstance(link, ProbeSource):
        return link.preflight_probe()
    return CflibProbe(link)


# --- the checks ------------------------------------------------------------------------------

def check_firmware(probe: Probe, opts: PreflightOptions) -> Check:
    version = probe.firmware_version()
    if version is None:
        return Check("firmware", Status.NO_GO, "no answer to the firmware-version request")
    release = parse_release(version)
    if release is None:
        return Check("firmware", Status.NO_GO, f"{version}: not a release version, thrust map unknown")
    name, thrust_max = thrust_map_of(release)
    if thrust_max is None or abs(thrust_max - opts.thrust_map.thrust_max_n) > 1e-9:
        return Check("firmware", Status.NO_GO,
                     f"{version}: thrust map {name}, the ground station expects THRUST_MAX "
                     f"{opts.thrust_map.thrust_max_n} N (update the firmware)")
    return Check("firmware", Status.GO, f"{version}, thrust map {name}")


def check_decks(probe: Probe, opts: PreflightOptions) -> Check:
    present = [n for n in probe.param_names("deck") if probe.param(f"deck.{n}")]
    positioning = [n for n in present if n in POSITIONING_DECKS]
    listed = ", ".join(present) or "none"
    if not positioning:
        if _external_position_arriving(probe):
            return Check("decks", Status.GO, f"{listed}; external position arriving "
                                             f"({EXTPOS_TICK} advancing: motion capture)")
        return Check("decks", Status.NO_GO, f"no positioning deck and no external position "
                                            f"(decks: {listed}; {EXTPOS_TICK} not advancing)")
    return Check("decks", Status.GO, listed)


EXTPOS_TICK = "locSrvZ.tick"
"""Firmware tick [ms, uint16] of the last external position packet (FW
``crtp_localization_service.c``): it advances while a motion-capture system feeds the vehicle."""


def _external_position_arriving(probe: Probe) -> bool:
    rows = probe.log_series((EXTPOS_TICK,), 3, 0.1)
    return bool(rows) and len({r[EXTPOS_TICK] for r in rows}) > 1


def check_battery(probe: Probe, opts: PreflightOptions) -> Check:
    rows = probe.log_series(("pm.vbat", "pm.state"), 1, 0.1)
    if not rows:
        return Check("battery", Status.NO_GO, "no pm.vbat / pm.state in the log TOC")
    vbat, state = rows[-1]["pm.vbat"], rows[-1]["pm.state"]
    if state in (PM_LOW_POWER, PM_SHUTDOWN):
        return Check("battery", Status.NO_GO, f"{vbat:.2f} V, power state {int(state)} (low power)")
    if vbat < opts.min_vbat_v:
        return Check("battery", Status.NO_GO, f"{vbat:.2f} V < {opts.min_vbat_v} V: charge or swap it")
    return Check("battery", Status.GO, f"{vbat:.2f} V")


def check_estimator(probe: Probe, opts: PreflightOptions) -> Check:
    est = probe.param("stabilizer.estimator")
    if est == 1:
        return Check("estimator", Status.SKIPPED, "complementary filter: no variances to watch")
    rows = probe.log_series(KALMAN_VARIANCES, VARIANCE_WINDOW, opts.variance_period_s)
    if rows is None:
        return Check("estimator", Status.SKIPPED, f"{KALMAN_VARIANCES[0]} not in the TOC")
    if len(rows) < VARIANCE_WINDOW:
        return Check("estimator", Status.NO_GO, f"only {len(rows)} variance samples arrived")
    spread = max(max(r[n] for r in rows) - min(r[n] for r in rows) for n in KALMAN_VARIANCES)
    if spread >= VARIANCE_STEADY:
        return Check("estimator", Status.NO_GO,
                     f"not converged: variances still move by {spread:.4f} (< {VARIANCE_STEADY} needed)")
    return Check("estimator", Status.GO, f"converged (variances steady within {spread:.5f})")


def check_link(probe: Probe, opts: PreflightOptions) -> Check:
    result = probe.ping(opts.pings, opts.ping_timeout_s)
    if result is None:
        return Check("link", Status.SKIPPED, "in-process link: no radio")
    rtts, lost = result
    loss = lost / opts.pings if opts.pings else 0.0
    if not rtts:
        return Check("link", Status.NO_GO, f"all {opts.pings} echoes lost")
    median = statistics.median(rtts)
    text = f"latency {median:.1f} ms (median of {len(rtts)}), loss {100 * loss:.0f} %"
    if median > opts.max_latency_ms or loss > opts.max_loss:
        return Check("link", Status.NO_GO, f"{text}; limits {opts.max_latency_ms} ms, "
                                           f"{100 * opts.max_loss:.0f} %")
    return Check("link", Status.GO, text)


def packets_per_s(blocks: Sequence[LogBlock], rate_hz: float) -> tuple[float, float]:
    """(log packets/s, setpoint packets/s) of one vehicle's flight."""
    return sum(b.rate_hz for b in blocks), rate_hz


def check_log_budget(probe: Probe, opts: PreflightOptions) -> Check:
    try:
        check_radio_budget(opts.blocks)
    except ValueError as exc:
        return Check("log budget", Status.NO_GO, str(exc))
    log_rate, _ = packets_per_s(opts.blocks, opts.rate_hz)
    total = log_rate + opts.rate_hz
    text = (f"{log_rate:.0f} log + {opts.rate_hz:.0f} setpoint packets/s = {total:.0f} of "
            f"{RADIO_BUDGET_PACKETS_PER_S:.0f}")
    if total > RADIO_BUDGET_PACKETS_PER_S:
        return Check("log budget", Status.NO_GO, text + ": lower the rate or the log periods")
    return Check("log budget", Status.GO, text)


def check_app(probe: Probe, opts: PreflightOptions) -> Check:
    if opts.mode != "onboard" or opts.controller != "ftsmc":
        return Check("app", Status.SKIPPED, "host mode: the ground station runs the controller")
    names = probe.param_names(APP_PARAM)
    if not names:
        return Check("app", Status.NO_GO, f"no {APP_PARAM} parameters: flash the app "
                                          "(`cfctl export-c`, then build and flash it)")
    return Check("app", Status.GO, f"{APP_PARAM} present ({len(names)} parameters)")


def check_supervisor(probe: Probe, opts: PreflightOptions) -> Check:
    info = probe.supervisor_info()
    bad = [name for bit, name in ((SUP_LOCKED, "locked (reboot it)"), (SUP_CRASHED, "crashed"),
                                  (SUP_TUMBLED, "tumbled")) if info & bit]
    if bad:
        return Check("supervisor", Status.NO_GO, f"{', '.join(bad)} (supervisor.info = {info:#06x})")
    state = "can fly" if info & SUP_CAN_FLY else "not armed yet"
    return Check("supervisor", Status.GO, f"{state} (supervisor.info = {info:#06x})")


CHECKS = (check_firmware, check_decks, check_battery, check_estimator, check_link,
          check_log_budget, check_app, check_supervisor)


def check_shared_radios(vehicles: Sequence[tuple[str, str]], rate_hz: float,
                        blocks: Sequence[LogBlock] = TELEMETRY_BLOCKS) -> Check:
    """The radio budget of a swarm: vehicles ``(name, uri)`` whose ``radio://`` URIs name one
    Crazyradio share its packets (cflib drives them all through that dongle, one packet at a
    time, switching channel and address as it goes), so their log and setpoint packets together
    must fit `RADIO_BUDGET_PACKETS_PER_S`. The no-go says how many radios the rate needs."""
    dongles: dict[str, list[tuple[str, str]]] = {}
    for name, uri in vehicles:
        scheme, _, rest = uri.partition("://")
        if scheme == "radio":
            dongle, _, path = rest.partition("?")[0].partition("/")
            dongles.setdefault(dongle, []).append((name, path.split("/")[0] or "80"))
    if not dongles:
        return Check("radio budget", Status.SKIPPED, "no vehicle on a Crazyradio")
    log_rate, setpoints = packets_per_s(blocks, rate_hz)
    each = log_rate + setpoints
    per_radio = max(int(RADIO_BUDGET_PACKETS_PER_S // each), 0)
    lines, ok = [], True
    for dongle, members in dongles.items():
        total = each * len(members)
        channels = sorted({ch for _, ch in members})
        text = (f"radio {dongle} (channel {', '.join(channels)}): {', '.join(n for n, _ in members)} "
                f"need {total:.0f} packets/s ({log_rate:.0f} log + {setpoints:.0f} setpoints each) "
                f"of {RADIO_BUDGET_PACKETS_PER_S:.0f}")
        if total > RADIO_BUDGET_PACKETS_PER_S:
            ok = False
            if per_radio:
                need = -(-len(members) // per_radio)
                text += f": {need} radios at {per_radio} vehicles each, or a lower rate or log periods"
            else:
                text += ": one vehicle alone exceeds a radio; lower the rate or the log periods"
        lines.append(text)
    return Check("radio budget", Status.GO if ok else Status.NO_GO, "; ".join(lines))


def run_checks(probe: Probe, opts: PreflightOptions | None = None) -> list[Check]:
    """Every check in order; a check that fails to run is a no-go naming the error."""
    opts = opts or PreflightOptions()
    out = []
    for check in CHECKS:
        name = check.__name__.removeprefix("check_").replace("_", " ")
        try:
            out.append(check(probe, opts))
        except Exception as exc:  # noqa: BLE001 - one broken check must not hide the others
            out.append(Check(name, Status.NO_GO, f"check failed: {type(exc).__name__}: {exc}"))
    return out


def go(checks: Sequence[Check]) -> bool:
    return all(c.status is not Status.NO_GO for c in checks)
