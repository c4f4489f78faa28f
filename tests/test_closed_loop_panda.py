"""On the Panda: the closed loop (17) with the exact and the paper's momentum, energy, settling on the wall."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import panda_experiment

from defic_arm.analysis import closed_loop_residual, summarize, workless_torques
from defic_arm.controllers import make_controller
from defic_arm.targets.force import ForceTarget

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


def test_the_two_momentum_forms_differ_by_the_integral_of_the_workless_torque(exact, paper):
    """Fed the same states, the exact (C^T qd) and the paper's (1/2 Mdot qd) momentum integrals differ by
    sum dt 1/2 (C^T - C) qd exactly (to 1e-9 N m s): that workless torque is all that tells them apart. Run
    closed loop, the difference moves the arm: the final postures differ by more than 0.02 rad (0.047 measured)."""
    traj, _, w = exact
    robot = panda_experiment(FREE_FLIGHT).plant
    target = ForceTarget("force", [5.0, 0.0, 0.0])
    laws = {m: make_controller("defic", robot.copy(), target, traj.dt, K_I=K_I, momentum=m) for m in ("exact", "paper")}
    for law in laws.values():
        law.reset(traj.q[0], traj.v[0])
        for k in range(len(traj) - 1):
            law.torque(traj.q[k], traj.v[k], np.zeros(6))
    z = {m: law.states["z_momentum"] for m, law in laws.items()}
    expected = traj.dt * w.sum(axis=0)
    moved = np.abs(exact[0].q[-1] - paper[0].q[-1]).max()
    print(
        f"|z_exact - z_paper| = {np.linalg.norm(z['exact'] - z['paper']):.4f} N m s, |sum dt w| = "
        f"{np.linalg.norm(expected):.4f}; final posture difference {moved:.3f} rad"
    )
    assert np.linalg.norm(expected) > 0.05  # N m s: the workless torque is not negligible here
    np.testing.assert_allclose(z["exact"] - z["paper"], expected, atol=1e-9)
    assert moved > 0.02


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


@pytest.mark.parametrize("damping", ["joint", "task"])
def test_defic_ad_reaches_its_target_loop_with_the_damping_b_on_seven_joints(damping):
    """DEFIC-AD's target loop, M qdd + C qd + B qd = J^T (f_ext - f_des), in free flight on the Panda: the
    residual of (17) is -B qd up to the discretisation, |r + B qd| < 2 % of max |B qd| (B = 8 I in joint space,
    J^T diag(60) J at the tool in task space), while B qd itself is not small (> 1 N m)."""
    b_hat = "8.0" if damping == "joint" else "60.0"
    ex = panda_experiment(
        [*FREE_FLIGHT, 'controller.momentum="exact"', f'controller.damping="{damping}"', f"controller.b_hat={b_hat}"],
        "defic_ad",
    )
    traj = ex.run()
    r = closed_loop_residual(ex.plant, traj)
    if damping == "joint":
        Bv = 8.0 * traj.v[:-1]
    else:
        Bv = np.array(
            [
                ex.plant.frame_jacobian(q)[:3].T @ (60.0 * ex.plant.frame_jacobian(q)[:3] @ v)
                for q, v in zip(traj.q[:-1], traj.v[:-1], strict=True)
            ]
        )
    damper, mismatch = np.linalg.norm(Bv, axis=1).max(), np.linalg.norm(r + Bv, axis=1).max()
    print(
        f"defic_ad ({damping}): max |B qd| = {damper:.3f} N m, max |r + B qd| = {mismatch:.4f} N m, "
        f"max |r| = {np.linalg.norm(r, axis=1).max():.3f}"
    )
    assert damper > 1.0
    assert mismatch < 0.02 * damper
