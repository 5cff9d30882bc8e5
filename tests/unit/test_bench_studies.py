"""The study scripts' own arithmetic (no flights): the tables README and docs quote from them."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

BENCH = Path(__file__).resolve().parents[2] / "bench"


def _module(name: str):
    sys.path.insert(0, str(BENCH))
    try:
        spec = importlib.util.spec_from_file_location(name, BENCH / f"{name}.py")
        mod = importlib.util.module_from_spec(spec)
        sys.modules.setdefault(spec.name, mod)
        spec.loader.exec_module(mod)
        return mod
    finally:
        sys.path.remove(str(BENCH))


def test_flight_settings_table_has_a_cell_per_profile_and_mode():
    fs = _module("flight_settings")
    rows = [{"setting": s, "profile": p, "mode": m, "outcome": "completed", "max_step_end_error_mm": 1.25,
             "max_tilt_deg": 15.4, "reason": ""} for s in fs.VARIANTS for p in ("ideal", "mocap")
            for m in fs.MODES]
    rows[1] = {**rows[1], "outcome": "aborted", "reason": "tilt 36.3° exceeds max_tilt_deg 35.0",
               "max_tilt_deg": 36.3, "max_step_end_error_mm": None}
    lines = fs.markdown(rows, ["ideal", "mocap"]).splitlines()
    assert lines[0] == "| setting | ideal host | ideal onboard | mocap host | mocap onboard |"
    assert len(lines) == 2 + len(fs.VARIANTS)
    assert lines[2] == "| shipped | 1.2 mm, 15.4° | aborted (tilt), 36.3° | 1.2 mm, 15.4° | 1.2 mm, 15.4° |"
    assert fs.cell({"outcome": "aborted", "reason": "geofence: x = -1.512 m outside [-1.5, 2.0]",
                    "max_tilt_deg": 32.4}) == "aborted (geofence), 32.4°"


def test_every_flight_setting_still_matches_the_shipped_file():
    fs = _module("flight_settings")
    for setting in fs.VARIANTS:
        fs.params_text(setting)  # raises when paper.yaml no longer has the line it replaces


def test_oscillation_peak_frequency_and_wobble():
    osc = _module("oscillation")
    t = np.arange(0.0, 25.0, 0.01)
    x = 0.02 * np.sin(2 * np.pi * 1.44 * t) + 0.1 * t / 25.0  # a 1.44 Hz wobble on a slow drift
    assert osc._peak_hz(t, x, 0.3, 10.0) == pytest.approx(1.44, abs=0.04)


def test_oscillation_tilt_is_the_true_body_axis_from_the_vertical():
    from cfctl.flightlog import FlightLog

    osc = _module("oscillation")
    t = np.arange(0.0, 10.0, 0.01)
    roll = 0.1 * np.sin(2 * np.pi * 2.0 * t)
    phase = np.where(t < 1.0, "takeoff", "mission")
    log = FlightLog("x.csv", {"t_s": t, "phase": phase, "roll_true_rad": roll,
                              "pitch_true_rad": np.full_like(t, 0.05)}, {})
    tilt = np.arccos(np.cos(roll) * np.cos(0.05))  # the body z axis from the vertical
    assert osc.max_true_tilt_deg(log) == pytest.approx(np.degrees(tilt.max()), rel=1e-12)
    assert 5.0 < osc.max_true_tilt_deg(log) < np.degrees(np.hypot(0.1, 0.05))
    wob = osc.hover_wobble(log)
    m = t >= 1.0
    expected = np.sqrt(np.mean(tilt[m] ** 2))
    assert wob["hover_tilt_rms_deg"] == pytest.approx(np.degrees(expected), rel=1e-9)
    assert wob["hover_roll_hz"] == pytest.approx(2.0, abs=0.1)


def test_calibration_loop_is_timed_and_converges():
    bf = _module("bench_fly")
    assert bf.calibration_loop() > 0.0  # and it reached its set point (it raises otherwise)
    assert set(bf.SPEED_FLOOR) == {"ideal", "flowdeck"} and bf.SPEED_FLOOR["flowdeck"] < bf.SPEED_FLOOR["ideal"]


def test_constant_power_current_is_the_table_current_at_the_supply_voltage_it_was_measured_at():
    vr = _module("voltage_residuals")
    from cfcore.battery import CURRENT_TABLE, BatteryParams
    from cfcore.units import newtons

    p = BatteryParams(r_int=0.2, r1=0.0)
    for k in (3, 6, 9):  # 17.3 g at 3.80 V, 41.7 g at 3.56 V, 57.9 g at 3.30 V
        thrust_g, i_table = CURRENT_TABLE[k]
        b = vr.ConstantPowerBattery(p, 1.0)
        # the open-circuit voltage that leaves the table's supply voltage at the terminals
        b.soc = vr.cb.soc_at_open_circuit_voltage(vr.SUPPLY_V[k] + 0.2 * i_table)
        v = b.update(0.01, newtons(thrust_g))
        assert v == pytest.approx(vr.SUPPLY_V[k], abs=2e-3)
        assert b.current_a == pytest.approx(i_table, rel=2e-3)
    # below that voltage the same thrust draws more than the table says
    b = vr.ConstantPowerBattery(p, 0.05)
    b.update(0.01, newtons(CURRENT_TABLE[6][0]))
    assert b.vbat < vr.SUPPLY_V[6] and b.current_a > CURRENT_TABLE[6][1] + 0.1


def test_the_real_motor_start_draws_a_pulse_the_table_current_does_not():
    vr = _module("voltage_residuals")
    bf = vr.bf
    pad = bf.load_crazypad(Path(__file__).resolve().parents[2] / "data" / "crazypad")
    c = vr.motor_start_currents(pad)
    assert len(c) == 2 * len(pad)  # a take-off and a second one after the landing, per log
    med = np.median(c, axis=0)
    t_ms = (np.arange(c.shape[1]) - 1) * 10
    peak = int(np.argmax(med))
    assert 20 <= t_ms[peak] <= 100 and med[peak] > 0.5  # docs/model.md §1.8: ≈ 1.2 A at 50 ms
    assert abs(float(np.median(med[t_ms >= 300]))) < 0.3  # gone within 0.3 s


def test_the_start_pulse_battery_is_the_model_without_a_pulse_and_adds_its_current_at_a_start():
    vr = _module("voltage_residuals")
    from cfcore.battery import Battery, BatteryParams

    p = BatteryParams()
    thrust = [0.0] * 5 + [0.3] * 40 + [0.0] * 5 + [0.3] * 10
    plain = Battery(p, 0.8)
    none, pulse = vr.StartPulseBattery(p, 0.8, 0.0, 0.1), vr.StartPulseBattery(p, 0.8, 1.0, 0.05)
    a = [plain.update(0.01, x) for x in thrust]
    assert [none.update(0.01, x) for x in thrust] == a
    c = [pulse.update(0.01, x) for x in thrust]
    for start in (5, 50):  # each start from rest: R0 · 1 A at once, then decaying
        step = p.r_int * 1.0 + (1 - np.exp(-0.01 / p.tau1)) * p.r1
        assert a[start] - c[start] == pytest.approx(step, rel=0.05)
    assert a[44] - c[44] < 0.01 * (a[5] - c[5]) + 5e-4  # 0.39 s = 8 τ later: the pulse is gone
