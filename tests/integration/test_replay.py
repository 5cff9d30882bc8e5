"""cfctl replay: a SITL-made flight re-flown exactly, real flights (a shipped Crăciun CF2.0 flight
and a CrazyPAD normal flight) re-flown to finite metrics within loose bounds, the JSON shape, and
bad input (exit 2, one line naming the file)."""

from __future__ import annotations

import csv
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from cfcore.errors import InputError
from cfctl.cli import main
from cfctl.flightlog import meta_path_for, read_flight_log
from cfctl.importers import import_logs
from cfctl.mission import parse_mission
from cfctl.replay import METRICS, fly_replay, plan_replay
from sitl.config import SitlConfig

DATA = Path(__file__).resolve().parents[2] / "data"
CRACIUN = DATA / "craciun-cf20-battery"
CRAZYPAD = DATA / "crazypad" / "data" / "motor_data" / "normal_flight" / "E9_log00"

SHORT = {"version": 1, "name": "short", "start": {"x": 0.0, "y": 0.0, "z": 0.4},
         "takeoff": {"height_m": 0.4, "duration_s": 1.0}, "landing": {"height_m": 0.0, "duration_s": 1.5},
         "geofence": {"z": [-0.5, 2.0]},  # the estimate dips below the ground at touch-down
         "segments": [{"kind": "step", "x": 0.2, "duration_s": 1.5}]}


@pytest.fixture(scope="module")
def sitl_log(tmp_path_factory) -> Path:
    """A short SITL flight: the firmware's PID on the mocap profile, no preflight."""
    d = tmp_path_factory.mktemp("sitl")
    (d / "short.yaml").write_text(yaml.safe_dump(SHORT))
    log = d / "short.csv"
    assert main(["fly", str(d / "short.yaml"), "--uri", "sitl://?profile=mocap&seed=5", "--mode", "onboard",
                 "--controller", "pid", "--no-live", "--skip-preflight", "--log", str(log)]) == 0
    return log


@pytest.fixture(scope="module")
def real_logs(tmp_path_factory) -> dict[str, Path]:
    """Crăciun flight 19 (18 s) and CrazyPAD normal_flight/E9_log00 (26 s), imported."""
    d = tmp_path_factory.mktemp("real")
    import_logs("craciun", [str(CRACIUN / "Planned_trajectories" / "Trajectories_19.csv"),
                            str(CRACIUN / "Real_path" / "Real_path_19.csv")], d)
    import_logs("usdlog", [str(CRAZYPAD)], d)
    logs = {p.stem: p for p in d.glob("*.csv")}
    return {"craciun": logs["craciun_19"], "crazypad": next(v for k, v in logs.items() if "E9_log00" in k)}


def test_a_sitl_made_flight_replays_exactly(sitl_log):
    rp = plan_replay(sitl_log)
    assert rp.sitl_made and rp.trajectory == "sitl plan"
    res = fly_replay(rp)
    assert res.metrics == {**dict.fromkeys(METRICS, 0.0), "low_voltage_time_error_s": None}
    real = read_flight_log(sitl_log)
    assert real.meta["rest_s"] > 0 and res.sim.meta["rest_s"] == real.meta["rest_s"]
    for col in ("t_s", "x_m", "z_m", "vbat_v", "m1_cmd"):  # the same flight, row for row (NaN: no
        np.testing.assert_array_equal(res.sim[col], real[col], err_msg=col)  # battery reading yet)


def test_a_sitl_made_flight_refuses_a_vehicle_file_it_would_ignore(sitl_log, capsys):
    """Its sidecar's options, every one of the vehicle it flew, would win over the file's."""
    twin = Path(__file__).resolve().parents[2] / "sitl" / "vehicles" / "crazypad_e9.yaml"
    assert main(["replay", str(sitl_log), "--vehicle", str(twin)]) == 2
    err = capsys.readouterr().err
    assert "SITL flight" in err and "--vehicle" in err and len(err.strip().splitlines()) == 1


