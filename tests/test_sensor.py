"""The force/torque sensor model: delay, hold, bias, noise and low-pass, each by its defining property."""

from __future__ import annotations

import math

import numpy as np
import pytest

from defic_arm.errors import ConfigError
from defic_arm.sensor import ForceSensor, SensorSpec

DT = 1e-3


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
    with pytest.raises(ConfigError, match="sensor rate_hz=2000.0 exceeds the control rate 1000 Hz"):
        ForceSensor(SensorSpec(rate_hz=2000.0), DT)
