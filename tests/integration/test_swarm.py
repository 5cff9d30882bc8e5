"""Swarm missions: four vehicles on one in-process clock, the separation rule, a member lost,
Ctrl-C, the radio budget and the bad inputs that name their mission field."""

import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml
from test_fly import step_end_errors

from cfcore.separation import Ellipsoid, separation
from cfctl.cli import main
from cfctl.flightlog import read_flight_log
from cfctl.preflight import Status, check_shared_radios
from tests.signals import default_signal_handling

NAMES = ("cf1", "cf2", "cf3", "cf4")
OFFSETS = {"cf1": (-0.5, 0.5), "cf2": (0.5, 0.5), "cf3": (0.5, -0.5), "cf4": (-0.5, -0.5)}


def fly_swarm(tmp_path, mission, *extra, name="swarm"):
    out = tmp_path / name
    code = main(["fly", str(mission), "--no-live", "--log", str(out), *extra])
    meta = yaml.safe_load((out / "swarm.meta.yaml").read_text())
    return code, out, meta


def _true_min_separation(out, names, shape) -> float:
    """The smallest separation between the vehicles' true positions, row by row (one clock)."""
    logs = [read_flight_log(out / f"{n}.csv") for n in names]
    rows = min(len(log) for log in logs)
    pos = [np.column_stack([log[c][:rows] for c in ("x_true_m", "y_true_m", "z_true_m")]) for log in logs]
    return min(separation(a[k], b[k], shape)
               for i, a in enumerate(pos) for b in pos[i + 1:] for k in range(rows))


@pytest.fixture(scope="module")
def square(tmp_path_factory):
    """The four-vehicle step in its square, flown once for the tests that read it."""
    return fly_swarm(tmp_path_factory.mktemp("square"), "missions/swarm_step.yaml")


def test_four_vehicles_fly_the_step_in_a_square_each_within_the_single_vehicle_tolerance(square):
    code, out, meta = square
    assert code == 0, meta["reason"]
    assert meta["outcome"] == "completed" and meta["lockstep"] is True
    assert [v["name"] for v in meta["vehicles"]] == list(NAMES)
    seeds = set()
    for name in NAMES:
        log = read_flight_log(out / f"{name}.csv")
        assert log.meta["outcome"] == "completed"
        errors = step_end_errors(log)
        assert max(errors) < 0.05, (name, errors)  # tests/integration/test_fly.py's tolerance
        # its own place in the square, on the shared clock
        mission = log.phase_mask("mission")
        dx, dy = OFFSETS[name]
        assert log["x_ref_m"][mission][0] == pytest.approx(dx)
        assert log["y_ref_m"][mission][0] == pytest.approx(dy)
        assert log["x_true_m"][0] == pytest.approx(dx, abs=1e-6)  # it stood there before take-off
        seeds.add(log.meta["sitl"]["seed"])
    assert len(seeds) == 4
    logs = [read_flight_log(out / f"{n}.csv") for n in NAMES]
    assert all(np.array_equal(logs[0]["t_s"], log["t_s"]) for log in logs[1:])
    # the start gate: all four take off, start the mission and land on the same ticks
    assert all(list(logs[0]["phase"]) == list(log["phase"]) for log in logs[1:])
    # the square held its shape (1 m sides: separation 1.67): its estimates within 10 cm, and the
    # true positions, which a Flow deck's drift moves by more, far from touching
    assert meta["closest"]["separation"] > 1.5 and meta["closest_true"]["separation"] > 1.2
    assert (out / "swarm.csv").read_text().splitlines()[0].startswith("t_s,min_separation")


