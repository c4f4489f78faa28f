"""The force/torque sensor model: delay, hold, bias, noise, low-pass and the tool's weight, each by its
defining property."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from defic_arm.errors import ConfigError
from defic_arm.experiment import build
from defic_arm.scenario import Scenario, shipped_scenario
from defic_arm.sensor import ForceSensor, SensorSpec

DT = 1e-3
G = np.array([0.0, 0.0, -9.81])  # [m/s^2] the default gravity


def _step_response(spec: SensorSpec, n: int = 10) -> np.ndarray:
    sensor = ForceSensor(spec, DT)
    return np.array([sensor.measure(np.ones(6))[0] for _ in range(n)])


def test_the_default_sensor_is_ideal():
    sensor = ForceSensor(SensorSpec(), DT)
    w = np.arange(6.0)
    assert sensor.measure(w) is w


def test_delay_shifts_by_whole_control_periods():
    np.testing.assert_array_equal(_step_response(SensorSpec(delay=3e-3), 6), [0, 0, 0, 1, 1, 1])


def test_low_pass_is_the_exact_first_order_discretisation():
    alpha = 1 - math.exp(-2 * math.pi * 50.0 * DT)
    y = _step_response(SensorSpec(cutoff_hz=50.0), 5)
    # the filter starts at the first reading, then y[k] = 1 (the step is present from the first sample)
    np.testing.assert_allclose(y, 1.0)
    sensor = ForceSensor(SensorSpec(cutoff_hz=50.0), DT)
    sensor.measure(np.zeros(6))
    out = [sensor.measure(np.ones(6))[0] for _ in range(4)]
    np.testing.assert_allclose(out, 1 - (1 - alpha) ** np.arange(1, 5))


def test_bias_and_seeded_noise():
    spec = SensorSpec(bias=(1.0, 0, 0, 0, 0, 0), noise_std=0.1, seed=3)
    a, b = _step_response(spec, 2000), _step_response(spec, 2000)
    np.testing.assert_array_equal(a, b)
    assert a.mean() == pytest.approx(2.0, abs=0.01)
    assert a.std() == pytest.approx(0.1, rel=0.1)


def test_a_slower_sensor_holds_its_sample():
    sensor = ForceSensor(SensorSpec(rate_hz=250.0), DT)
    out = [sensor.measure(np.full(6, float(k)))[0] for k in range(8)]
    assert out == [0, 0, 0, 0, 4, 4, 4, 4]


def test_a_sensor_faster_than_the_control_is_refused():
    with pytest.raises(ConfigError, match="sensor.rate_hz=2000.0 exceeds the control rate 1000 Hz"):
        ForceSensor(SensorSpec(rate_hz=2000.0), DT)


# ---------------------------------------------------------------------------------------------- the tool's weight
TOOL = {"tool_mass": 2.0, "tool_com": (0.03, -0.02, 0.12)}  # [kg], [m] in the sensor frame


def _rotations(n: int, seed: int = 11) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [pin.exp3(rng.normal(size=3) * 2.0) for _ in range(n)]


def _read(spec: SensorSpec, wrench: np.ndarray, R: np.ndarray) -> np.ndarray:
    """One reading of a fresh sensor."""
    return ForceSensor(spec, DT).measure(wrench, R)


def test_a_tool_in_free_air_reads_its_weight_pointing_down():
    """The weight pulls the sensor down: the reading's force is +m g, (0, 0, -9.81 m) N."""
    reading = _read(SensorSpec(tool_mass=2.0, compensate_tool=False), np.zeros(6), np.eye(3))
    np.testing.assert_allclose(reading, [0, 0, -19.62, 0, 0, 0], atol=1e-12)


def test_the_tool_weight_force_is_m_g_in_world_axes_whatever_the_orientation():
    spec = SensorSpec(**TOOL, compensate_tool=False)
    for R in _rotations(20):
        np.testing.assert_allclose(_read(spec, np.zeros(6), R)[:3], 2.0 * G, atol=1e-12)


