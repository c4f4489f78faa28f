"""On the Panda: the closed loop (17) with the exact and the paper's momentum, energy, settling on the wall."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import panda_experiment

from defic_arm.analysis import closed_loop_residual, summarize, workless_torques

K_I = 50.0  # panda_wall.toml
FREE_FLIGHT = [
    "surface.enabled=false",
    "task.f_des=[5.0, 0.0, 0.0]",
    "simulation.duration=0.3",
    "simulation.physics_dt=1e-4",
]


def _residuals(momentum: str, control_dt: float = 1e-3):
    ex = panda_experiment([*FREE_FLIGHT, f'controller.momentum="{momentum}"', f"simulation.control_dt={control_dt}"])
    traj = ex.run()
    r = closed_loop_residual(ex.plant, traj)
    w = workless_torques(ex.plant, traj)
    return traj, r, w


@pytest.fixture(scope="module")
def exact():
    return _residuals("exact")


@pytest.fixture(scope="module")
def paper():
    return _residuals("paper")


def test_exact_momentum_keeps_the_residual_of_17_at_discretisation_level(exact):
    traj, r, w = exact
    _, r_half, _ = _residuals("exact", 5e-4)
    res, res_half, work = (np.linalg.norm(x, axis=1).max() for x in (r, r_half, w))
    print(
        f"exact momentum: max |residual of (17)| = {res:.4f} N m at 1 ms, {res_half:.4f} at 0.5 ms; "
        f"max |workless torque| = {work:.3f} N m; max |qd| = {np.abs(traj.v).max():.2f} rad/s"
    )
    assert np.abs(traj.v).max() > 3.0  # the arm really moves
    assert res < 0.01 * work
    assert res_half == pytest.approx(res / 2, rel=0.2)  # first order in the control period


def test_paper_momentum_carries_the_workless_residual_through_q_of_s(paper):
    """With 1/2 Mdot qd, S' + K_I S = 1/2 (C^T - C) qd: the residual is minus that torque through Q(s)."""
    traj, r, w = paper
    filtered = np.zeros_like(w)
    dt = traj.dt
    for k in range(len(w) - 1):
        filtered[k + 1] = filtered[k] + dt * K_I * (w[k] - filtered[k])
    res, work, mismatch = (np.linalg.norm(x, axis=1).max() for x in (r, w, r + filtered))
    print(
        f"paper momentum: max |residual of (17)| = {res:.3f} N m, max |workless torque| = {work:.3f} N m, "
        f"max |residual + Q(s) workless| = {mismatch:.4f} N m"
    )
    assert res > 0.5 * work > 0.5
    assert mismatch < 0.02 * res


def test_the_two_momentum_forms_move_the_arm_differently(exact, paper):
    assert np.abs(exact[0].q[-1] - paper[0].q[-1]).max() > 1e-3


def _energy_drift(physics_dt: float) -> tuple[float, float]:
    ex = panda_experiment(
        [
            "surface.enabled=false",
            "task.f_des=[0.0, 0.0, 0.0]",
            f"simulation.physics_dt={physics_dt}",
            "simulation.joint_stops=false",  # the stops are damped: they would take energy out
            "simulation.max_speed=1e4",
        ],
        "none",
    )
    traj = ex.simulator.run(1.0)
    robot = ex.plant
    kinetic = np.array([robot.kinetic_energy(q, v) for q, v in zip(traj.q, traj.v, strict=True)])
    energy = kinetic + np.array([robot.potential_energy(q) for q in traj.q])
    return float(np.abs(energy - energy[0]).max()), float(kinetic.max())


def test_energy_stays_bounded_with_no_control_and_no_contact():
    """The Panda falls under gravity with zero torque for 1 s (joints reach 40 rad/s): the total energy drifts
    by < 0.5 % of the kinetic energy it gains, and the drift is first order in the physics step."""
    drift, kinetic = _energy_drift(1e-4)
    drift_half, _ = _energy_drift(5e-5)
    print(f"energy drift over 1 s: {drift:.4f} J at 1e-4 s, {drift_half:.4f} J at 5e-5 s (max kinetic {kinetic:.1f} J)")
    assert kinetic > 20.0  # J: it really falls
    assert drift < 5e-3 * kinetic
    assert drift_half == pytest.approx(drift / 2, rel=0.25)


@pytest.mark.parametrize("law", ["defic", "defic_ad"])
def test_panda_settles_on_the_wall_at_the_desired_force(law):
    s = summarize(panda_experiment(controller=law).run())
    print(s)
    assert abs(s.final_force_error_rel) < 0.02
    assert s.settling_time is not None and s.settling_time < 1.0