def test_a_sitl_flight_with_fast_motor_logs_replays_with_its_own_log_blocks(tmp_path):
    (tmp_path / "short.yaml").write_text(yaml.safe_dump(SHORT))
    log = tmp_path / "fast.csv"
    assert main(["fly", str(tmp_path / "short.yaml"), "--uri", "sitl://?profile=mocap&seed=5", "--no-live",
                 "--skip-preflight", "--motor-log-hz", "100", "--log", str(log)]) == 0
    rp = plan_replay(log)
    assert {b.name: b.period_ms for b in rp.plan.telemetry}["status"] == 10
    res = fly_replay(rp)
    assert list(res.sim["m1_cmd"]) == list(read_flight_log(log)["m1_cmd"])  # the status block every 10 ms
    bad = yaml.safe_load(meta_path_for(log).read_text())
    bad["telemetry_ms"]["status"] = 30
    meta_path_for(log).write_text(yaml.safe_dump(bad))
    with pytest.raises(InputError, match="telemetry_ms.status"):
        plan_replay(log)
    bad = yaml.safe_load(meta_path_for(log).read_text())
    bad["telemetry_ms"]["status"], bad["rest_s"] = 10, -1.0
    meta_path_for(log).write_text(yaml.safe_dump(bad))
    with pytest.raises(InputError, match="rest_s"):
        plan_replay(log)


def test_a_craciun_flight_replays_within_loose_bounds(real_logs):
    rp = plan_replay(real_logs["craciun"])
    assert not rp.sitl_made and rp.trajectory == "setpoints"
    assert rp.plan.target.config.profile == "lps"
    assert rp.plan.mission.spec.segments[0].kind == "idle"  # ≈ 1 s on the ground, motors off
    assert abs(rp.t_motor_s - 1.01) < 1e-9  # the importer's motor start
    res = fly_replay(rp)
    m = res.metrics
    assert m["motor_rmse_pct"] is None  # the dataset has no motor commands
    assert m["low_voltage_time_error_s"] is None  # the flight stays above 3.2 V
    # loose: today's battery model sags less than the real pack (docs/replay.md)
    assert 0.0 < m["vbat_rmse_v"] < 0.5 and abs(m["vbat_end_error_v"]) < 0.5
    assert abs(m["sag_error_v"]) < 0.5
    assert 0.0 < m["position_rmse_m"] < 1.0


def test_a_crazypad_normal_flight_replays_within_loose_bounds(real_logs):
    rp = plan_replay(real_logs["crazypad"])
    assert rp.trajectory == "path" and rp.plan.target.config.profile == "mocap"
    kinds = [s.kind for s in rp.plan.mission.spec.segments]
    assert kinds.count("idle") == 2  # before the first take-off and between the two flights
    res = fly_replay(rp)
    m = res.metrics
    assert all(math.isfinite(m[k]) for k in METRICS if k != "low_voltage_time_error_s")
    assert 0.0 < m["vbat_rmse_v"] < 0.3 and abs(m["sag_error_v"]) < 0.3
    assert 0.0 < m["position_rmse_m"] < 0.3
    assert 0.0 < m["motor_rmse_pct"] < 20.0


def test_the_airframes_identified_vehicle_flies_its_motor_commands(real_logs, tmp_path):
    """E9_log00 is held out by crazypad_e9.yaml (identified on E9_log01): the real PWM after the
    battery compensation (this firmware's ``pwm.mX_pwm``) against the simulated ``motor.mX``; and
    `cfctl identify` reads the replay (its motors logged every 10 ms, as the real log's) as it reads
    the real flight: the same effective mass, motor lag and per-motor efficiencies."""
    from cfctl.identify import IdentifyOptions, identify

    vehicle = Path(__file__).resolve().parents[2] / "sitl" / "vehicles" / "crazypad_e9.yaml"
    replay = plan_replay(real_logs["crazypad"], vehicle=vehicle, log_path=tmp_path / "replay.csv")
    m = fly_replay(replay).metrics
    assert m["motor_rmse_pct"] < 3.0  # the target of docs/validation.md
    assert m["vbat_rmse_v"] < 0.1
    opts = IdentifyOptions(fit=("motor_eff", "mass", "tau"), bootstrap=20)
    real, twin = identify([real_logs["crazypad"]], opts), identify([tmp_path / "replay.csv"], opts)
    assert twin.parameters["mass"]["value"] == pytest.approx(real.parameters["mass"]["value"], rel=0.03)
    assert twin.parameters["tau"]["value"] == pytest.approx(real.parameters["tau"]["value"], abs=0.01)
    assert twin.motor_efficiency == pytest.approx(real.motor_efficiency, abs=0.02)


