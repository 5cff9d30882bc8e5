"""`cfctl identify` recovers the parameters of SITL-made flights, refuses what a log cannot tell,
and writes a vehicle file the SITL loads."""

from __future__ import annotations

import csv
import shutil

import pytest
import yaml

from cfcore.errors import InputError
from cfctl.cli import main
from cfctl.identify import IdentifyOptions, identify
from sitl.config import SitlConfig
from tests.sitl_hover_log import hover_rows, write_log

BASE = "sitl://?profile=ideal&fw_release=2025.02"
"""The CrazyPAD logs' firmware (≤ 2025.02 compensation) on the exact-state vehicle."""


@pytest.fixture(scope="module")
def flights(tmp_path_factory):
    d = tmp_path_factory.mktemp("identify")
    return {
        "eff": write_log(d / "eff.csv", hover_rows(f"{BASE}&motor_eff=1,1,0.9,1&mass=0.032", 10)),
        "damage": write_log(d / "damage.csv", hover_rows(f"{BASE}&prop_damage=3:0.1&mass=0.031", 10)),
        "damage2": write_log(d / "damage2.csv", hover_rows(f"{BASE}&prop_damage=3:0.1&mass=0.031&seed=2", 8,
                                                            height=0.4)),
    }


def test_recovers_efficiency_mass_and_tau(flights):
    r = identify([flights["eff"]], IdentifyOptions(bootstrap=100))
    true = [1.0, 1.0, 0.9, 1.0]
    mean = sum(true) / 4
    assert r.motor_efficiency == pytest.approx([e / mean for e in true], abs=0.005)
    assert r.flights[0]["weakest_motor"] == 3
    # hover fixes the mass over the thrust scale: with efficiencies normalised to mean 1 that is m/mean(e)
    assert r.parameters["mass"]["value"] == pytest.approx(0.032 / mean, rel=0.01)
    lo, hi = r.parameters["mass"]["ci95"]
    assert lo <= r.parameters["mass"]["value"] <= hi
    assert r.parameters["tau"]["value"] == pytest.approx(0.07, abs=0.006)  # the default motor lag


def test_damaged_propeller_is_ranked_lowest_and_its_loss_recovered(flights):
    r = identify([flights["damage"]], IdentifyOptions(bootstrap=50))
    e = r.motor_efficiency
    assert min(range(4), key=e.__getitem__) == 2
    assert e[2] / ((e[0] + e[1] + e[3]) / 3) == pytest.approx(0.9, abs=0.005)


def test_holdout_over_flights_predicts_the_hover_commands(flights):
    r = identify([flights["damage"], flights["damage2"]], IdentifyOptions(bootstrap=20))
    h = r.holdout
    assert h["folds"] == 2 and len(h["flights"]) == 2
    assert h["asymmetry_error_pct_rms"] < 0.5 < h["baseline_asymmetry_error_pct_rms"]
    assert h["cmd_error_pct_rms"] < 1.0


def _strip(src, dst, drop):
    with open(src) as fi, open(dst, "w", newline="") as fo:
        rows = list(csv.reader(fi))
        keep = [i for i, c in enumerate(rows[0]) if c not in drop]
        w = csv.writer(fo)
        for row in rows:
            w.writerow([row[i] for i in keep])
    return dst


