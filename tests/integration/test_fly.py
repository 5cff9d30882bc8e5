"""`cfctl fly` end to end in the SITL: the paper's step mission, both modes, safety and Ctrl-C."""

import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from cfctl.cli import main
from cfctl.flightlog import read_flight_log
from cfctl.mission import load_mission
from tests.signals import default_signal_handling

STEP_ENDS = (4.95, 9.95, 14.95, 19.95, 24.95)
"""Mission times just before each reference change of missions/paper_step.yaml (and its end)."""


def step_end_errors(log) -> list[float]:
    """Position error norm at the end of each step of the paper's step mission [m]."""
    mission = log.phase_mask("mission")
    t = log["t_s"][mission]
    t = t - t[0]
    err = np.sqrt((log["x_m"] - log["x_ref_m"]) ** 2 + (log["y_m"] - log["y_ref_m"]) ** 2
                  + (log["z_m"] - log["z_ref_m"]) ** 2)[mission]
    return [float(err[np.searchsorted(t, te)]) for te in STEP_ENDS]


def fly(tmp_path, *extra, mission="missions/paper_step.yaml", name="flight"):
    log = tmp_path / f"{name}.csv"
    code = main(["fly", mission, "--no-live", "--log", str(log), *extra])
    return code, read_flight_log(log)


@pytest.mark.parametrize("mode,controller,uri", [
    ("host", "ftsmc", "sitl://"), ("host", "pid", "sitl://"), ("onboard", "pid", "sitl://"),
    # the paper gains fly onboard at the 35° tilt limit of the Flow-deck vehicle (its estimate
    # reads ≈ 35°, docs/sim_to_real.md): the steps themselves are checked on the ideal vehicle
    ("onboard", "ftsmc", "sitl://?profile=ideal")])
def test_paper_step_mission_reaches_every_step(tmp_path, mode, controller, uri):
    code, log = fly(tmp_path, "--mode", mode, "--controller", controller, "--uri", uri,
                    name=f"{mode}_{controller}")
    assert code == 0, log.meta.get("reason")
    assert log.meta["outcome"] == "completed"
    errors = step_end_errors(log)
    assert max(errors) < 0.05, errors
    tilt = np.degrees(np.arccos(np.cos(log["roll_rad"]) * np.cos(log["pitch_rad"])))
    assert tilt.max() <= load_mission("missions/paper_step.yaml").spec.max_tilt_deg
    numeric = [c for c in log.columns if c != "phase"]
    mission = log.phase_mask("mission")
    for c in numeric:
        col = log[c][mission]
        assert not np.isinf(col).any(), c
    for c in ("x_m", "z_m", "x_ref_m", "cmd_thrust_n" if mode == "host" else "z_ref_m"):
        assert np.isfinite(log[c][mission]).all(), c
    # the flight starts and ends on the ground, around the mission
    phases = list(dict.fromkeys(log["phase"]))
    assert phases == ["preflight", "takeoff", "mission", "landing"]  # preflight: at rest, motors off
    assert log["z_m"][0] < 0.05 and log["z_m"][-1] < 0.05
    # the high-level commander's take-off really lifted the vehicle before the mission began
    takeoff = log.phase_mask("takeoff")
    assert log["z_m"][takeoff][-1] == pytest.approx(0.25, abs=0.03)


def test_host_ftsmc_logs_observer_and_surface(tmp_path):
    code, log = fly(tmp_path)
    assert code == 0
    for c in ("d1x_hat_mps2", "s1x", "cmd_thrust_n", "cmd_pitch_rad"):
        assert c in log
    hover = log.phase_mask("mission") & (log["t_s"] < log["t_s"][log.phase_mask("mission")][0] + 4.0)
    # the commanded thrust in a hover is the weight of the 29 g vehicle within the observer's help
    assert np.median(log["cmd_thrust_n"][hover]) == pytest.approx(0.029 * 9.81, rel=0.1)


def test_geofence_abort_stops_and_keeps_the_log(tmp_path):
    # a constant 6 m/s² push along +x, more than the PID's 20° tilt can hold, drives it out. On
    # the perfect estimate: the fence is checked on the estimate, and a Flow deck's loses the
    # vehicle at these speeds (its counts pass the outlier limit, and each sample after an outlier
    # carries the driver's doubled dt), so the estimate would never leave the fence
    uri = "sitl://?profile=ideal&disturbance=constant&dist_amp=6&dist_channels=x"
    code, log = fly(tmp_path, "--uri", uri,
                    "--controller", "pid", "--mode", "onboard", mission="missions/hover.yaml")
    assert code == 1
    assert log.meta["outcome"] == "aborted" and "geofence" in log.meta["reason"]
    assert log.meta["rows"] == len(log) > 10


def test_malformed_mission_is_one_line_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("version: 1\nname: x\nsegments:\n  - {kind: hold, duration_s: -2}\n")
    assert main(["fly", str(bad), "--no-live", "--log", str(tmp_path / "x.csv")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(bad) in err[0] and "segments[0].duration_s" in err[0]
    assert not (tmp_path / "x.csv").exists()


def test_ctrl_c_sends_stop_and_exits_130(tmp_path):
    log = tmp_path / "int.csv"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    # paced at half real time: the 31 s mission takes 62 s of wall time, so the interrupt lands
    # mid-flight even if this process is held up for a while on a busy machine. SIGINT is reset
    # to its default for the child: a test run started in the background of a non-interactive
    # shell ignores SIGINT, the child would inherit that, and Python keeps an ignored SIGINT
    # ignored (as any program should, under nohup and the like).
    proc = subprocess.Popen(
        [sys.executable, "-m", "cfctl", "fly", "missions/paper_step.yaml", "--no-live",
         "--uri", "sitl://?realtime=0.5", "--log", str(log)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, text=True,
        preexec_fn=default_signal_handling)
    deadline = time.monotonic() + 45
    rows = 0
    while time.monotonic() < deadline and proc.poll() is None:
        rows = log.read_text().count("\n") if log.exists() else 0
        if rows > 300:  # in the air, mid-mission
            break
        time.sleep(0.1)
    assert proc.poll() is None, f"the flight ended before the interrupt ({rows} rows seen)"
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    back = read_flight_log(log)
    assert back.meta["outcome"] == "interrupted"
    assert back.meta["rows"] == len(back) >= 300
    # every row is whole
    assert not math.isnan(back["t_s"][-1])
