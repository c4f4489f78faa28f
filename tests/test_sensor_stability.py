"""The highest stable K_I of DEFIC on the rail against the sensor's delay, noise, filter and rate, and against theory.

Each limit is a geometric bisection of 8 steps over [20, 4000] (resolution 1.7 %) with the default criterion
(0.6 s runs from touching the wall; the force within 20 % of f_des over the last 0.2 s). Run with ``-s`` to see
the numbers.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from defic_arm.errors import ConfigError
from defic_arm.sensor import SensorSpec
from defic_arm.simulator import Simulator
from defic_arm.studies.sensor_stability import (
    StabilityCriterion,
    StabilityLimit,
    _experiment,
    highest_stable_gain,
    linear_step_response,
    spectral_radius,
)

IDEAL = SensorSpec()
RESOLUTION = (4000 / 20) ** (1 / 2**8)  # the search's bracket ratio at the end


@functools.cache
def limit(spec: SensorSpec) -> StabilityLimit:
    result = highest_stable_gain(spec)
    t = result.theory
    changed = {k: v for k, v in vars(spec).items() if v != getattr(IDEAL, k)} or "ideal"
    print(
        f"\n{changed}: K_I limit in [{result.K_I:.1f}, {result.K_I_unstable:.1f}]; theory: sampled {t.sampled:.1f}, "
        f"continuous {t.continuous:.1f}, pure delay {t.pure_delay}, no lift-off {t.no_lift_off:.1f}, noise {t.noise}"
    )
    return result


@pytest.mark.parametrize(
    ("spec", "K_I"),
    [(SensorSpec(delay=5e-3), 200.0), (SensorSpec(rate_hz=250.0), 400.0), (SensorSpec(cutoff_hz=50.0), 300.0)],
)
def test_the_linear_model_is_the_simulator_while_the_cart_stays_pressed(spec, K_I):
    """The theory's sampled model (substeps, hold, delay line, filter) reproduces the simulated contact force."""
    ex = _experiment(K_I)
    sim = Simulator(ex.plant, ex.controller, ex.simulator.contact, physics_dt=ex.simulator.physics_dt, sensor=spec)
    traj = sim.run(0.3, ex.q0)
    linear = linear_step_response(K_I, spec, 0.3)
    assert np.all(linear[1:] < 0)  # the cart never lifts off: the linear model holds
    np.testing.assert_allclose(traj.f_ext[:, 0], linear, atol=1e-6)


def test_an_ideal_sensor_is_limited_by_the_sampling_alone():
    """No sensor lag: the loop's own 1.5 dt lag and the wall set the limit, within 5 % of the sampled theory."""
    result = limit(IDEAL)
    assert result.theory.no_lift_off <= result.K_I <= result.theory.sampled
    assert result.K_I == pytest.approx(result.theory.sampled, rel=0.05)


def test_a_5ms_delay_lowers_the_limit_to_the_delay_theory():
    """pi / (2 tau_d) = 314 for 5 ms; the sampling's own 1.5 ms lag brings the measured limit to 0.7-0.8 of it."""
    ideal, delayed = limit(IDEAL), limit(SensorSpec(delay=5e-3))
    assert delayed.K_I_unstable < ideal.K_I / 3
    assert 0.7 <= delayed.K_I / delayed.theory.pure_delay <= 0.8
    assert delayed.K_I == pytest.approx(pure_delay_limit_with_sampling(5e-3), rel=0.05)
    assert 0.9 <= delayed.ratio_to_sampled <= 1.0


def pure_delay_limit_with_sampling(delay: float, dt: float = 1e-3) -> float:
    """``pi / (2 (tau_d + 1.5 dt))``: the delay plus the sampled controller's lag."""
    return math.pi / (2 * (delay + 1.5 * dt))


@pytest.mark.parametrize("delay", [2e-3, 10e-3])
def test_the_limit_follows_the_delay_theory_trend(delay):
    """K_I * (tau_d + 1.5 dt) stays near pi / 2 from 2 ms to 10 ms: the limit falls as 1 / (total delay)."""
    result = limit(SensorSpec(delay=delay))
    product = result.K_I * (delay + 1.5e-3)
    print(f"delay {delay * 1e3:g} ms: K_I (tau_d + 1.5 dt) = {product:.3f} (pi/2 = {math.pi / 2:.3f})")
    assert 0.9 * math.pi / 2 <= product <= math.pi / 2
    assert result.theory.no_lift_off <= result.K_I <= result.theory.sampled


def test_more_noise_lowers_the_limit_as_the_three_sigma_rule_predicts():
    """The band catches the noise the loop passes to the force: sigma 0.5 N and 1 N lower the limit well below
    the noiseless one, to where 3 standard deviations of the linear force error fill the band (within 10 %)."""
    quiet, noisy, noisier = limit(IDEAL), limit(SensorSpec(noise_std=0.5)), limit(SensorSpec(noise_std=1.0))
    assert quiet.K_I > noisy.K_I_unstable and noisy.K_I > noisier.K_I_unstable
    assert noisy.K_I < 0.5 * quiet.K_I
    for result in (noisy, noisier):
        assert result.K_I == pytest.approx(result.theory.noise, rel=0.1)
        assert result.theory.sampled == quiet.theory.sampled  # noise does not move the linear limit


def test_a_lower_cutoff_lowers_the_limit_by_lift_off_not_by_linear_instability():
    """50 Hz and 10 Hz filters lower the limit, but their small-signal limit stays near the ideal one: the
    step into the wall overshoots, the cart lifts off and bounces. The limit lies above the no-lift-off bound."""
    none, f50, f10 = limit(IDEAL), limit(SensorSpec(cutoff_hz=50.0)), limit(SensorSpec(cutoff_hz=10.0))
    assert none.K_I > f50.K_I_unstable and f50.K_I > f10.K_I_unstable
    assert f10.K_I < 0.6 * none.K_I
    for result in (f50, f10):
        assert result.theory.sampled > none.theory.sampled  # the filter does not destabilise the linear loop
        assert result.theory.no_lift_off <= result.K_I * RESOLUTION and result.K_I < result.theory.sampled


def test_a_slower_sensor_lowers_the_limit():
    """A 100 Hz sensor (a sample every 10 control ticks) cuts the limit by more than 3, into the theory's bounds."""
    result = limit(SensorSpec(rate_hz=100.0))
    assert result.K_I_unstable < limit(IDEAL).K_I / 3
    assert result.theory.no_lift_off <= result.K_I <= result.theory.sampled
    assert (
        spectral_radius(result.theory.sampled * 0.99, result.sensor)
        < 1.0
        < spectral_radius(result.theory.sampled * 1.01, result.sensor)
    )


def test_a_bracket_that_does_not_straddle_the_limit_is_refused():
    with pytest.raises(ConfigError, match="K_I=1000, the bracket's low end, is already unstable"):
        highest_stable_gain(SensorSpec(delay=5e-3), bracket=(1000.0, 4000.0))
    with pytest.raises(ConfigError, match="window=0.6 s must be shorter than duration=0.6 s"):
        StabilityCriterion(duration=0.6, window=0.6)
