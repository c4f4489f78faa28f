"""The force laws: registry and gain validation, shared contract, equivalences between laws."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import rail_experiment

from defic_arm.controllers import CONTROLLERS, DEFIC, controller_parameters, make_controller
from defic_arm.errors import ConfigError
from defic_arm.targets.force import ForceTarget

F = ForceTarget("force", [-5.0, 0.0, 0.0])


def test_every_law_of_the_paper_is_registered():
    assert set(CONTROLLERS) == {"fic", "fic_ad", "defic", "defic_aux", "defic_ad", "none"}
    assert controller_parameters("defic_ad") == {
        "K_I": True,
        "b_hat": True,
        "damping": False,
        "momentum": False,
        "inertia": False,
        "coriolis": False,
    }


def test_unknown_controller_suggests_and_lists(rail):
    with pytest.raises(ConfigError, match=r"unknown controller 'defik' \(did you mean 'defic'.*valid: fic, fic_ad"):
        make_controller("defik", rail.copy(), F, 1e-3, K_I=1.0)


def test_unknown_and_missing_gains_are_named(rail):
    with pytest.raises(ConfigError, match="controller 'defic' takes no gain 'K_V'; its gains: K_I, momentum"):
        make_controller("defic", rail.copy(), F, 1e-3, K_I=1.0, K_V=2.0)
    with pytest.raises(ConfigError, match="controller 'fic_ad' needs K_V"):
        make_controller("fic_ad", rail.copy(), F, 1e-3, K_I=1.0)


@pytest.mark.parametrize(
    ("gains", "message"),
    [
        ({"K_I": float("nan")}, "K_I must be finite, got nan"),
        ({"K_I": -1.0}, "K_I must be >= 0, got -1.0"),
        ({"K_I": "a lot"}, "K_I must be a number, got 'a lot'"),
        ({"K_I": 1.0, "momentum": "approx"}, "momentum must be one of 'paper', 'exact'; got 'approx'"),
    ],
)
def test_bad_gains_are_refused_before_any_work(rail, gains, message):
    with pytest.raises(ConfigError, match=message):
        make_controller("defic", rail.copy(), F, 1e-3, **gains)


def test_bad_control_step_is_refused(rail):
    with pytest.raises(ConfigError, match="control dt must be > 0, got 0.0"):
        make_controller("defic", rail.copy(), F, 0.0, K_I=1.0)


@pytest.mark.parametrize("value", [[1.0, 2.0], [1.0] * 4, [[1.0, 2.0, 3.0]] * 2])
def test_a_desired_force_of_the_wrong_shape_is_refused(value):
    with pytest.raises(ConfigError, match="desired force must have 3 \\(force\\), 6 \\(wrench\\) or nv=7"):
        ForceTarget.from_value(value, nv=7)


def test_a_joint_torque_target_must_have_nv_entries(rail):
    with pytest.raises(ConfigError, match="desired torque must have nv=1 entries, got 2"):
        make_controller("defic", rail.copy(), ForceTarget("torque", [1.0, 2.0]), 1e-3, K_I=1.0)


def test_torque_force_and_wrench_targets_agree_on_the_rail():
    """tau_des = J^T f_des: the same run whether f_des is given as a force, a wrench or a joint torque."""
    runs = [
        rail_experiment("defic", [f"task.f_des={value}"]).simulator.run(0.3).tau
        for value in ("[-5.0, 0.0, 0.0]", "[-5.0, 0.0, 0.0, 0.0, 0.0, 0.0]", "[-5.0]")
    ]
    np.testing.assert_array_equal(runs[0], runs[1])
    np.testing.assert_array_equal(runs[0], runs[2])


def test_reset_zeroes_the_integrators_and_runs_repeat_exactly():
    ex = rail_experiment("defic_ad")
    first = ex.simulator.run(1.0)
    assert abs(first.states["z_force"][-1, 0]) > 0 and abs(first.states["z_damping"][-1, 0]) > 0
    second = ex.simulator.run(1.0)
    for name in ("q", "v", "tau", "f_ext"):
        np.testing.assert_array_equal(getattr(first, name), getattr(second, name))
    ex.controller.reset(ex.q0, np.zeros(1))
    assert all(np.all(s == 0) for s in ex.controller.states.values())


def test_states_are_copies_and_views_are_live():
    ex = rail_experiment("defic")
    ctrl = ex.controller
    ctrl.reset(ex.q0, np.zeros(1))
    copy, view = ctrl.states["z_force"], ctrl.state_views()["z_force"]
    ctrl.torque(ex.q0, np.zeros(1), np.zeros(6))
    assert copy[0] == 0.0 and view[0] == pytest.approx(-5e-3)


def test_auxiliary_input_is_defic_with_gain_k_i_plus_one_over_gamma_squared():
    aux = rail_experiment("defic_aux", ["controller.gamma=0.1"]).simulator.run(1.0)
    plain = rail_experiment("defic", ["controller.K_I=215.0"]).simulator.run(1.0)
    np.testing.assert_allclose(aux.tau, plain.tau, rtol=1e-12, atol=1e-9)


def test_joint_and_task_space_active_damping_coincide_on_the_rail():
    joint = rail_experiment("defic_ad", ['controller.damping="joint"']).simulator.run(1.0)
    task = rail_experiment("defic_ad", ['controller.damping="task"']).simulator.run(1.0)
    # joint space uses b_hat (x - x0) exactly, task space integrates b_hat xd online: equal to O(dt)
    np.testing.assert_allclose(task.v, joint.v, atol=2e-4)


@pytest.mark.parametrize("momentum", ["paper", "exact"])
def test_defic_momentum_term_on_an_arm_is_m_qd_minus_the_integral(panda, rng, momentum):
    """One tick by hand: tau = g - tau_des - K_I M qd, and the integral advances by dt h with
    h = 1/2 Mdot qd = 1/2 (C + C^T) qd (paper) or C^T qd (exact)."""
    nominal = panda.copy()
    target = ForceTarget("force", [0.0, 0.0, 10.0])
    ctrl = DEFIC(nominal, target, dt=1e-3, K_I=50.0, momentum=momentum)
    q, v = panda.q_ref, rng.normal(size=panda.nv)
    ctrl.reset(q, v)
    tau = ctrl.torque(q, v, np.zeros(6))
    J = panda.frame_jacobian(q)
    expected = panda.gravity(q) - J[:3].T @ target.value - 50.0 * panda.mass_matrix(q) @ v
    np.testing.assert_allclose(tau, expected, atol=1e-10)
    C = panda.coriolis_matrix(q, v)
    h = 0.5 * panda.mass_matrix_derivative(q, v) @ v if momentum == "paper" else C.T @ v
    np.testing.assert_allclose(ctrl.states["z_momentum"], 1e-3 * h, atol=1e-12)
    assert np.linalg.norm(0.5 * (C + C.T) @ v - C.T @ v) > 0.1  # the two forms really differ here


@pytest.mark.parametrize(
    ("momentum", "inertia"), [("paper", "full"), ("exact", "full"), ("paper", "diagonal"), ("exact", "diagonal")]
)
def test_the_momentum_integrand_of_each_form_and_inertia_model(panda, rng, momentum, inertia):
    """One tick from rest of the integrators, at a random state: int(h) grows by dt/2 (C + C^T) qd (the paper's
    1/2 Mdot qd), dt C^T qd (exact), or dt diag(C) qd with the diagonal inertia, whose own 1/2 Mdot is diag(C) in
    both forms: to 1e-12 N m s."""
    dt = 1e-3
    law = make_controller(
        "defic", panda.copy(), ForceTarget("force", [0.0, 0.0, 5.0]), dt, K_I=30.0, momentum=momentum, inertia=inertia
    )
    for _ in range(3):
        q = rng.uniform(panda.model.lowerPositionLimit, panda.model.upperPositionLimit)
        v = rng.normal(size=panda.nv)
        law.reset(q, v)
        law.torque(q, v, np.zeros(6))
        C = panda.coriolis_matrix(q, v)
        if inertia == "diagonal":
            expected = dt * np.diag(C) * v
        elif momentum == "exact":
            expected = dt * C.T @ v
        else:
            expected = dt * 0.5 * (C + C.T) @ v
        np.testing.assert_allclose(law.states["z_momentum"], expected, atol=1e-12)
        assert np.linalg.norm(expected) > 1e-4  # the state moves: the integrand is not zero here
