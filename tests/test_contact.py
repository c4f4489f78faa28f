"""The compliant contact: restitution mapping, drop tests, a normal force that never pulls, friction, step bounds,
and the same law on curved surfaces (the force along the local normal)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import rail_experiment
from scipy.integrate import solve_ivp

from defic_arm.contact import MIN_RESTITUTION, CompliantContact, damping_ratio, restitution
from defic_arm.errors import ConfigError
from defic_arm.surfaces import Box, Plane, Sphere


def _ode_restitution(zeta: float) -> float:
    """Integrate x'' = -(w^2 x + 2 zeta w x') from x = 0, x' = 1 until the clamped force vanishes."""
    w = 1.0

    def force(_t, y):
        return w * w * y[0] + 2 * zeta * w * y[1]

    def rhs(t, y):
        return [y[1], -force(t, y)]

    force.terminal, force.direction = True, -1
    sol = solve_ivp(rhs, (1e-9, 20.0), [1e-9, 1.0], events=force, rtol=1e-12, atol=1e-14)
    return -sol.y_events[0][0][1]


@pytest.mark.parametrize("zeta", [0.01, 0.16, 0.4, 0.7, 0.95])
def test_closed_form_restitution_matches_the_clamped_oscillator(zeta):
    assert restitution(zeta) == pytest.approx(_ode_restitution(zeta), rel=1e-6)


@pytest.mark.parametrize("e", [0.2, 0.5, 0.597, 0.9, 1.0])
def test_damping_ratio_inverts_restitution(e):
    assert restitution(damping_ratio(e)) == pytest.approx(e, abs=1e-12)


@pytest.mark.parametrize("e", [0.0, 0.1, MIN_RESTITUTION, 1.2, float("nan")])
def test_unreachable_restitution_is_refused_with_the_valid_range(e):
    with pytest.raises(ConfigError, match=r"restitution must be in \(0\.1353, 1\]"):
        damping_ratio(e)


@pytest.mark.parametrize(("e", "physics_dt"), [(0.5, 5e-5), (0.597, 5e-5), (0.9, 5e-5), (0.3, 1e-5)])
def test_drop_test_returns_the_requested_restitution(e, physics_dt):
    """No control: the rail's 5 kg cart hits the wall at 0.5 m/s and leaves at e times that (within 3 %).

    The error is first order in omega * physics_dt and grows as e falls: a low restitution needs a finer step.
    """
    ex = rail_experiment(
        "none", [f"surface.restitution={e}", "surface.gap=0.01", f"simulation.physics_dt={physics_dt}"]
    )
    traj = ex.simulator.run(0.1, v0=np.array([0.5]))
    touching = traj.f_normal > 0
    first = np.argmax(touching)
    leave = first + np.argmax(~touching[first:])
    assert leave > first
    v_in, v_out = traj.v[first - 1, 0], traj.v[leave, 0]
    assert v_in == pytest.approx(0.5)
    assert -v_out / v_in == pytest.approx(e, rel=0.03)
    assert np.all(traj.f_normal >= 0.0)


def _contact(**kw) -> CompliantContact:
    return CompliantContact(Plane(point=[0, 0, 0], normal=[0, 0, 1]), stiffness=1e4, restitution=0.5, **kw)


def test_normal_force_never_pulls():
    c = _contact()
    damping = c.damping(1.0)
    # 1 mm inside the surface, leaving at 1 m/s: the damper would pull; the contact gives nothing instead
    assert c.wrench(np.array([0, 0, -1e-3]), np.array([0, 0, 1.0]), damping)[0] is None
    rng = np.random.default_rng(1)
    for _ in range(200):
        p = np.array([0, 0, rng.uniform(-0.01, 0.01)])
        w, n = c.wrench(p, rng.normal(size=3), damping)
        assert w is None or w[:3] @ n > 0.0


def test_spring_force_is_stiffness_times_penetration_at_rest():
    c = _contact()
    w, n = c.wrench(np.array([0.3, -0.2, -2e-3]), np.zeros(3), c.damping(1.0))
    np.testing.assert_allclose(w, [0, 0, 20.0, 0, 0, 0])
    np.testing.assert_array_equal(n, [0, 0, 1])


def test_sphere_contact_acts_at_the_lowest_point():
    """The wrench about the centre is the contact force applied at the lowest point, (-r n) x F."""
    c = _contact(radius=0.01, friction=0.5)
    w, _ = c.wrench(np.array([0, 0, 0.009]), np.array([0.1, 0.0, 0.0]), 0.0, omega=np.zeros(3))  # 1 mm deep, sliding
    assert w[2] == pytest.approx(10.0)
    np.testing.assert_allclose(w[3:], np.cross([0, 0, -0.01], w[:3]), atol=1e-12)
    assert abs(w[4]) > 0.04  # friction 5 N at a 1 cm lever


def test_a_rolling_sphere_does_not_slip():
    """Rim velocity pdot + omega x (-r n) = 0: no friction force, whatever the centre's speed."""
    c = _contact(radius=0.01, friction=0.5)
    w, _ = c.wrench(np.array([0, 0, 0.009]), np.array([0.1, 0.0, 0.0]), 0.0, omega=np.array([0.0, 10.0, 0.0]))
    np.testing.assert_allclose(w[:2], 0.0, atol=1e-9)


def test_friction_opposes_slip_and_is_bounded_by_mu_fn():
    c = _contact(friction=0.4)
    w, _ = c.wrench(np.array([0, 0, -1e-3]), np.array([0.2, -0.1, 0.0]), 0.0)
    ft = w[:2]
    assert np.linalg.norm(ft) <= 0.4 * w[2] + 1e-12
    assert np.linalg.norm(ft) == pytest.approx(0.4 * w[2], rel=1e-3)  # sliding at 0.22 m/s >> v_eps
    assert ft @ np.array([0.2, -0.1]) < 0


def test_damping_comes_from_apparent_mass():
    c = _contact()
    assert c.damping(4.0) == pytest.approx(2 * c.zeta * math.sqrt(1e4 * 4.0))


def test_a_physics_step_too_large_for_the_stiffness_is_refused_with_the_bound():
    with pytest.raises(ConfigError, match=r"physics_dt=0.0001 s is too large.*<= 0.1\*sqrt\(m/k\) = 7.07e-05 s"):
        rail_experiment(None, ["simulation.physics_dt=1e-4"])


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"stiffness": -1.0}, "contact stiffness must be > 0"),
        ({"stiffness": float("inf")}, "contact stiffness must be finite"),
        ({"friction": -0.1}, "friction coefficient must be >= 0"),
    ],
)
def test_bad_contact_parameters_are_named(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        CompliantContact(Plane(point=[0, 0, 0], normal=[0, 0, 1]), **kwargs)


def test_a_zero_normal_is_refused():
    with pytest.raises(ConfigError, match="plane normal must be a non-zero 3-vector"):
        Plane(point=[0, 0, 0], normal=[0, 0, 0])


@pytest.mark.parametrize(
    "surface",
    [
        Sphere([0.0, 0.0, -0.2], 0.2),
        Box([0.0, 0.0, -0.05], [0.3, 0.2, 0.1], [0.1, -0.2, 0.3]),
        Plane([0, 0, 0], [1, 1, 1]),
    ],
    ids=["sphere", "box", "plane"],
)
def test_on_any_surface_the_force_at_rest_is_k_delta_along_the_local_normal(surface):
    """At rest and 1 mm deep anywhere on the surface, the force is k * 1 mm along the outward normal there."""
    c = CompliantContact(surface, stiffness=1e4, restitution=0.5, radius=0.01)
    rng = np.random.default_rng(7)
    for _ in range(20):
        x = surface.closest_point(rng.normal(size=3) * 0.1)
        n = surface.normal_at(x + 1e-3 * surface.normal_at(x))
        p = x + (0.01 - 1e-3) * n  # the tip's centre: 1 mm deep
        w, normal = c.wrench(p, np.zeros(3), c.damping(1.0))
        np.testing.assert_allclose(normal, n, atol=1e-9)
        np.testing.assert_allclose(w[:3], 10.0 * n, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(w[3:], np.cross(-0.01 * n, w[:3]), atol=1e-12)


def test_the_friction_step_bound_is_m_v_eps_over_mu_fn():
    """Regularised friction is a damper of slope mu f_n / v_eps near rest: h <= m_t v_eps / (mu f_n)."""
    c = CompliantContact(Plane([0, 0, 0], [0, 0, 1]), friction=0.3, slip_velocity=1e-3)
    assert c.max_physics_dt_friction(0.15, 10.0) == pytest.approx(0.15 * 1e-3 / 3.0)
    assert c.max_physics_dt_friction(0.15, 0.0) == math.inf
    assert CompliantContact(Plane([0, 0, 0], [0, 0, 1])).max_physics_dt_friction(0.15, 10.0) == math.inf


def test_a_contact_needs_a_surface():
    with pytest.raises(ConfigError, match="contact surface must be a defic_arm Surface"):
        CompliantContact([0, 0, 1])
