"""The studies rebuilt on the sweep: the lockstep bisection, the sensor map, the rail's mass map, the Panda's map."""

from __future__ import annotations

import numpy as np
import pytest

from defic_arm.sensor import SensorSpec
from defic_arm.studies.panda_stiffness_map import stiffness_map
from defic_arm.studies.rail_mass_map import bounces, linear_limit, mass_map
from defic_arm.studies.sensor_map import gain_map
from defic_arm.studies.sensor_stability import highest_stable_gain, highest_stable_gains


def test_the_lockstep_bisection_finds_each_sensors_limit_as_its_own_bisection_does():
    sensors = [SensorSpec(delay=5e-3), SensorSpec(rate_hz=250.0)]
    together = highest_stable_gains(sensors, steps=4, workers=2)
    for sensor, limit in zip(sensors, together, strict=True):
        alone = highest_stable_gain(sensor, steps=4)
        assert (limit.K_I, limit.K_I_unstable) == (alone.K_I, alone.K_I_unstable)
        assert [v.K_I for v in limit.runs] == [v.K_I for v in alone.runs]
        assert [v.max_error for v in limit.runs] == [v.max_error for v in alone.runs]


def test_the_sensor_map_edge_falls_with_the_delay_and_stays_under_the_sampled_linear_limit():
    result = gain_map("sensor.delay", [0.0, 0.005], [100.0, 200.0, 400.0, 800.0], workers=2)
    assert result.highest == (800.0, 200.0)
    for edge, theory in zip(result.highest, result.theory, strict=True):
        assert edge <= theory.sampled
    assert set(result.table.column("verdict").to_pylist()) <= {"stable", "unstable", "diverged"}
    assert result.figure().axes


def test_a_cart_heavier_than_its_model_bounces_ever_faster_where_the_linear_model_sees_no_instability():
    impacts = bounces(ratio=1.6, K_I=115.0, duration=6.5)
    speeds = [i.speed for i in impacts]
    print(
        "impact speeds at m / m_hat = 1.6:", [round(v, 3) for v in speeds], [round(i.actuator_force) for i in impacts]
    )
    assert speeds == pytest.approx([0.748, 1.129, 1.599], abs=2e-3)
    assert impacts[0].actuator_force == pytest.approx(-387.4, abs=0.5)
    assert linear_limit(1.6) == pytest.approx(618.5, abs=0.5) and linear_limit(1.0) > linear_limit(1.6)


def test_the_mass_map_settles_below_the_nominal_mass_and_not_above_it():
    result = mass_map([0.8, 1.6], [115.0], duration=3.0, workers=2)
    assert result.outcome(0.8, 115.0) == "settled" and result.outcome(1.6, 115.0) != "settled"
    assert result.simulated == (115.0, None)
    assert np.all(np.array(result.linear) > 500.0)
    assert result.figure().axes


def test_the_panda_settles_on_its_wall_at_a_moderate_gain_and_is_driven_into_its_limits_at_5000():
    result = stiffness_map([1e5], [50.0, 5000.0], workers=2)
    assert list(result.table.column("outcome_class").to_pylist()) == ["settled", "limit reached"]
    assert result.highest == (50.0,)
