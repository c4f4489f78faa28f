"""Force tracking: the desired force as a profile in time, and DEFIC's tracking transfer function.

Derived in :mod:`defic_arm.studies.tracking`: with the nominal model right, DEFIC's closed loop along the normal
is its target ``m_hat xdd = f_ext - f_des - b_n xd`` whatever ``f_des(t)``; against a compliant surface the
contact force answers ``G(s) = (c s + k) / (m s^2 + (b_n + c) s + k)`` in continuous time, and exactly
``H(e^{j w dt})`` of the sampled loop as simulated.
"""

from __future__ import annotations

import numpy as np
import pytest

from defic_arm.experiment import build
from defic_arm.scenario import load_scenario
from defic_arm.studies.rail_model import rail_loop, tracking_response
from defic_arm.studies.tracking import continuous, measure


@pytest.fixture(scope="module")
def rail_points():
    return measure(frequencies=(0.5, 2.0, 10.0, 18.3, 35.0))


def test_on_the_rail_the_measured_response_is_the_sampled_loops_to_1e_5(rail_points):
    """From 0.5 Hz to twice the cut-off K_I / 2 pi = 18.3 Hz, through the contact's resonance at 22.5 Hz."""
    for p in rail_points:
        print(
            f"{p.frequency:5.1f} Hz: |measured| {abs(p.measured):.5f}, |H| {abs(p.sampled):.5f}, "
            f"|G| {abs(p.continuous):.5f}"
        )
        assert abs(p.measured - p.sampled) < 1e-5 * abs(p.sampled)


def test_the_continuous_transfer_function_holds_below_the_cut_off_within_8_percent(rail_points):
    """G ignores the 1 ms sampling: within 0.1 % at 2 Hz, 1.5 % at 10 Hz, 8 % at the cut-off."""
    errors = {p.frequency: abs(p.magnitude_error) for p in rail_points}
    assert errors[0.5] < 1e-3 and errors[2.0] < 1e-3 and errors[10.0] < 0.015 and errors[18.3] < 0.08


def test_the_sampled_response_tends_to_g_as_the_control_period_shrinks():
    scenario = load_scenario("rail_tracking")
    errors = []
    for dt in (1e-3, 2.5e-4):
        ex = build(scenario.replace(simulation={"control_dt": dt, "physics_dt": dt / 5}))
        loop = rail_loop(ex)
        f = 10.0
        H = tracking_response(ex.controller.K_I, loop, 2 * np.pi * f)
        G = continuous(f, loop.mass_hat, loop.stiffness, loop.damping)
        errors.append(abs(H - G) / abs(G))
    assert errors[1] < errors[0] / 3  # first order in dt: a quarter of the step, about a quarter of the gap


def test_in_free_motion_the_target_loop_holds_for_any_profile():
    """S' + K_I S = 0 from S(0) = 0: m_hat xdd = -f_des(t) at every tick, for a ramp, within rounding."""
    scenario = load_scenario("rail_1dof").replace(
        task={"force": None, "profile": {"kind": "ramp", "start": 2.0, "end": 8.0, "t0": 0.1, "t1": 0.4}},
        simulation={"duration": 0.5},
    )
    traj = build(scenario).run()
    a = np.diff(traj.v[:, 0]) / traj.dt  # m/s^2
    f_des = traj.f_des[:-1, 0]  # along +x: -f(t)
    np.testing.assert_allclose(5.0 * a, -f_des, atol=1e-6)


def test_a_step_profile_settles_at_each_level_on_the_wall():
    scenario = load_scenario("rail_tracking").replace(
        task={"profile": {"kind": "steps", "initial": 5.0, "times": [0.5, 1.0], "values": [8.0, 3.0]}},
        simulation={"duration": 1.5},
    )
    traj = build(scenario).run()
    for t, level in ((0.49, 5.0), (0.99, 8.0), (1.49, 3.0)):
        k = round(t / traj.dt)
        assert traj.f_normal[k] == pytest.approx(level, abs=1e-3)
