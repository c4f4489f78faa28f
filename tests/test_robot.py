"""The robot model: dynamics identities checked by finite differences, loading, frames and errors."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from defic_arm.errors import ConfigError, RobotLoadError, UnknownFrameError, UnknownRobotError
from defic_arm.robot import Robot, default_contact_frame

EPS = 1e-6


def _states(robot: Robot, rng: np.random.Generator, n: int = 5):
    """Seeded states: configurations drawn within the joint limits (at most +-pi), unit-normal velocities."""
    model = robot.model
    lo = np.maximum(np.where(np.isfinite(model.lowerPositionLimit), model.lowerPositionLimit, -np.pi), -np.pi)
    hi = np.minimum(np.where(np.isfinite(model.upperPositionLimit), model.upperPositionLimit, np.pi), np.pi)
    for _ in range(n):
        yield pin.normalize(model, rng.uniform(lo, hi)), rng.normal(size=robot.nv)


@pytest.mark.parametrize("name", ["panda", "kinova"])
def test_mdot_equals_c_plus_c_transpose_by_finite_differences(name, rng, request):
    """Mdot = C + C^T (Christoffel-consistent C), against central differences of crba along qd: 1e-6."""
    robot = request.getfixturevalue(name)
    for q, v in _states(robot, rng):
        M_plus = robot.mass_matrix(pin.integrate(robot.model, q, EPS * v))
        M_minus = robot.mass_matrix(pin.integrate(robot.model, q, -EPS * v))
        Mdot_fd = (M_plus - M_minus) / (2 * EPS)
        np.testing.assert_allclose(robot.mass_matrix_derivative(q, v), Mdot_fd, atol=1e-6)


def test_c_transpose_qd_is_the_gradient_of_the_kinetic_energy(panda, rng):
    """C^T qd = 1/2 d/dq (qd^T M qd): the exact momentum integrand of DEFIC, by central differences."""
    for q, v in _states(panda, rng):
        grad = np.zeros(panda.nv)
        for i in range(panda.nv):
            e = np.zeros(panda.nv)
            e[i] = EPS
            hi = panda.kinetic_energy(pin.integrate(panda.model, q, e), v)
            lo = panda.kinetic_energy(pin.integrate(panda.model, q, -e), v)
            grad[i] = (hi - lo) / (2 * EPS)
        np.testing.assert_allclose(panda.coriolis_matrix(q, v).T @ v, grad, atol=1e-6)


def test_paper_and_exact_momentum_integrands_differ_by_a_workless_torque(panda, rng):
    """1/2 Mdot qd and C^T qd differ by 1/2 (C^T - C) qd, which is orthogonal to qd and not small."""
    gaps = []
    for q, v in _states(panda, rng, 20):
        C = panda.coriolis_matrix(q, v)
        diff = 0.5 * panda.mass_matrix_derivative(q, v) @ v - C.T @ v
        assert abs(v @ diff) < 1e-9 * (1 + np.linalg.norm(diff) * np.linalg.norm(v))
        gaps.append(np.linalg.norm(diff))
    assert np.median(gaps) > 0.5  # N m at unit-normal random speeds: the paper's form is not the exact one


def test_mass_matrix_is_symmetric_positive_definite(panda, rng):
    for q, _ in _states(panda, rng):
        M = panda.mass_matrix(q)
        np.testing.assert_array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0


def test_gravity_is_rnea_at_rest(panda, rng):
    for q, _ in _states(panda, rng):
        zero = np.zeros(panda.nv)
        np.testing.assert_allclose(panda.gravity(q), pin.rnea(panda.model, panda.data, q, zero, zero), atol=1e-12)


@pytest.mark.parametrize("name", ["panda", "kinova"])
def test_frame_jacobian_maps_qd_to_the_frame_velocity(name, rng, request):
    """J qd (world-aligned, linear rows first) against the central difference of the frame pose."""
    robot = request.getfixturevalue(name)
    for q, v in _states(robot, rng):
        J = robot.frame_jacobian(q)
        assert J.shape == (6, robot.nv)
        p_hi = robot.frame_placement(pin.integrate(robot.model, q, EPS * v))
        p_lo = robot.frame_placement(pin.integrate(robot.model, q, -EPS * v))
        lin = (p_hi.translation - p_lo.translation) / (2 * EPS)
        ang = pin.log3(p_hi.rotation @ p_lo.rotation.T) / (2 * EPS)
        np.testing.assert_allclose(J[:3] @ v, lin, atol=1e-6)
        np.testing.assert_allclose(J[3:] @ v, ang, atol=1e-6)
        np.testing.assert_allclose(robot.frame_velocity(q, v), J @ v, atol=1e-10)


def test_jacobian_has_six_rows_on_a_one_dof_robot(rail):
    """eigenpy squeezes (6, 1) to (6,): the package reshapes."""
    assert rail.frame_jacobian(rail.q_ref).shape == (6, 1)


def test_panda_fingers_are_locked_and_the_tool_frame_is_the_tcp(panda):
    assert panda.nq == panda.nv == 7
    assert panda.locked_joints == ("panda_finger_joint1", "panda_finger_joint2")
    assert panda.frame_name == "panda_hand_tcp"
    np.testing.assert_allclose(panda.q_ref, [0, -0.785398, 0, -2.35619, 0, 1.5707, 0.785398], atol=1e-6)


def test_continuous_joints_give_nq_different_from_nv(kinova):
    assert (kinova.nq, kinova.nv) == (9, 6)


@pytest.mark.parametrize(("name", "frame"), [("ur5", "tool0"), ("baxter", "r_gripper_l_finger_tip")])
def test_default_contact_frame_rule(name, frame):
    """The deepest joint's body frames, tool-like names first: not Baxter's last frame, sonar_ring."""
    robot = Robot.load(name)
    assert robot.frame_name == frame
    assert default_contact_frame(robot.model) == frame
    if name == "baxter":
        assert robot.model.frames[len(robot.model.frames) - 1].name == "sonar_ring"


def test_scaled_copy_scales_the_inertia_and_leaves_the_original(panda, rng):
    q, _ = next(_states(panda, rng))
    M = panda.mass_matrix(q)
    heavy = panda.scaled(1.5)
    np.testing.assert_allclose(heavy.mass_matrix(q), 1.5 * M, rtol=1e-12)
    np.testing.assert_allclose(panda.mass_matrix(q), M, rtol=0)
    assert heavy.data is not panda.data and heavy.model is not panda.model


def test_unknown_robot_name_suggests_close_matches():
    with pytest.raises(UnknownRobotError, match=r"unknown robot 'pandaa' \(did you mean 'panda'"):
        Robot.load("pandaa")


def test_missing_urdf_is_reported(tmp_path):
    with pytest.raises(RobotLoadError, match="URDF file not found"):
        Robot.load(tmp_path / "nothing.urdf")


def test_malformed_urdf_is_reported(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot")
    with pytest.raises(RobotLoadError, match="malformed URDF"):
        Robot.load(bad)


def test_unknown_frame_lists_the_frames():
    with pytest.raises(
        UnknownFrameError, match=r"unknown frame 'panda_hand_tc' \(did you mean 'panda_hand_tcp'.*frames: universe"
    ):
        Robot.load("panda", frame="panda_hand_tc")


def test_unknown_locked_joint_lists_the_joints():
    with pytest.raises(UnknownFrameError, match="unknown joint 'finger'.*joints: panda_joint1"):
        Robot.load("panda", locked_joints=["finger"])


def test_apparent_mass_of_the_rail_is_its_mass(rail):
    assert rail.apparent_mass(rail.q_ref, np.array([1.0, 0, 0])) == pytest.approx(5.0)
    with pytest.raises(ConfigError, match="no joint moves frame .sensor_tip."):
        rail.apparent_mass(rail.q_ref, np.array([0, 0, 1.0]))