def test_refuses_naming_the_parameter_and_the_missing_column(flights, tmp_path, capsys):
    no_motors = _strip(flights["eff"], tmp_path / "nomotors.csv",
                       {f"m{i}_{k}" for i in range(1, 5) for k in ("cmd", "pwm")})
    assert main(["identify", str(no_motors)]) == 2
    err = capsys.readouterr().err
    assert "m1_cmd" in err and "motor_eff" in err and "tau" in err
    no_vbat = _strip(flights["eff"], tmp_path / "novbat.csv", {"vbat_v"})
    assert main(["identify", str(no_vbat), "--fit", "r_int,capacity_mah"]) == 2
    err = capsys.readouterr().err
    assert "vbat_v" in err and "r_int" in err
    # the battery needs the rest before motor start: these logs start with the motors running
    assert main(["identify", str(flights["eff"]), "--fit", "r_int"]) == 2
    err = capsys.readouterr().err
    assert "r_int" in err and "before motor start" in err
    # by default that part is left out, saying why, and the motor terms are fitted
    assert main(["identify", str(flights["eff"]), "--json"]) == 0
    out = yaml.safe_load(capsys.readouterr().out)
    r_int = out["parameters"]["r_int"]
    assert r_int["value"] is None and "before motor start" in r_int["source"]
    assert out["parameters"]["mass"]["value"] > 0


BATTERY_TRUE = {"r_int": 0.26, "r1": 0.09, "tau1": 4.0}


@pytest.fixture(scope="module")
def battery_flights(tmp_path_factory):
    """Two SITL flights of a pack with known parameters, from rest, at two charges."""
    d = tmp_path_factory.mktemp("identify_battery")
    uri = BASE + "".join(f"&{k}={v}" for k, v in BATTERY_TRUE.items())
    return [write_log(d / f"b{k}.csv", hover_rows(f"{uri}&soc={soc}&seed={k}", 22, rest_s=1.0))
            for k, soc in enumerate((0.9, 0.55))]


def test_recovers_the_battery_of_sitl_flights(battery_flights, tmp_path, capsys):
    r = identify(battery_flights, IdentifyOptions(bootstrap=10))
    p = r.parameters
    assert p["r_int"]["value"] == pytest.approx(BATTERY_TRUE["r_int"], rel=0.05)
    assert p["r1"]["value"] == pytest.approx(BATTERY_TRUE["r1"], rel=0.2)
    assert p["tau1"]["value"] == pytest.approx(BATTERY_TRUE["tau1"], rel=0.3)
    for k in ("r_int", "r1", "tau1"):
        lo, hi = p[k]["ci95"]
        assert lo <= p[k]["value"] <= hi
    h = r.holdout["battery"]
    # one flight's charge range leaves γ loose, so predicting the other charge is rougher than the fit
    assert h["folds"] == 2 and h["vbat_rmse_v_median"] < 0.25 * h["baseline_vbat_rmse_v_median"]
    # the file identify writes flies that battery
    out = tmp_path / "pack.yaml"
    assert main(["identify", *map(str, battery_flights), "--out", str(out)]) == 0
    capsys.readouterr()
    m = SitlConfig.from_uri(f"sitl://?profile=ideal&vehicle={out}").model
    assert m.battery_r_int_ohm == pytest.approx(BATTERY_TRUE["r_int"], rel=0.05)


def test_battery_of_a_log_without_motors_needs_a_mass(battery_flights, tmp_path, capsys):
    path = _strip(battery_flights[0], tmp_path / "path_only.csv",
                  {f"m{i}_{k}" for i in range(1, 5) for k in ("cmd", "pwm")})
    assert main(["identify", str(path), "--fit", "r_int"]) == 2
    assert "--mass" in capsys.readouterr().err
    out = tmp_path / "path_only.yaml"
    assert main(["identify", str(path), "--fit", "r_int,r1", "--mass", "0.029", "--out", str(out), "--json"]) == 0
    fit = yaml.safe_load(capsys.readouterr().out)
    assert fit["parameters"]["mass"]["value"] == 0.029  # the mass the current was read at goes with the pack
    assert yaml.safe_load(out.read_text())["parameters"]["mass"]["value"] == 0.029
    # the thrust the path needed stands in for the motors' within a few per cent
    assert fit["parameters"]["r_int"]["value"] == pytest.approx(BATTERY_TRUE["r_int"], rel=0.15)


