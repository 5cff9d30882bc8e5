"""The runner's safe-stop paths, driven in-process against the SITL."""

import numpy as np
import pytest

from cfcore.link.base import SUP_FLYING
from cfctl.controllers import load_controller_params, make_host_controller
from cfctl.flight import FlightOptions, FlightRunner, Outcome
from cfctl.flightlog import read_flight_log
from cfctl.link import open_link
from cfctl.mission import load_mission


@pytest.fixture(scope="module")
def controller_params():
    return load_controller_params("firmware_params/paper.yaml")


def _runner(tmp_path, controller_params, on_tick=None, uri="sitl://", options=None):
    link = open_link(uri)
    mission = load_mission("missions/paper_step.yaml")
    ctl = make_host_controller("ftsmc", controller_params)
    return link, FlightRunner(link, mission, tmp_path / "f.csv", options or FlightOptions(), ctl,
                              on_tick=on_tick)


def test_the_log_opens_with_the_vehicle_at_rest_before_arming(tmp_path, controller_params):
    """`FlightOptions.rest_s` of rows, motors off and not flying, before arming: the rest
    voltage `cfctl identify` reads a pack's charge from. Ctrl-C in it still ends in a stop."""
    def interrupt_late(snap):
        if snap.phase == "mission" and snap.mission_t_s > 1.0:
            raise KeyboardInterrupt

    link, runner = _runner(tmp_path, controller_params, interrupt_late, options=FlightOptions(rest_s=0.8))
    runner.run()
    link.close()
    log = read_flight_log(tmp_path / "f.csv")
    rest = log["phase"] == "preflight"
    t = log["t_s"]
    assert rest[:5].all() and t[rest][-1] - t[rest][0] == pytest.approx(0.8)
    assert (log["m1_cmd"][rest] == 0).all()
    assert not (log["supervisor_info"][rest].astype(int) & SUP_FLYING).any()
    v = log["vbat_v"][rest]
    v = v[np.isfinite(v)]  # pm.vbat comes with the status block, 10 Hz
    assert len(v) >= 0.5 * 0.8 * 100 and np.ptp(v) < 0.005  # at rest: no sag
    assert log.meta["outcome"] == "interrupted"

    def interrupt_at_rest(snap):
        if snap.phase == "preflight" and snap.t_s > 0.3:
            raise KeyboardInterrupt

    link, runner = _runner(tmp_path, controller_params, interrupt_at_rest)
    result = runner.run()
    link.close()
    log = read_flight_log(result.log_path)
    assert result.outcome is Outcome.INTERRUPTED and log.meta["stop_setpoints_sent"] >= 1
    assert set(log["phase"]) == {"preflight"} and log.meta["rows"] == len(log)


def test_keyboard_interrupt_in_flight_stops_the_motors(tmp_path, controller_params):
    def interrupt(snap):
        if snap.phase == "mission" and snap.mission_t_s > 6.0:
            raise KeyboardInterrupt

    link, runner = _runner(tmp_path, controller_params, interrupt)
    result = runner.run()
    assert result.outcome is Outcome.INTERRUPTED and result.exit_code == 130
    # the stop setpoint reached the firmware: the motors are off at once and the vehicle falls
    link.sleep_until(link.now() + 0.2)  # the motor block is logged at 10 Hz
    assert link.state().motor_cmd == (0, 0, 0, 0)
    link.sleep_until(link.now() + 3.0)
    s = link.state()
    assert s.z_m < 0.02 and not s.supervisor_info & SUP_FLYING
    log = read_flight_log(result.log_path)
    assert log.meta["outcome"] == "interrupted" and log.meta["stop_setpoints_sent"] >= 1
    assert log.meta["rows"] == len(log)
    link.close()


def test_telemetry_loss_is_a_link_loss(tmp_path, controller_params):
    link, runner = _runner(tmp_path, controller_params)
    real_health = link.health

    def stale():
        h = real_health()
        if runner.snapshot.mission_t_s > 3.0:
            return type(h)(telemetry_age_s=1.0)
        return h

    link.health = stale
    result = runner.run()
    assert result.outcome is Outcome.LINK_LOST and result.exit_code == 1
    assert "no telemetry" in result.reason and result.kind == "link_lost"
    link.sleep_until(link.now() + 0.2)  # the motor block is logged at 10 Hz
    assert link.state().motor_cmd == (0, 0, 0, 0)
    link.close()


def test_live_progress_holds_the_flown_mission_time_during_landing(tmp_path, controller_params):
    seen: dict[str, list[float]] = {}

    def record(snap):
        seen.setdefault(snap.phase, []).append(snap.mission_t_s)

    link, runner = _runner(tmp_path, controller_params, record)
    result = runner.run()
    link.close()
    assert result.outcome is Outcome.COMPLETED
    duration = runner.mission.duration_s
    assert set(seen["takeoff"]) == {0.0}
    assert seen["mission"][-1] == pytest.approx(duration)
    assert seen["landing"] and set(seen["landing"]) == {seen["mission"][-1]}


def test_a_take_off_the_landed_timeout_drops_is_sent_again(tmp_path, controller_params):
    """A second flight that takes off just as the first one's Landed state times out (3 s after
    it landed, into Reset: the high-level plan stopped, the motors held off) is sent its
    take-off again once it can fly, and flies; the sidecar counts the take-off sent again."""
    from sitl.firmware.supervisor import LANDED
    from tests.integration.test_stock_clients import HOP

    mission_path = tmp_path / "hop.yaml"
    mission_path.write_text(HOP)
    mission = load_mission(str(mission_path))
    resent = []
    for early in (0.07, 0.09, 0.11):  # the take-off this long before the timeout, less the arming
        link = open_link("sitl://?profile=ideal")
        first = FlightRunner(link, mission, tmp_path / "a.csv", FlightOptions(),
                             make_host_controller("ftsmc", controller_params)).run()
        sup = link.vehicle.supervisor
        landed_ms = [t for t, _, new in sup.transitions if new == LANDED][-1]
        left = (landed_ms + sup.landed_timeout_ms) / 1000.0 - link.now()
        second = FlightRunner(link, mission, tmp_path / "b.csv", FlightOptions(rest_s=left - early),
                              make_host_controller("ftsmc", controller_params)).run()
        link.close()
        assert first.outcome is Outcome.COMPLETED and second.outcome is Outcome.COMPLETED, second.reason
        resent.append(read_flight_log(second.log_path).meta["takeoffs_resent"])
    assert 1 in resent and set(resent) <= {0, 1}
