import csv

import pytest
import yaml

from cfctl.flightlog import CORE_COLUMNS, FlightLogWriter, meta_path_for, read_flight_log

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