def test_the_tool_weight_torque_turns_with_the_sensor():
    """Torque ``(R c) x (m g)``: horizontal, and turned by a turn of the sensor about the vertical."""
    spec = SensorSpec(**TOOL, compensate_tool=False)
    c = np.array(TOOL["tool_com"])
    for R in _rotations(20):
        torque = _read(spec, np.zeros(6), R)[3:]
        np.testing.assert_allclose(torque, np.cross(R @ c, 2.0 * G), atol=1e-12)
        assert abs(torque @ G) < 1e-12
        turn = pin.exp3(np.array([0.0, 0.0, 0.7]))
        np.testing.assert_allclose(_read(spec, np.zeros(6), turn @ R)[3:], turn @ torque, atol=1e-12)
    # a tool 0.1 m out along x, level: the weight twists the sensor about +y by 0.1 m * m g
    level = _read(SensorSpec(tool_mass=2.0, tool_com=(0.1, 0, 0), compensate_tool=False), np.zeros(6), np.eye(3))
    np.testing.assert_allclose(level[3:], [0, 0.1 * 19.62, 0], atol=1e-12)


def test_the_reading_is_the_contact_wrench_plus_the_tool_weight():
    spec = SensorSpec(**TOOL, compensate_tool=False)
    rng = np.random.default_rng(5)
    for R in _rotations(5):
        w = rng.normal(size=6) * 10
        tool = ForceSensor(spec, DT).tool_wrench(R)
        np.testing.assert_allclose(_read(spec, w, R), w + tool, atol=1e-12)


def test_compensation_with_the_true_tool_removes_it_exactly():
    spec = SensorSpec(**TOOL)  # compensate_tool defaults to on, with the true mass and centre
    rng = np.random.default_rng(6)
    for R in _rotations(10):
        w = rng.normal(size=6) * 10
        np.testing.assert_allclose(_read(spec, w, R), w, atol=1e-12)


def test_compensation_is_exact_through_delay_filter_and_hold_at_a_fixed_orientation():
    """At a constant orientation the tool's weight adds nothing to a delayed, held, filtered reading,
    from the first tick (the delay line starts with the tool hanging)."""
    imperfect = {"delay": 3e-3, "cutoff_hz": 30.0, "rate_hz": 500.0}
    with_tool, without = ForceSensor(SensorSpec(**TOOL, **imperfect), DT), ForceSensor(SensorSpec(**imperfect), DT)
    R = _rotations(1)[0]
    rng = np.random.default_rng(8)
    for _ in range(40):
        w = rng.normal(size=6)
        np.testing.assert_allclose(with_tool.measure(w, R), without.measure(w, R), atol=1e-12)


def test_a_wrong_mass_estimate_leaves_the_difference_of_weights():
    spec = SensorSpec(**TOOL, tool_mass_estimate=1.5)
    c = np.array(TOOL["tool_com"])
    w = np.arange(6.0)
    for R in _rotations(10):
        residual = _read(spec, w, R) - w
        np.testing.assert_allclose(residual[:3], (2.0 - 1.5) * G, atol=1e-12)
        np.testing.assert_allclose(residual[3:], np.cross(R @ c, (2.0 - 1.5) * G), atol=1e-12)


def test_a_wrong_centre_estimate_leaves_a_torque_only():
    spec = SensorSpec(**TOOL, tool_com_estimate=(0.0, 0.0, 0.10))
    error = np.array(TOOL["tool_com"]) - [0.0, 0.0, 0.10]
    for R in _rotations(10):
        residual = _read(spec, np.zeros(6), R)
        np.testing.assert_allclose(residual[:3], 0.0, atol=1e-12)
        np.testing.assert_allclose(residual[3:], np.cross(R @ error, 2.0 * G), atol=1e-12)