def test_vehicle_file_round_trip(flights, tmp_path, capsys):
    out = tmp_path / "twin.yaml"
    assert main(["identify", str(flights["eff"]), "--out", str(out), "--json"]) == 0
    fit = yaml.safe_load(capsys.readouterr().out)
    doc = yaml.safe_load(out.read_text())
    assert doc["version"] == 1 and doc["motor_efficiency"] == fit["motor_efficiency"]
    cfg = SitlConfig.from_uri(f"sitl://?profile=ideal&vehicle={out}")
    assert cfg.model.motor_efficiency == tuple(fit["motor_efficiency"])
    assert cfg.model.mass_kg == fit["parameters"]["mass"]["value"]
    assert cfg.model.motor_tau_s == fit["parameters"]["tau"]["value"]
    assert cfg.model.firmware_release == "2025.02"
    opts = cfg.options()
    assert opts["vehicle"] == str(out) and opts["mass"] == cfg.model.mass_kg  # the sidecar's record
    assert SitlConfig.from_uri(f"sitl://?profile=ideal&vehicle={out}&mass=0.04").model.mass_kg == 0.04
    # the twin flies the identified hover: its commands match the flight's within 1 %
    twin = identify([write_log(tmp_path / "twin.csv", hover_rows(f"sitl://?profile=ideal&vehicle={out}", 6))],
                    IdentifyOptions(bootstrap=10))
    assert twin.flights[0]["mean_cmd"] == pytest.approx(fit["flights"][0]["mean_cmd"], rel=0.01)


def test_an_interval_one_real_log_leaves_open_is_cut_at_the_plausible_range(tmp_path, capsys):
    """One 26 s CrazyPAD log bounds R0 but not R1 and τ1: their intervals end at the plausible
    range (`PLAUSIBLE`), say so in the source and on the terminal, and R0's stays its own."""
    from pathlib import Path

    from cfctl.identify_battery import PLAUSIBLE
    from cfctl.importers import import_logs

    src = Path(__file__).resolve().parents[2] / "data" / "crazypad" / "data" / "motor_data" / "normal_flight"
    import_logs("usdlog", [str(src / "E9_log00")], tmp_path)
    log = next(tmp_path.glob("*.csv"))
    p = identify([log], IdentifyOptions()).parameters
    for k in ("r1", "tau1"):
        assert p[k]["ci95"] == list(PLAUSIBLE[k]) and "leave it open" in p[k]["source"]
    lo, hi = p["r_int"]["ci95"]
    assert PLAUSIBLE["r_int"][0] < lo <= p["r_int"]["value"] <= hi < PLAUSIBLE["r_int"][1]
    assert "leave it open" not in p["r_int"]["source"]
    assert main(["identify", str(log)]) == 0
    printed = capsys.readouterr().out
    assert "tau1" in printed and "open: these logs do not bound it" in printed
    assert "open" not in next(line for line in printed.splitlines() if line.startswith("r_int"))


SHORT_HOVER = {"version": 1, "name": "short", "start": {"x": 0.0, "y": 0.0, "z": 0.0},
               "takeoff": {"height_m": 0.5, "duration_s": 1.5},
               "landing": {"height_m": 0.0, "duration_s": 1.5},
               "segments": [{"kind": "step", "z": z, "duration_s": s}
                            for z, s in ((0.6, 2.0), (0.4, 2.0), (0.5, 3.0))]}


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    """`cfctl fly` logs of a 32 g exact-state vehicle (symmetric 70 ms motor lag, today's firmware):
    the motor commands in the status block at 100 Hz and at the default 10 Hz."""
    d = tmp_path_factory.mktemp("flown")
    (d / "short.yaml").write_text(yaml.safe_dump(SHORT_HOVER))
    logs = {}
    for hz in ("100", "10"):
        logs[hz] = d / f"s{hz}.csv"
        assert main(["fly", str(d / "short.yaml"), "--uri", "sitl://?profile=ideal&mass=0.032", "--no-live",
                     "--motor-log-hz", hz, "--log", str(logs[hz])]) == 0
    return logs


