"""A flight is a plan: the URI parsed once into a typed target, every rule across the inputs
checked in `plan_flight`, nothing parsed again on the way to the vehicle."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

import sitl.config
from cfcore.errors import InputError
from cfcore.link.registry import parse_target
from cfctl.controllers import load_controller_params
from cfctl.flight import Mode
from cfctl.mission import load_mission
from cfctl.session import plan_flight
from sitl.config import SitlConfig
from sitl.link import SitlLink

ROOT = Path(__file__).resolve().parents[2]
PARAMS = ROOT / "firmware_params" / "paper.yaml"


@pytest.fixture(scope="module")
def params():
    return load_controller_params(PARAMS)


def _mission(tmp_path: Path, **simulation) -> Path:
    spec = yaml.safe_load((ROOT / "missions" / "hover.yaml").read_text())
    if simulation:
        spec["simulation"] = simulation
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


def _count_configs(monkeypatch) -> list[int]:
    built = [0]
    original = SitlConfig.from_options.__func__

    def counted(cls, *args, **kwargs):
        built[0] += 1
        return original(cls, *args, **kwargs)

    monkeypatch.setattr(sitl.config.SitlConfig, "from_options", classmethod(counted))
    return built


def test_a_flight_builds_its_vehicle_once(tmp_path, monkeypatch, params):
    built = _count_configs(monkeypatch)
    plan = plan_flight(load_mission(_mission(tmp_path)), params, PARAMS, target="sitl://?seed=3",
                       log_path=tmp_path / "f.csv")
    link = plan.target.open()
    try:
        assert built[0] == 1
        assert link.uri == "sitl://?seed=3" and link.config is plan.target.config
    finally:
        link.close()


def test_the_missions_settings_go_into_the_vehicle_and_the_uri_wins(tmp_path, params):
    mission = load_mission(_mission(tmp_path, disturbance="paper",
                                    initial_state={"x": 0.5, "y": -0.5, "z": 0.0}))
    plan = plan_flight(mission, params, PARAMS, target="sitl://?x0=0.25", log_path=tmp_path / "f.csv")
    cfg = plan.target.config
    assert (cfg.disturbance, cfg.x0, cfg.y0) == ("paper", 0.25, -0.5)
    assert parse_target(plan.target.uri).config == cfg  # the recorded URI is the vehicle


def test_on_a_real_vehicle_the_simulation_settings_are_a_note(tmp_path, params):
    mission = load_mission(_mission(tmp_path, disturbance="paper"))
    plan = plan_flight(mission, params, PARAMS, target="radio://0/80/2M", log_path=tmp_path / "f.csv")
    assert not plan.target.simulated and "ignored on real hardware" in plan.notes[0]


def test_rules_across_the_inputs_name_the_file_or_option(tmp_path, params):
    with pytest.raises(InputError, match="simulation.initial_state"):
        plan_flight(load_mission(_mission(tmp_path, initial_state={"x": 0, "y": 0, "z": 0, "vx": 1})),
                    params, PARAMS, target="sitl://", log_path=tmp_path / "f.csv")
    with pytest.raises(InputError, match="--controller"):
        plan_flight(load_mission(_mission(tmp_path)), params, PARAMS, target="sitl://",
                    controller="lqr", log_path=tmp_path / "f.csv")
    for rest in (-0.1, float("nan"), 61.0):
        with pytest.raises(InputError, match="--rest"):
            plan_flight(load_mission(_mission(tmp_path)), params, PARAMS, target="sitl://", rest_s=rest,
                        log_path=tmp_path / "f.csv")
    with pytest.raises(InputError) as e:  # a mission's value out of the option's range names the mission
        plan_flight(load_mission(_mission(tmp_path, initial_state={"x": 500, "y": 0, "z": 0})),
                    params, PARAMS, target="sitl://", mode=Mode.HOST, log_path=tmp_path / "f.csv")
    assert e.value.source.endswith("m.yaml") and e.value.field == "simulation.initial_state.x"


def test_a_targets_options_are_typed_values_checked_as_the_uris(tmp_path):
    base = parse_target("sitl://?profile=ideal")
    t = base.with_options({"mass": 0.031, "seed": 7}, "--vary")
    assert t.config.model.mass_kg == 0.031 and t.config.seed == 7 and t.given("mass")
    assert parse_target(t.uri).config == t.config and parse_target(t.uri).uri == t.uri
    assert base.with_defaults({"seed": 9}, "m.yaml").config.seed == 9
    assert t.with_defaults({"seed": 9}, "m.yaml").config.seed == 7
    with pytest.raises(InputError) as e:
        base.with_options({"mass": 5.0}, "--vary")
    assert (e.value.source, e.value.field) == ("--vary", "mass")


def test_a_base_config_takes_the_uri_options_on_itself():
    # the URI's options act on the given base (the ideal one has the perfect estimate noise needs),
    # not first on the default Flow-deck profile
    link = SitlLink("sitl://?noise=1", config=SitlConfig())
    try:
        assert link.config.noise == 1.0 and link.config.estimator == "truth"
    finally:
        link.close()
