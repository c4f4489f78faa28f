"""Scenarios: the shipped files, --set overrides, and every bad entry named before any run."""

from __future__ import annotations

import numpy as np
import pytest

from defic_arm.errors import ConfigError
from defic_arm.experiment import build
from defic_arm.scenario import Scenario, scenario_dir, shipped_scenario


@pytest.mark.parametrize("name", sorted(p.stem for p in scenario_dir().glob("*.toml")))
def test_every_shipped_scenario_builds(name):
    ex = build(Scenario.from_file(shipped_scenario(name)))
    assert ex.duration > 0 and ex.simulator.contact is not None


def test_rail_scenario_is_table_one():
    ex = build(Scenario.from_file(shipped_scenario("rail_1dof")))
    assert ex.controller.K_I == 115.0 and ex.controller.dt == 1e-3
    assert ex.controller.task.nominal_force() == 5.0
    tip = ex.plant.frame_position(ex.q0)
    np.testing.assert_allclose(ex.controller.task.surface.normal_at(tip), [-1.0, 0.0, 0.0])  # f_des = -5 N along x
    assert ex.simulator.contact.restitution == 0.597
    assert ex.simulator.contact.surface.signed_distance(tip) == pytest.approx(0.28)
    assert ex.simulator.apparent_mass == pytest.approx(5.0)
    assert ex.controller.limit is None and ex.controller.motion is None  # the paper's actuator and law


def test_overrides_parse_toml_values():
    sc = Scenario.from_file(
        shipped_scenario("rail_1dof"),
        ["controller.K_I=20", "controller.momentum=exact", "surface.direction=[1, 0, 0]", "simulation.duration=1e-1"],
    )
    assert sc.controller.K_I == 20
    assert sc.controller.momentum == "exact"
    assert sc.surface.direction == (1.0, 0.0, 0.0)
    assert sc.simulation.duration == 0.1


def test_a_typed_replace_checks_its_values_like_the_file():
    sc = Scenario.from_file(shipped_scenario("rail_1dof"))
    assert sc.replace(controller={"K_I": 80.0}).controller.K_I == 80.0
    assert sc.controller.K_I == 115.0  # frozen: the original is untouched
    with pytest.raises(ConfigError, match="controller.K_I must be >= 0"):
        sc.replace(controller={"K_I": -1.0})
    with pytest.raises(ConfigError, match=r"unknown key controller.KI \(did you mean 'K_I'"):
        sc.replace(controller={"KI": 1.0})


def test_the_defaults_of_a_section_are_the_api_own():
    """One source of defaults: the scenario's restitution is CompliantContact's, the sensor is SensorSpec."""
    from defic_arm.contact import CompliantContact
    from defic_arm.controllers.motion import MotionGains
    from defic_arm.sensor import SensorSpec

    sc = Scenario.from_dict({"robot": {"name": "panda"}})
    assert sc.surface.restitution == CompliantContact.restitution == 0.597
    assert sc.sensor == SensorSpec()
    assert sc.motion.gains == MotionGains()
    assert sc.simulation.torque_limit == "urdf"


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("controler.K_I=1", r"unknown section 'controler' \(did you mean 'controller'"),
        ("controller.KI=1", r"unknown key 'KI' \(did you mean 'K_I'"),
        ("K_I=1", "--set takes section.key=value"),
    ],
)
def test_bad_overrides_name_the_valid_choices(override, message):
    with pytest.raises(ConfigError, match=message):
        Scenario.from_file(shipped_scenario("rail_1dof"), [override])


def test_unknown_keys_in_a_file_are_named(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('[robot]\nname = "panda"\n[surface]\nstifness = 1.0\n')
    with pytest.raises(ConfigError, match=r"unknown key surface.stifness \(did you mean 'stiffness'"):
        Scenario.from_file(path)


def test_malformed_toml_is_reported(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text("[robot\nname=")
    with pytest.raises(ConfigError, match="is not valid TOML"):
        Scenario.from_file(path)


def test_robot_needs_a_name_or_a_urdf():
    with pytest.raises(ConfigError, match="exactly one of 'name'"):
        Scenario.from_dict({"robot": {}})


def test_a_desired_force_pulling_away_from_the_surface_is_refused():
    with pytest.raises(ConfigError, match="does not press on the surface"):
        build(Scenario.from_file(shipped_scenario("rail_1dof"), ["task.f_des=[5.0, 0.0, 0.0]", "task.force=5.0"]))


def test_a_tool_that_starts_inside_the_surface_is_refused():
    with pytest.raises(ConfigError, match="starts inside the surface"):
        build(
            Scenario.from_dict({"robot": {"name": "panda"}, "surface": {"point": [0.3, 0, 0.6], "normal": [0, 0, 1]}})
        )


def test_unknown_shipped_scenario_lists_them():
    with pytest.raises(ConfigError, match="no scenario 'panda_wal' \\(did you mean 'panda_wall'"):
        shipped_scenario("panda_wal")