def test_a_turning_tool_behind_a_delay_leaves_a_torque_transient_only():
    """The weight is delayed with the reading, the compensation is not: while the sensor turns, the force
    still cancels (it does not depend on R) and the torque is off by the weight's turn over the delay."""
    sensor = ForceSensor(SensorSpec(**TOOL, delay=2e-3), DT)
    c = np.array(TOOL["tool_com"])
    Rs = [pin.exp3(np.array([0.0, 0.05 * k, 0.0])) for k in range(8)]
    for k, R in enumerate(Rs):
        residual = sensor.measure(np.zeros(6), R)
        before = Rs[max(k - 2, 0)]
        np.testing.assert_allclose(residual[:3], 0.0, atol=1e-12)
        np.testing.assert_allclose(residual[3:], np.cross((before - R) @ c, 2.0 * G), atol=1e-12)


def test_a_tool_makes_the_sensor_non_ideal_and_nothing_else_does_by_default():
    assert SensorSpec().is_ideal and SensorSpec(tool_mass_estimate=0.0).is_ideal
    assert not SensorSpec(tool_mass=1.0).is_ideal
    assert not SensorSpec(tool_mass_estimate=1.0).is_ideal  # it subtracts a tool that is not there


@pytest.mark.parametrize(
    ("settings", "message"),
    [
        ({"tool_mass": -1.0}, "sensor.tool_mass must be >= 0, got -1.0"),
        ({"tool_mass": 1.0, "tool_mass_estimate": -0.5}, "sensor.tool_mass_estimate must be >= 0"),
        ({"tool_com": (0.0, 0.1)}, "sensor.tool_com must have 3 entries"),
        ({"gravity": (0.0, 0.0, float("nan"))}, "sensor.gravity must be finite"),
        ({"bias": True}, "sensor.bias must be a number or 6 numbers, got True"),
        ({"seed": -1}, "sensor.seed must be a whole number >= 0"),
        ({"delay": 1e300}, r"sensor.delay=1e\+300 s is beyond any force sensor"),
    ],
)
def test_bad_tool_settings_are_named(settings, message):
    with pytest.raises(ConfigError, match=message):
        SensorSpec(**settings)  # the spec checks itself: a bad value never reaches a sensor


def test_the_scenario_sensor_keys_reach_the_sensor():
    ex = build(
        Scenario.from_file(
            shipped_scenario("rail_1dof"),
            [
                "sensor.tool_mass=1.5",
                "sensor.tool_com=[0, 0, 0.1]",
                "sensor.gravity=[0, 0, -9.8]",
                "sensor.compensate_tool=false",
                "sensor.tool_mass_estimate=1.2",
                "sensor.tool_com_estimate=[0, 0, 0.09]",
            ],
        )
    )
    spec = ex.simulator.sensor.spec
    assert (spec.tool_mass, spec.tool_com, spec.gravity) == (1.5, (0.0, 0.0, 0.1), (0.0, 0.0, -9.8))
    assert (spec.compensate_tool, spec.tool_mass_estimate, spec.tool_com_estimate) == (False, 1.2, (0.0, 0.0, 0.09))
    assert spec.estimated_tool_mass == 0.0  # compensation off


@pytest.mark.parametrize(
    ("settings", "extra_push"),
    [
        (["sensor.compensate_tool=false"], 1.0 * 9.81),  # the reading's -m g looks like less push: it pushes harder
        (["sensor.tool_mass_estimate=0.5"], 0.5 * 9.81),  # half the weight left over
        (["sensor.tool_com=[0.02, 0.01, 0.05]"], 0.0),  # compensated: the table feels f_des
    ],
)
def test_on_a_table_an_uncompensated_tool_weight_adds_to_the_push(settings, extra_push):
    """UR5 pressing 10 N on a table (normal +z) with a 1 kg tool: the law drives the *reading* to f_des, so the
    table pushes back with f_des plus what is left of the tool's weight in the reading."""
    ex = build(
        Scenario.from_file(
            shipped_scenario("ur5_table"), ["simulation.duration=1.5", "sensor.tool_mass=1.0", *settings]
        )
    )
    traj = ex.run()
    normal_force = traj.f_normal[traj.t > 1.3]
    print(f"{settings}: table force {normal_force.mean():.4f} N, expected {10.0 + extra_push:.4f} N")
    assert normal_force.mean() == pytest.approx(10.0 + extra_push, abs=0.01)
