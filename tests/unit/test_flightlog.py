import csv

import numpy as np
import pytest
import yaml

from cfctl.flightlog import CORE_COLUMNS, FlightLogRecorder, FlightLogWriter, meta_path_for, read_flight_log

DESIGN_COLUMNS = ("t_s, x_m, y_m, z_m, vx_mps, vy_mps, vz_mps, roll_rad, pitch_rad, yaw_rad, "
                  "x_ref_m, y_ref_m, z_ref_m, yaw_ref_rad, cmd_roll_rad, cmd_pitch_rad, "
                  "cmd_yawrate_radps, cmd_thrust_n").split(", ")


def test_core_columns_hold_the_design_contract():
    assert set(DESIGN_COLUMNS) <= set(CORE_COLUMNS)


def test_every_row_is_on_disk_before_close(tmp_path):
    path = tmp_path / "f.csv"
    log = FlightLogWriter(path, extra_columns=["s1x"], meta={"uri": "sitl://"})
    for i in range(5):
        log.write({"t_s": i * 0.01, "phase": "mission", "x_m": 0.1 * i, "s1x": -i})
    # not closed yet: a reader (or a crash) sees all five rows and a "running" sidecar
    with path.open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 5 and rows[4]["s1x"] == "-4" and rows[4]["y_m"] == ""
    assert yaml.safe_load(meta_path_for(path).read_text())["outcome"] == "running"
    log.close("aborted", reason="geofence")
    meta = yaml.safe_load(meta_path_for(path).read_text())
    assert meta["outcome"] == "aborted" and meta["rows"] == 5 and meta["reason"] == "geofence"
    back = read_flight_log(path)
    assert len(back) == 5
    assert back["x_m"][3] == pytest.approx(0.3)
    assert back.phase_mask("mission").all()


def test_unknown_column_is_a_programming_error(tmp_path):
    log = FlightLogWriter(tmp_path / "f.csv")
    with pytest.raises(KeyError):
        log.write({"not_a_column": 1.0})
    log.close("error")


def test_numpy_scalars_are_written_as_plain_numbers(tmp_path):
    import numpy as np

    log = FlightLogWriter(tmp_path / "f.csv")
    log.write({"t_s": np.float64(0.25), "x_m": np.float32(1.5), "supervisor_info": np.int64(30)})
    log.close("completed")
    back = read_flight_log(tmp_path / "f.csv")
    assert back["t_s"][0] == 0.25 and back["x_m"][0] == 1.5 and back["supervisor_info"][0] == 30


def test_time_column_is_rounded_to_the_microsecond_and_other_values_stay_exact(tmp_path):
    path = tmp_path / "f.csv"
    log = FlightLogWriter(path)
    t_start, dt, x = 0.05, 0.01, 0.1 + 0.2  # x = 0.30000000000000004
    times = [t_start + k * dt for k in range(30)]  # as the runner's tick times
    assert repr(times[1]) == "0.060000000000000005"
    for t in times:
        log.write({"t_s": t, "x_m": x})
    log.write({"t_s": 1.0000004999, "x_m": x})
    log.close("completed")
    with path.open() as f:
        rows = list(csv.DictReader(f))
    assert [r["t_s"] for r in rows[:30]] == [f"{0.05 + k / 100:.2f}".rstrip("0") for k in range(30)]
    assert rows[1]["t_s"] == "0.06" and rows[-1]["t_s"] == "1.0"
    assert all(r["x_m"] == "0.30000000000000004" for r in rows)


def test_sidecar_records_the_installed_cflib_version(tmp_path):
    from importlib.metadata import version

    log = FlightLogWriter(tmp_path / "f.csv")
    log.close("completed")
    versions = yaml.safe_load(meta_path_for(tmp_path / "f.csv").read_text())["versions"]
    assert versions["cflib"] == version("cflib") != "unknown"


def _same_log(a, b) -> None:
    assert list(a.columns) == list(b.columns)
    for name in a.columns:
        x, y = a[name], b[name]
        assert x.dtype == y.dtype, name
        if x.dtype == object:
            assert list(x) == list(y), name
        else:
            assert np.array_equal(x, y, equal_nan=True), name
            assert np.array_equal(np.signbit(x), np.signbit(y)), name  # −0.0 stays −0.0


def test_the_memory_log_reads_as_the_csv_of_the_same_rows(tmp_path):
    """Every kind of cell the runner can hand over: exact floats, ±0, ±inf, NaN, ints, bools,
    numpy scalars, text that the csv module quotes, missing cells, tick times with float noise."""
    rows = [
        {"t_s": 0.29000000000000004, "phase": "takeoff", "x_m": 0.1 + 0.2, "y_m": -0.0,
         "z_m": float("inf"), "vx_mps": float("nan"), "supervisor_info": 7, "m1_cmd": True,
         "m2_cmd": np.float32(0.1), "m3_cmd": np.int64(65535), "vbat_v": np.float64(3.7),
         "d1x_hat_mps2": 1e-300},
        {"t_s": 1, "phase": 'a "quoted", phase\n', "x_m": -float("inf"), "roll_rad": 5e-324},
        {"t_s": float("nan"), "phase": "mission"},
    ]
    extra = ["d1x_hat_mps2", "s1x"]
    meta = {"mission": {"name": "m", "path": "m.yaml"}, "uri": "sitl://", "values": (1.5, 2)}
    with FlightLogWriter(tmp_path / "f.csv", extra_columns=extra, meta=meta) as w:
        for r in rows:
            w.write(r)
    with FlightLogRecorder(tmp_path / "f.csv", extra_columns=extra, meta=meta) as m:
        for r in rows:
            m.write(r)
    disk, memory = read_flight_log(tmp_path / "f.csv"), m.flight_log()
    _same_log(disk, memory)
    assert memory.meta["uri"] == disk.meta["uri"] and memory.meta["values"] == disk.meta["values"]
    assert memory.meta["outcome"] == disk.meta["outcome"] == "completed"
    assert memory.meta["rows"] == disk.meta["rows"] == 3
    with pytest.raises(KeyError):
        FlightLogRecorder(tmp_path / "g.csv").write({"no_such_column": 1.0})


def test_a_flight_kept_in_memory_is_the_flight_written_to_disk(tmp_path):
    from cfctl.controllers import load_controller_params, make_host_controller
    from cfctl.flight import FlightOptions, FlightRunner
    from cfctl.mission import load_mission
    from sitl.link import SitlLink

    params = load_controller_params("firmware_params/paper.yaml")
    mission = load_mission("missions/paper_step.yaml")
    logs = []
    for log_file in (True, False):
        link = SitlLink("sitl://?seed=2")
        res = FlightRunner(link, mission, tmp_path / "flight.csv", FlightOptions(),
                           make_host_controller("ftsmc", params), log_file=log_file).run()
        link.close()
        assert res.exit_code == 0
        logs.append(read_flight_log(res.log_path) if log_file else res.log)
    assert len(logs[0]) > 2000
    _same_log(*logs)
