"""Swarm missions over cflib's UDP driver to `cfctl sitl serve --formation`: real-time links, the
separation rule on the estimates as they arrive. In a file of its own, so that the parallel run
gives these real-time flights a worker instead of queueing them behind the in-process ones."""

import signal
import subprocess
import sys

import pytest
from test_fly import step_end_errors
from test_swarm import NAMES, OFFSETS, fly_swarm

from cfctl.flightlog import read_flight_log
from tests.signals import default_signal_handling


def _served(mission: str):
    """`cfctl sitl serve --formation MISSION` on free ports (its URIs on stdout, one a line)."""
    return subprocess.Popen([sys.executable, "-m", "cfctl", "sitl", "serve", "--port", "0",
                             "--formation", mission, "--profile", "ideal"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=default_signal_handling)


@pytest.mark.slow
def test_four_vehicles_fly_the_step_over_cfctl_sitl_serve(tmp_path):
    """The same mission over cflib's UDP driver to `cfctl sitl serve --count 4 --formation …`:
    four real-time links, four runner threads, each step within the single-vehicle tolerance."""
    proc = _served("missions/swarm_step.yaml")
    try:
        uris = [proc.stdout.readline().strip() for _ in NAMES]
        assert all(u.startswith("udp://127.0.0.1:") for u in uris), uris
        code, out, meta = fly_swarm(tmp_path, "missions/swarm_step.yaml",
                                    *(a for u in uris for a in ("--uri", u)))
    finally:
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=30)
    assert code == 0, meta["reason"]
    assert meta["lockstep"] is False and [v["uri"] for v in meta["vehicles"]] == uris
    for name in NAMES:
        log = read_flight_log(out / f"{name}.csv")
        errors = step_end_errors(log)
        assert max(errors) < 0.05, (name, errors)
        mission = log.phase_mask("mission")
        assert log["x_m"][mission][0] == pytest.approx(OFFSETS[name][0], abs=0.05)
    assert meta["closest"]["separation"] > 1.5 and meta["closest_true"] is None



@pytest.mark.slow
def test_the_separation_rule_resolves_the_crossing_over_real_time_links(tmp_path):
    """Over links the rule looks at the estimates every 10 ms of wall time: the crossing ends
    held and landed, as in process."""
    proc = _served("missions/swarm_conflict.yaml")
    try:
        uris = [proc.stdout.readline().strip() for _ in range(2)]
        code, out, meta = fly_swarm(tmp_path, "missions/swarm_conflict.yaml",
                                    *(a for u in uris for a in ("--uri", u)))
    finally:
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=30)
    assert code == 1 and meta["outcome"] == "aborted", meta["reason"]
    assert [e["rule"] for e in meta["events"]] == ["separation"]
    assert meta["closest"]["separation"] > 1.0
    for name in ("cf_a", "cf_b"):
        log = read_flight_log(out / f"{name}.csv")
        assert log.meta["kind"] == "separation"
        assert list(dict.fromkeys(log["phase"])) == ["preflight", "takeoff", "mission", "hold", "landing"]
        assert log["z_m"][-1] < 0.05