def test_report_of_a_swarm_directory_names_its_worst_vehicle_with_units(square, capsys):
    import json

    _, out, meta = square
    assert main(["report", str(out), "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    by_rmse = max(rep["vehicles"], key=lambda v: v["rmse_m"])
    assert rep["worst_vehicle"] == by_rmse["name"] and [v["name"] for v in rep["vehicles"]] == list(NAMES)
    assert rep["closest"]["pair"] == meta["closest"]["pair"]
    assert rep["closest"]["separation"] == pytest.approx(meta["closest"]["separation"])
    assert main(["report", str(out)]) == 0
    table = capsys.readouterr().out
    for header in ("max final [cm]", "RMSE [cm]", "max |e| [cm]"):
        assert header in table, table
    worst_row = next(line for line in table.splitlines() if "← worst" in line)
    assert by_rmse["name"] in worst_row and f"{100 * by_rmse['rmse_m']:.2f}" in worst_row


def test_the_same_swarm_flies_the_same_twice(tmp_path):
    _, a, _ = fly_swarm(tmp_path, "missions/swarm_conflict.yaml", name="a")
    _, b, _ = fly_swarm(tmp_path, "missions/swarm_conflict.yaml", name="b")
    for name in ("cf_a", "cf_b"):
        la, lb = read_flight_log(a / f"{name}.csv"), read_flight_log(b / f"{name}.csv")
        assert np.array_equal(la["x_m"], lb["x_m"]) and np.array_equal(la["y_true_m"], lb["y_true_m"])


def test_crossing_paths_end_by_the_separation_rule_with_no_overlap(tmp_path):
    code, out, meta = fly_swarm(tmp_path, "missions/swarm_conflict.yaml")
    assert code == 1
    assert meta["outcome"] == "aborted"
    assert [e["rule"] for e in meta["events"]] == ["separation"]
    assert meta["events"][0]["action"] == "hold"
    shape = Ellipsoid(*meta["separation"]["radii_m"])
    assert _true_min_separation(out, ("cf_a", "cf_b"), shape) >= 1.0
    for name in ("cf_a", "cf_b"):
        log = read_flight_log(out / f"{name}.csv")
        assert log.meta["kind"] == "separation"
        phases = list(dict.fromkeys(log["phase"]))
        assert phases == ["preflight", "takeoff", "mission", "hold", "landing"]
        assert log["z_true_m"][-1] < 0.05  # landed, not dropped: the last rows are the landing
        hold = log.phase_mask("hold")
        # held where the rule found it: it moved a few centimetres braking, not on to the crossing
        drift = math.hypot(log["x_true_m"][hold][-1] - log["x_true_m"][hold][0],
                           log["y_true_m"][hold][-1] - log["y_true_m"][hold][0])
        assert drift < 0.3, drift


def test_without_the_rule_the_paths_would_have_met(tmp_path):
    """The conflict is real: with a zero horizon and tiny ellipsoids the rule never fires and
    the two vehicles pass within centimetres of each other."""
    mission = yaml.safe_load(open("missions/swarm_conflict.yaml"))
    mission["separation"] = {"radii_m": [0.01, 0.01, 0.03], "horizon_s": 0.0, "action": "land"}
    path = tmp_path / "blind.yaml"
    path.write_text(yaml.safe_dump(mission))
    code, out, meta = fly_swarm(tmp_path, path)
    shape = Ellipsoid(0.3, 0.3, 0.9)
    assert _true_min_separation(out, ("cf_a", "cf_b"), shape) < 0.3


def test_one_link_lost_of_four_stops_it_and_lands_the_rest(tmp_path):
    mission = yaml.safe_load(open("missions/swarm_step.yaml"))
    path = tmp_path / "step.yaml"
    path.write_text(yaml.safe_dump(mission))
    uris = ["sitl://"] * 4
    # cf3's radio goes silent 8 s into the flight (firmware time): no packet either way
    uris[2] = "sitl://?radio_outage_s=8"
    code, out, meta = fly_swarm(tmp_path, path, *(a for u in uris for a in ("--uri", u)))
    assert code == 1
    assert meta["outcomes"]["cf3"]["outcome"] == "link_lost"
    assert [e["rule"] for e in meta["events"]][:1] == ["member_ended"]
    for name in ("cf1", "cf2", "cf4"):
        log = read_flight_log(out / f"{name}.csv")
        assert log.meta["kind"] == "swarm", log.meta["reason"]
        assert "cf3 ended its flight" in log.meta["reason"]
        assert log["phase"][-1] == "landing" and log["z_true_m"][-1] < 0.05
    lost = read_flight_log(out / "cf3.csv")
    assert lost["t_s"][-1] < 10.0  # its log ends where its telemetry did (plus the timeout)


def test_a_swarm_mission_without_uris_for_every_vehicle_or_with_a_shared_one_is_refused(tmp_path, capsys):
    code = main(["fly", "missions/swarm_step.yaml", "--no-live", "--log", str(tmp_path / "x"),
                 "--uri", "udp://127.0.0.1:19850"])
    assert code == 2
    assert "--uri" in capsys.readouterr().err
    uris = ["udp://127.0.0.1:19850", "udp://127.0.0.1:19851", "udp://127.0.0.1:19850",
            "udp://127.0.0.1:19853"]
    code = main(["fly", "missions/swarm_step.yaml", "--no-live", "--log", str(tmp_path / "y"),
                 *(a for u in uris for a in ("--uri", u))])
    err = capsys.readouterr().err
    assert code == 2 and "cf3 and cf1 have the same URI" in err


@pytest.mark.parametrize("change,field", [
    (lambda m: m["vehicles"][1].update(name="cf1"), "vehicles[1].name"),
    (lambda m: m["vehicles"][1].update(offset=[-0.4, 0.5, 0.0]), "vehicles[1].offset"),
    (lambda m: m["vehicles"][2].update(start=[-0.5, 0.7]), "vehicles[2].start"),
    (lambda m: m["vehicles"][3].update(slot=40), "vehicles[3].slot"),
    (lambda m: m["vehicles"].extend({"name": f"v{k}", "offset": [k % 3 - 1.0, 1.2 - k // 3 * 0.7, 0]}
                                    for k in range(14)), "vehicles"),
    (lambda m: m["vehicles"][0].update(uri="radio://0/80/2M/E7E7E7E701", slot=1), "vehicles[0]"),
    (lambda m: m["vehicles"][0].update(offset=[5.0, 0.0, 0.0]), "vehicles[0].offset"),
    (lambda m: m["vehicles"][0].update(name="../x"), "vehicles[0].name"),
    (lambda m: m["vehicles"][2].update(params="firmware_params/none.yaml"), "vehicles[2].params"),
])
def test_bad_swarm_missions_exit_2_naming_the_field(tmp_path, capsys, change, field):
    mission = yaml.safe_load(open("missions/swarm_step.yaml"))
    mission["geofence"] = {"x": [-3, 3], "y": [-3, 3], "z": [-0.1, 1.0]}
    change(mission)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(mission))
    code = main(["fly", str(path), "--no-live", "--log", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert f"{path}: {field}" in err, err
    assert not (tmp_path / "out").exists()


def test_the_radio_budget_counts_the_vehicles_sharing_a_dongle():
    # 3 log blocks (10 + 10 + 100 ms) = 210 packets/s, plus 100 setpoints/s: 310 per vehicle
    same = [(f"cf{k}", f"radio://0/80/2M/E7E7E7E70{k}") for k in range(1, 5)]
    check = check_shared_radios(same, 100.0)
    assert check.status is Status.NO_GO
    assert "1240 packets/s" in check.reason and "4 radios at 1 vehicles each" in check.reason
    check = check_shared_radios(same[:2], 40.0)  # 2 × 250 = 500 > 450
    assert check.status is Status.NO_GO and "2 radios" in check.reason
    spread = [(f"cf{k}", f"radio://{k - 1}/80/2M/E7E7E7E70{k}") for k in range(1, 5)]
    assert check_shared_radios(spread, 100.0).status is Status.GO
    assert check_shared_radios([("a", "udp://127.0.0.1:19850")], 100.0).status is Status.SKIPPED


def test_the_radio_budget_refuses_the_flight_before_any_radio_is_opened(tmp_path, capsys):
    uris = [f"radio://0/80/2M/E7E7E7E70{k}" for k in range(1, 5)]
    code = main(["fly", "missions/swarm_step.yaml", "--no-live", "--log", str(tmp_path / "r"),
                 *(a for u in uris for a in ("--uri", u))])
    err = capsys.readouterr().err
    assert code == 1
    assert "radio budget" in err and "4 radios" in err


@pytest.mark.parametrize("sig,code,outcome", [(signal.SIGINT, 130, "interrupted"),
                                               (signal.SIGTERM, 143, "terminated")])
def test_a_signal_stops_every_vehicle_and_closes_every_log(tmp_path, sig, code, outcome):
    out = tmp_path / "int"
    env = {**os.environ, "CFCTL_URI": "sitl://?realtime=1"}
    proc = subprocess.Popen([sys.executable, "-m", "cfctl", "fly", "missions/swarm_conflict.yaml",
                             "--no-live", "--log", str(out)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=default_signal_handling)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if (out / "cf_b.csv").exists() and len((out / "cf_b.csv").read_text().splitlines()) > 150:
            break
        time.sleep(0.1)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    meta = yaml.safe_load((out / "swarm.meta.yaml").read_text())
    assert meta["outcome"] == outcome
    for name in ("cf_a", "cf_b"):
        log = read_flight_log(out / f"{name}.csv")
        assert log.meta["outcome"] == outcome and log.meta["stop_setpoints_sent"] >= 1
        assert log.meta["rows"] == len(log)


def test_a_campaign_flies_a_swarm_mission_and_reports_its_worst_vehicle(capsys):
    code = main(["campaign", "missions/swarm_conflict.yaml", "--n", "2", "--seed", "4",
                 "--vary", "mass=0.027..0.031", "--workers", "1", "--json"])
    out = capsys.readouterr().out
    assert code in (0, 1), out
    import json

    summary = json.loads(out)
    ft = summary["controllers"]["ftsmc"]
    assert ft["aborted_by_reason"] == {"separation": 2}, ft
    assert {w["worst_vehicle"] for w in ft["worst"]} <= {"cf_a", "cf_b"}
    assert all(w["min_true_separation"] >= 1.0 for w in ft["worst"])


def test_a_swarm_campaign_flight_is_the_flight_its_rerun_command_flies(tmp_path, capsys, monkeypatch):
    import json

    main(["campaign", "missions/swarm_conflict.yaml", "--n", "1", "--seed", "4", "--index", "1",
          "--vary", "mass=0.027..0.031", "--workers", "1", "--json", "--log", str(tmp_path / "c.csv")])
    worst = json.loads(capsys.readouterr().out)["controllers"]["ftsmc"]["worst"][0]
    words = worst["rerun"]["fly"].split()
    assert words[0].startswith("CFCTL_URI=")
    monkeypatch.setenv("CFCTL_URI", words[0].split("=", 1)[1].strip("'"))
    log_at = words.index("--log")
    words[log_at + 1] = str(tmp_path / "again")
    assert main([*words[2:], "--no-live"]) == 1
    for name in ("cf_a", "cf_b"):
        a = read_flight_log(tmp_path / "c" / f"{name}.csv")
        b = read_flight_log(tmp_path / "again" / f"{name}.csv")
        assert np.array_equal(a["x_true_m"], b["x_true_m"])


@pytest.mark.parametrize("argv,field", [
    (["--formation", "missions/paper_step.yaml"], "--formation"),
    (["--formation", "missions/swarm_step.yaml", "--count", "2"], "--count"),
])
def test_serve_formation_bad_input_exits_2_before_binding(capsys, argv, field):
    code = main(["sitl", "serve", "--port", "0", *argv])
    err = capsys.readouterr().err
    assert code == 2 and f"{field}" in err and len(err.strip().splitlines()) == 1, err


def test_a_single_vehicle_mission_takes_one_uri(tmp_path, capsys):
    code = main(["fly", "missions/hover.yaml", "--no-live", "--log", str(tmp_path / "h.csv"),
                 "--uri", "sitl://", "--uri", "sitl://?seed=2"])
    err = capsys.readouterr().err
    assert code == 2 and "--uri" in err and "give --uri once" in err
    assert not (tmp_path / "h.csv").exists()