def test_a_cfctl_flight_log_is_read_as_the_pwm_it_logs(flown):
    """Its m*_cmd are the firmware's motor.mX, the PWM after battery compensation (read through the
    compensation as commands, the mass came out 14 % heavy), and its phase changes log a tick twice."""
    r = identify([flown["100"]], IdentifyOptions(fit=("motor_eff", "mass", "tau"), bootstrap=50))
    assert r.parameters["mass"]["value"] == pytest.approx(0.032, rel=0.02)
    assert r.parameters["tau"]["value"] == pytest.approx(0.07, abs=0.01)
    assert any("PWM after battery compensation" in n for f in r.flights for n in f.get("notes", []))


def test_motor_commands_logged_at_10_hz_leave_the_lag_open(flown, capsys):
    r = identify([flown["10"]], IdentifyOptions(bootstrap=10))
    tau = r.parameters["tau"]
    assert tau["value"] is None and "100 ms" in tau["source"] and "50 Hz" in tau["source"]
    assert r.parameters["mass"]["value"] == pytest.approx(0.032, rel=0.02)  # hover means need no rate
    assert main(["identify", str(flown["10"]), "--fit", "tau"]) == 2
    err = capsys.readouterr().err
    assert "m1_cmd" in err and "100 ms" in err and "--motor-log-hz 100" in err


def test_the_battery_is_fitted_from_a_cfctl_flight_log(flown, tmp_path):
    """`cfctl fly` logs half a second at rest before arming, the rest voltage the fit starts the
    pack's charge from; without it (``--rest 0``) the log starts 0.1 s before motor start."""
    true_r0 = SitlConfig.from_uri("sitl://?profile=ideal").model.battery_r_int_ohm
    r = identify([flown["10"]], IdentifyOptions(fit=("r_int",)))
    assert r.parameters["r_int"]["value"] == pytest.approx(true_r0, rel=0.05)
    lo, hi = r.parameters["r_int"]["ci95"]
    assert lo < true_r0 < hi
    no_rest = tmp_path / "no_rest.csv"
    assert main(["fly", str(flown["10"].parent / "short.yaml"), "--uri", "sitl://?profile=ideal&mass=0.032",
                 "--no-live", "--rest", "0", "--log", str(no_rest)]) == 0
    with pytest.raises(InputError, match="before motor start"):
        identify([no_rest], IdentifyOptions(fit=("r_int",)))


def test_an_imported_log_says_what_its_motor_columns_hold(flown, tmp_path):
    """A log without m*_pwm, imported (its sidecar has a ``source``), is read as the PWM of
    firmware ≥ 2022.12, as the cfctl log it was made from is, with a note naming the option for an
    older firmware; ``motor_signal="command"`` reads it through the battery compensation."""
    src = flown["100"]
    log = tmp_path / "imported.csv"
    shutil.copy(src, log)
    meta = yaml.safe_load(src.with_suffix(".meta.yaml").read_text())
    meta = {k: v for k, v in meta.items() if k not in ("uri", "sitl")} | {"source": str(src)}
    log.with_suffix(".meta.yaml").write_text(yaml.safe_dump(meta))
    fit = ("motor_eff", "mass")
    as_pwm = identify([log], IdentifyOptions(fit=fit, bootstrap=10))
    assert as_pwm.parameters["mass"]["value"] == pytest.approx(0.032, rel=0.02)
    assert any("--motor-signal command" in n for n in as_pwm.flights[0]["notes"])
    as_commands = identify([log], IdentifyOptions(fit=fit, bootstrap=10, motor_signal="command"))
    assert as_commands.parameters["mass"]["value"] > 1.05 * 0.032  # read through the compensation
    with pytest.raises(InputError, match="--motor-signal"):
        identify([log], IdentifyOptions(fit=fit, motor_signal="mixer"))
