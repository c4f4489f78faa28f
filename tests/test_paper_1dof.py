"""The paper's 1-DOF claims (NOTES section 4) on the rail, through the n-DOF code path that serves arms.

Tolerances: the control runs at 1 ms with a zero-order hold; time instants are known to one control step.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import free_acceleration, rail_experiment, run_rail

from defic_arm.analysis import summarize
from defic_arm.errors import SimulationDivergedError
from defic_arm.paper import TableI, closed_form

CF = closed_form()
P = TableI()


@pytest.fixture(scope="module")
def defic():
    return run_rail("defic")


@pytest.fixture(scope="module")
def defic_ad():
    return run_rail("defic_ad")


def test_defic_free_motion_acceleration_is_minus_f_des_over_m_hat(defic):
    a = free_acceleration(defic, 0.0, 0.7)
    assert CF.defic_acceleration == pytest.approx(1.0)
    np.testing.assert_allclose(a, 1.0, atol=1e-9)


def test_defic_reaches_the_wall_at_0748s_moving_at_0748ms(defic):
    s = summarize(defic)
    assert s.impact_time == pytest.approx(CF.defic_impact_time, abs=1.5e-3)
    assert s.impact_speed == pytest.approx(CF.defic_impact_speed, abs=2e-3)


def test_defic_ad_terminal_velocity_and_time_constant(defic_ad):
    v = defic_ad.v[:, 0]
    t = defic_ad.t
    # free motion: v(t) = v_T (1 - exp(-t / tau)), v_T = |f_des| / b_hat, tau = m_hat / b_hat
    v_T, tau = CF.ad_terminal_velocity, CF.ad_time_constant
    assert (v_T, tau) == (pytest.approx(0.2), pytest.approx(0.2))
    for ti in (0.1, 0.2, 0.5, 1.0, 1.5):
        k = round(ti / defic_ad.dt)
        assert v[k] == pytest.approx(v_T * (1 - math.exp(-t[k] / tau)), abs=2e-3 * v_T)


def test_defic_ad_reaches_the_wall_near_16s(defic_ad):
    # x(t) = v_T (t - tau (1 - exp(-t/tau))) = gap  ->  t ~ gap / v_T + tau
    v_T, tau = CF.ad_terminal_velocity, CF.ad_time_constant
    t_hit = CF.ad_impact_time
    assert t_hit == pytest.approx(P.gap / v_T + tau)  # exp(-8) is negligible
    s = summarize(defic_ad)
    assert s.impact_time == pytest.approx(t_hit, abs=2e-3)
    assert s.impact_speed == pytest.approx(v_T, rel=2e-3)


def test_defic_ad_peak_actuator_force_is_far_lower_than_defics(defic, defic_ad):
    peak_defic = np.abs(defic.tau).max()
    peak_ad = np.abs(defic_ad.tau).max()
    print(f"peak actuator force: DEFIC {peak_defic:.1f} N, DEFIC + active damping {peak_ad:.1f} N")
    assert peak_ad < 0.3 * peak_defic


def test_fic_force_ramps_as_5_plus_575t_in_free_motion():
    traj = rail_experiment("fic").simulator.run(0.2)
    np.testing.assert_allclose(traj.tau[:, 0], abs(P.f_des) + CF.fic_force_slope * traj.t, rtol=1e-12, atol=1e-9)


def test_fic_hits_the_wall_early_and_fast():
    with pytest.raises(SimulationDivergedError) as info:  # then it is thrown off the wall: see paper.py
        run_rail("fic")
    s = summarize(info.value.trajectory)
    assert CF.fic_impact_time == pytest.approx(0.236, abs=1e-3)
    assert s.impact_time == pytest.approx(CF.fic_impact_time, abs=1.5e-3)
    assert s.impact_speed == pytest.approx(CF.fic_impact_speed, rel=1e-2)
    assert s.impact_speed > 3.0


def test_fic_throws_itself_off_the_wall_by_integrating_the_impact_impulse():
    """FIC's integral takes in the impulse (1+e) m v_in of the impact: its actuator answers with K_I times it."""
    with pytest.raises(SimulationDivergedError) as info:
        run_rail("fic")
    traj = info.value.trajectory
    impulse = P.m_hat * (1 + P.restitution) * CF.fic_impact_speed
    assert -traj.tau[:, 0].min() == pytest.approx(P.K_I * impulse, rel=0.1)