def test_json_is_flights_and_medians(sitl_log, capsys):
    assert main(["replay", str(sitl_log), str(sitl_log), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"flights", "summary"}
    assert [set(f) for f in out["flights"]] == [{"log", *METRICS}] * 2
    assert out["flights"][0]["log"] == str(sitl_log)
    assert set(out["summary"]) == set(METRICS) and out["summary"]["position_rmse_m"] == 0.0


def test_the_table_and_the_figures(sitl_log, tmp_path, capsys):
    pytest.importorskip("matplotlib")
    assert main(["replay", str(sitl_log), "--plot", str(tmp_path / "fig")]) == 0
    assert "median" in capsys.readouterr().out
    assert (tmp_path / "fig" / "short.replay.png").stat().st_size > 0
    assert (tmp_path / "fig" / "short.replay.csv").exists()


def _copy_without(src: Path, dst: Path, column: str, rows: int | None = None) -> Path:
    with open(src, newline="") as f:
        table = list(csv.reader(f))
    j = table[0].index(column)
    with open(dst, "w", newline="") as f:
        csv.writer(f).writerows([r[:j] + r[j + 1:] for r in table[: None if rows is None else rows + 1]])
    shutil.copy(meta_path_for(src), meta_path_for(dst))
    return dst


def test_a_log_without_voltage_has_null_voltage_metrics(real_logs, tmp_path):
    # the first take-off and the move of the CrazyPAD flight (motors start at ≈ 3 s)
    log = _copy_without(real_logs["crazypad"], tmp_path / "novbat.csv", "vbat_v", rows=800)
    m = fly_replay(plan_replay(log)).metrics
    assert all(m[k] is None for k in ("vbat_rmse_v", "vbat_end_error_v", "sag_error_v",
                                      "low_voltage_time_error_s"))
    assert math.isfinite(m["position_rmse_m"]) and math.isfinite(m["motor_rmse_pct"])


def _one_error_line(capsys, argv: list[str]) -> str:
    assert main(["replay", *argv]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and captured.out == "", captured.err
    return lines[0]


def test_bad_input_is_exit_2_naming_the_file(real_logs, sitl_log, tmp_path, capsys):
    missing = tmp_path / "missing.csv"
    assert f"{missing}: no such file" in _one_error_line(capsys, [str(missing)])
    other = tmp_path / "other.csv"
    other.write_text("time,value\n0,1\n")
    assert str(other) in _one_error_line(capsys, [str(other)])
    nopos = tmp_path / "nopos.csv"
    nopos.write_text("t_s,vbat_v\n0,4.0\n0.01,4.0\n")
    assert "not a cfctl flight log" in _one_error_line(capsys, [str(nopos)])
    ground = _copy_without(real_logs["crazypad"], tmp_path / "ground.csv", "ax_mps2", rows=100)
    assert f"{ground}: rows: no rows in flight" in _one_error_line(capsys, [str(ground)])
    vehicle = tmp_path / "no-such-vehicle.yaml"
    line = _one_error_line(capsys, [str(sitl_log), "--vehicle", str(vehicle)])
    assert str(vehicle) in line and "cannot read" in line
    # every log is checked before the first flight
    assert str(missing) in _one_error_line(capsys, [str(sitl_log), str(missing)])


def test_the_vehicle_file_goes_to_the_target(real_logs, tmp_path):
    vehicle = tmp_path / "heavy.yaml"
    vehicle.write_text(yaml.safe_dump({"version": 1, "name": "heavy", "source": "a heavier airframe",
                                       "parameters": {"mass": {"value": 0.033}}}))
    rp = plan_replay(real_logs["crazypad"], vehicle=vehicle)
    assert rp.plan.target.config.model.mass_kg == 0.033


def test_vbat0_is_the_rest_voltage_the_simulator_starts_from():
    from sitl.battery import Battery

    for v in (3.5, 3.811, 4.05):
        cfg = SitlConfig.from_options({"profile": "mocap", "vbat0": v})
        assert Battery(cfg.model).vbat == pytest.approx(v, abs=1e-12)
        assert cfg.options()["vbat0"] == v and cfg.options()["soc"] is None
    with pytest.raises(InputError, match="give one of them"):
        SitlConfig.from_options({"vbat0": 3.9, "soc": 0.5})
    with pytest.raises(InputError, match="out of range"):
        SitlConfig.from_options({"vbat0": 4.5})


def test_idle_stops_the_motors_only_on_the_ground():
    spec = {"version": 1, "name": "pause", "start": {"z": 0.0},
            "segments": [{"kind": "idle", "duration_s": 1.0},
                         {"kind": "takeoff", "height_m": 0.3, "duration_s": 1},
                         {"kind": "land", "height_m": 0.0, "duration_s": 1},
                         {"kind": "idle", "duration_s": 1}]}
    m = parse_mission(spec)
    assert m.idle_spans == ((0.0, 1.0), (3.0, 4.0)) and m.motors_off(0.5) and not m.motors_off(1.5)
    in_the_air = {**spec, "segments": spec["segments"][:2] + [{"kind": "idle", "duration_s": 1}]}
    with pytest.raises(InputError, match=r"segments\[2\].*on the ground"):
        parse_mission(in_the_air)
