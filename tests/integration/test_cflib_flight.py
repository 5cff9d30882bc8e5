"""Flights through unmodified cflib against `cfctl sitl serve`'s virtual Crazyflie (real physics)."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cfcore.link.base import SUP_CAN_FLY, SUP_FLYING, SUP_LOCKED
from cfctl.link.cflib_link import CflibLink
from sitl.server import CrtpServer
from tests.signals import default_signal_handling

pytest.importorskip("sitl.vehicle", reason="needs the real VirtualCrazyflie")

PAPER = Path(__file__).resolve().parents[2] / "firmware_params" / "paper.yaml"


@pytest.fixture
def server():
    with CrtpServer(port=0, uri_options="profile=ideal") as srv:
        yield srv


def _hold(link: CflibLink, seconds: float, send, rate_hz: float = 50.0) -> None:
    """Call ``send()`` at ``rate_hz`` for ``seconds`` on the link's clock."""
    t = link.now()
    end = t + seconds
    while t < end:
        send()
        t += 1.0 / rate_hz
        link.sleep_until(t)


def _wait(link: CflibLink, seconds: float) -> None:
    link.sleep_until(link.now() + seconds)


def _ready(link: CflibLink, timeout_s: float = 2.0) -> None:
    """Wait until the supervisor (auto-arming after boot) reports "can fly", read via cflib."""
    end = link.now() + timeout_s
    while not link.supervisor_info() & SUP_CAN_FLY:
        assert link.now() < end, "supervisor never reported can-fly"
        _wait(link, 0.02)


def test_position_setpoints_move_the_drone(server):
    with CflibLink(server.uris[0]) as link:
        _hold(link, 4.0, lambda: link.send_position(0.3, -0.2, 0.5, 0.0))
        s = link.state()
        assert (s.x_m, s.y_m, s.z_m) == pytest.approx((0.3, -0.2, 0.5), abs=0.1)
        assert s.supervisor_info & SUP_FLYING


def test_high_level_takeoff_and_land(server):
    with CflibLink(server.uris[0]) as link:
        _ready(link)
        link.takeoff(0.6, 1.5)
        _wait(link, 2.5)
        assert link.state().z_m == pytest.approx(0.6, abs=0.08)
        link.land(0.0, 1.5)
        _wait(link, 2.5)
        assert link.state().z_m < 0.08


def test_two_drones_fly_at_once():
    with CrtpServer(port=0, count=2, uri_options="profile=ideal") as srv:
        links = [CflibLink(uri) for uri in srv.uris]
        try:
            for link in links:
                _ready(link)
            for link, h in zip(links, (0.4, 0.8), strict=True):
                link.takeoff(h, 1.5)
            _wait(links[0], 2.5)
            z = [link.state().z_m for link in links]
            assert z == pytest.approx([0.4, 0.8], abs=0.08)
        finally:
            for link in links:
                link.close()


def test_watchdog_levels_then_locks(server):
    with CflibLink(server.uris[0]) as link:
        _hold(link, 2.5, lambda: link.send_position(0.0, 0.0, 0.5, 0.0))
        _hold(link, 0.25, lambda: link.send_position(1.5, 0.0, 0.5, 0.0))  # lean towards +x
        t_stop = link.now()
        link.sleep_until(t_stop + 0.3)  # < 0.5 s: still flying the last setpoint
        assert abs(link.state().pitch_rad) > math.radians(3)
        link.sleep_until(t_stop + 1.2)  # > 0.5 s: level-out, height kept, still flying
        s = link.state()
        assert abs(s.pitch_rad) < math.radians(2) and abs(s.roll_rad) < math.radians(2)
        assert s.z_m > 0.3
        info = link.supervisor_info()
        assert info & SUP_FLYING and not info & SUP_LOCKED
        link.sleep_until(t_stop + 2.4)  # > 2 s: motors off, locked
        info = link.supervisor_info()
        assert info & SUP_LOCKED and not info & SUP_CAN_FLY
        link.sleep_until(t_stop + 2.6)
        assert link.state().motor_cmd == (0, 0, 0, 0)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_cli_serve_until_signal(sig):
    proc = subprocess.Popen([sys.executable, "-m", "cfctl", "sitl", "serve", "--port", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"}, preexec_fn=default_signal_handling)
    try:
        uri = proc.stdout.readline().strip()
        assert uri.startswith("udp://127.0.0.1:")
        with CflibLink(uri) as link:
            assert link.state() is not None
        proc.send_signal(sig)
        assert proc.wait(5) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def _booted(vehicle, timeout_s: float = 2.0) -> None:
    """Let a fresh vehicle finish auto-arming, as one started with `cfctl sitl serve` long before."""
    end = time.monotonic() + timeout_s
    while not vehicle.supervisor.can_fly and time.monotonic() < end:
        time.sleep(0.02)
    time.sleep(0.3)


SHORT_HOVER = """\
version: 1
name: short_hover
description: take off, hold 1.5 s at 0.5 m, land
start: {x: 0.0, y: 0.0, z: 0.5, yaw: 0.0}
takeoff: {height_m: 0.5, duration_s: 1.0}
landing: {height_m: 0.0, duration_s: 1.0}
segments:
  - {kind: hold, duration_s: 1.5}
"""


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["host", "onboard"])
def test_cfctl_fly_over_udp(tmp_path, mode):
    """The whole ground station (runner, controllers, CflibLink) over cflib's UDP driver."""
    import csv

    from cfctl.cli import main
    from cfctl.controllers import load_controller_params
    from sitl.target import onboard_controller

    mission = tmp_path / "short_hover.yaml"
    mission.write_text(SHORT_HOVER)
    log = tmp_path / "flight.csv"
    oot = None
    if mode == "onboard":
        params = load_controller_params(PAPER)
        oot = lambda: onboard_controller(params.gains)  # noqa: E731
    # profile ideal: with the Flow-deck vehicle's radio (4 ms each way) cflib's TOC download
    # takes ≈ 4 s, too close to the 5 s connect timeout on a loaded machine
    with CrtpServer(port=0, oot_factory=oot, uri_options="profile=ideal") as srv:
        _booted(srv.vehicles[0])
        assert main(["fly", str(mission), "--uri", srv.uris[0], "--mode", mode, "--no-live",
                     "--log", str(log)]) == 0
    rows = list(csv.DictReader(log.open()))
    hold = [float(r["z_m"]) for r in rows if r["phase"] not in ("takeoff", "landing")]
    assert hold and all(abs(z - 0.5) < 0.1 for z in hold[len(hold) // 2:])