def test_fic_with_kv_equal_ki_m_hat_is_defic_term_for_term(defic):
    fic_ad = run_rail("fic_ad", [f"controller.K_V={P.K_I * P.m_hat}"])
    np.testing.assert_allclose(fic_ad.tau, defic.tau, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(fic_ad.q, defic.q, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("law", ["defic", "defic_ad"])
def test_the_steady_contact_force_equals_f_des(law, defic, defic_ad):
    traj = {"defic": defic, "defic_ad": defic_ad}[law]
    tail = traj.t > 2.5
    np.testing.assert_allclose(traj.f_ext[tail, 0], P.f_des, atol=1e-3)
    assert summarize(traj).settling_time < 2.5


def test_integral_identity_5_holds_along_a_defic_run(defic):
    """S = int(f_des - f_ext) + m_hat xd obeys S' + K_I S = 0, (5): zero in free motion, back to zero after contact."""
    S = defic.states["z_force"][:, 0] + P.m_hat * defic.v[:, 0]
    free = defic.t < CF.defic_impact_time - 2e-3
    assert np.abs(S[free]).max() < 1e-9
    # discrete form: S[k+1] = (1 - K_I dt) S[k] + (impulse of f_ext over the step - dt f_ext[k])
    touching = (defic.f_normal[:-1] > 0) | (defic.f_normal[1:] > 0)
    apart = ~touching[:-1] & ~touching[1:]
    pred = (1 - P.K_I * defic.dt) * S[:-2]
    np.testing.assert_allclose(S[1:-1][apart], pred[apart], atol=1e-9)
    assert abs(S[-1]) < 1e-6


@pytest.mark.parametrize("mass_scale", [0.6, 1.6])
def test_a_wrong_nominal_mass_still_gives_the_nominal_acceleration(mass_scale):
    """DOB view (9): with m_hat != m, free-motion acceleration -> -f_des / m_hat at rate K_I m_hat / m."""
    traj = rail_experiment("defic", [f"nominal.mass_scale={mass_scale}"]).simulator.run(0.35)
    m_hat = P.m_hat * mass_scale
    a = free_acceleration(traj, 0.15, 0.3)
    np.testing.assert_allclose(a, -P.f_des / m_hat, rtol=2e-3)
    # and at the start it is the true plant's, not the nominal one's
    assert free_acceleration(traj, 0.0, 0.001)[0] == pytest.approx(-P.f_des / P.m_hat, rel=1e-6)


@pytest.mark.parametrize("f_w", [3.0, -2.0])
def test_a_constant_unmeasured_force_is_rejected_in_free_motion(f_w):
    traj = rail_experiment("defic", [f"disturbance.wrench=[{f_w}, 0.0, 0.0]"]).simulator.run(0.35)
    a = free_acceleration(traj, 0.1, 0.3)
    np.testing.assert_allclose(a, -P.f_des / P.m_hat, rtol=1e-3)
    assert free_acceleration(traj, 0.0, 0.001)[0] == pytest.approx((-P.f_des + f_w) / P.m_hat, rel=1e-6)


def test_the_auxiliary_input_rejects_a_disturbance_faster():
    """(7): the gain K_I + 1/gamma^2 speeds the convergence of S; the error after 20 ms shrinks accordingly."""
    errors = {}
    for law, extra in (("defic", []), ("defic_aux", ["controller.gamma=0.1"])):
        traj = rail_experiment(law, ["disturbance.wrench=[3.0, 0.0, 0.0]", *extra]).simulator.run(0.05)
        errors[law] = abs(free_acceleration(traj, 0.02, 0.021)[0] - 1.0)
    # K = 115 vs 215: error ~ exp(-K t) at t = 20 ms -> ratio ~ exp(-2)
    assert errors["defic_aux"] < 0.25 * errors["defic"]
