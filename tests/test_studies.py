"""The properties a force-control study needs, each measured: windup, Q(s), disturbance rejection, mismatch,
joint friction, drift of the directions nothing commands."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import panda_experiment

from defic_arm.analysis import summarize
from defic_arm.errors import ConfigError
from defic_arm.studies.dob import frequency_response, step_rejection
from defic_arm.studies.mismatch import ki_sweep
from defic_arm.studies.windup import windup_run


def test_without_anti_windup_the_held_cart_overshoots_its_approach_speed():
    """Held against a 10 N actuator for 1 s, then released: the designed approach speed is |f_des|/b_hat = 0.2 m/s."""
    with_aw, without = windup_run(True), windup_run(False)
    print(
        f"z_F at release: {with_aw.z_force_at_release:.3f} vs {without.z_force_at_release:.3f} N s; "
        f"peak approach speed {with_aw.approach_speed_max:.3f} vs {without.approach_speed_max:.3f} m/s; "
        f"peak contact force {with_aw.summary.peak_contact_force:.0f} vs {without.summary.peak_contact_force:.0f} N"
    )
    assert without.z_force_at_release == pytest.approx(-5.0, abs=0.05)  # int(f_des) over the 1 s hold
    assert abs(with_aw.z_force_at_release) < 0.1
    assert with_aw.approach_speed_max == pytest.approx(0.2, rel=0.01)
    assert without.approach_speed_max > 2.5 * with_aw.approach_speed_max
    assert without.summary.peak_contact_force > 1.2 * with_aw.summary.peak_contact_force
    for run in (with_aw, without):  # both end on the wall at f_des
        assert abs(run.summary.final_force_error) < 1e-3
        assert np.abs(run.trajectory.tau).max() <= 10.0 + 1e-12


def test_measured_q_of_s_follows_k_i_over_s_plus_k_i():
    """(9): the actuator answers an unmeasured sinusoidal force with -Q(jw) f_w, Q = K_I / (s + K_I)."""
    points = frequency_response(115.0, [5.0, 20.0, 50.0, 115.0, 300.0])
    for p in points:
        print(
            f"w = {p.omega:6.1f} rad/s: |Q| {abs(p.measured):.4f} vs {abs(p.predicted):.4f} by (9), "
            f"{abs(p.predicted_sampled):.4f} sampled; phase error {p.phase_error_deg:+.2f} deg"
        )
    for p in points:
        tol = 0.035 if p.omega <= 115.0 else 0.06
        assert abs(p.magnitude_error) < tol
        # the 1 ms control adds about half a sample of lag, -w dt / 2, to the continuous-time Q
        lag = -np.degrees(p.omega * 1e-3 / 2)
        assert p.phase_error_deg == pytest.approx(lag, abs=1.0 + 0.1 * abs(lag))
        # and the loop as it is sampled (1 ms control, 0.2 ms physics) is predicted exactly
        assert abs(p.measured / p.predicted_sampled - 1) < 1e-4
    cutoff = next(p for p in points if p.omega == 115.0)
    assert abs(cutoff.measured) == pytest.approx(1 / np.sqrt(2), rel=0.035)  # -3 dB at w = K_I


def test_a_step_disturbance_is_rejected_in_a_time_proportional_to_one_over_k_i():
    """Pressing on the wall: the force error decays as exp(-K_I t), so the 2 % band is reached at ~ln(20)/K_I."""
    runs = [step_rejection(K) for K in (25.0, 50.0, 115.0, 230.0)]
    for r in runs:
        print(
            f"K_I = {r.K_I:5.0f}: recovery {r.recovery_time * 1e3:6.1f} ms, "
            f"K_I * recovery = {r.K_I * r.recovery_time:.2f}"
        )
        assert r.K_I * r.recovery_time == pytest.approx(np.log(20.0), rel=0.12)
        assert r.recovery_time == pytest.approx(r.predicted_recovery, rel=0.12)


def test_mismatched_masses_need_a_higher_k_i_and_a_simplified_nominal_model_still_settles():
    light = {p.K_I: p for p in ki_sweep("masses x0.7", [10.0, 50.0, 200.0])}
    errors = [abs(light[K].final_force_error) for K in (10.0, 50.0, 200.0)]
    print("masses x0.7, |final error| vs K_I = 10, 50, 200:", [round(e, 4) for e in errors])
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 0.02 * 10.0 and light[200.0].settling_time is not None
    for mismatch in ("diagonal inertia", "no Coriolis", "masses x1.4"):
        for p in ki_sweep(mismatch, [25.0, 100.0]):
            assert abs(p.final_force_error) < 0.02 * 10.0, (mismatch, p)
            assert p.settling_time is not None and p.settling_time < 1.0, (mismatch, p)


def test_a_damped_approach_and_the_motion_task_make_every_mismatch_harmless():
    """As shipped (0.1 m/s approach, motion subspace held), every mismatch settles within 1 s at K_I = 10 and 200."""
    for mismatch in ("masses x0.7", "payload 1 kg", "diagonal inertia"):
        for p in ki_sweep(mismatch, [10.0, 200.0], setting="shipped"):
            assert abs(p.final_force_error) < 1e-3 and p.settling_time is not None and p.settling_time < 1.0, p


def test_an_unmodelled_payload_bounds_the_usable_k_i():
    """A 1 kg payload the nominal model ignores: DEFIC settles at K_I = 25 but chatters on the wall at K_I = 100."""
    low, high = ki_sweep("payload 1 kg", [25.0, 100.0])
    print(
        f"payload 1 kg: K_I = 25 error {low.final_force_error:+.4f} N, settled at {low.settling_time} s; "
        f"K_I = 100 error {high.final_force_error:+.3f} N, settled: {high.settling_time}"
    )
    assert abs(low.final_force_error) < 0.2 and low.settling_time is not None
    assert high.settling_time is None
    assert high.contact_losses > 3 * low.contact_losses


def test_joint_friction_in_the_plant_is_rejected_at_steady_state():
    """Viscous 0.5 and Coulomb 1 N m on every Panda joint, unknown to the controller: the force still settles."""
    ex = panda_experiment(["disturbance.viscous=0.5", "disturbance.coulomb=1.0"], "defic_ad")
    s = summarize(ex.run())
    assert abs(s.final_force_error_rel) < 0.02 and s.settling_time is not None


def test_a_physics_step_too_large_for_the_coulomb_slope_is_refused():
    with pytest.raises(ConfigError, match="too large for the joint friction"):
        panda_experiment(["disturbance.coulomb=50.0"])


def test_the_motion_task_brings_every_joint_to_rest_where_pure_defic_drifts():
    """Pure DEFIC (17) has neither stiffness nor damping on the motions that keep the contact point still: on the
    wall the Panda keeps moving. With the motion task (tangent, orientation, posture inside the law) every joint
    speed falls below 1e-4 rad/s within 3 s, and the force still settles exactly."""
    paper = ["motion.enabled=false", 'task.approach_speed="none"', "simulation.duration=4.0"]
    pure = panda_experiment(paper, "defic").run()
    held = panda_experiment(["simulation.duration=4.0"], "defic").run()
    late = pure.t >= 3.0
    print(
        f"max joint speed after 3 s: {np.abs(pure.v[late]).max():.3g} rad/s pure, "
        f"{np.abs(held.v[late]).max():.3g} rad/s with the motion task"
    )
    assert np.abs(pure.v[late]).max() > 1e-2
    assert np.abs(held.v[late]).max() < 1e-4
    assert abs(summarize(held).final_force_error_rel) < 1e-4


def test_the_exact_momentum_shrinks_the_approach_residual_of_17_on_every_shipped_arm():
    from defic_arm.studies.momentum import compare

    rows = {(r.scenario, r.momentum): r for r in compare()}
    for name in {s for s, _ in rows}:
        paper, exact = rows[(name, "paper")].residual, rows[(name, "exact")].residual
        print(
            f"{name}: approach residual of (17) {paper.approach:.4f} (paper) vs {exact.approach:.4f} (exact) N m; "
            f"in contact {paper.contact:.4f} vs {exact.contact:.4f} N m"
        )
        assert exact.approach < 0.3 * paper.approach
