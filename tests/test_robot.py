"""The robot model: dynamics identities checked by finite differences, loading, frames and errors."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from defic_arm.errors import ConfigError, RobotLoadError, UnknownFrameError, UnknownRobotError
from defic_arm.robot import Robot, default_contact_frame, describe_robots
from defic_arm.scenario import scenario_dir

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


def test_continuous_joints_take_cos_sin_pairs_on_the_unit_circle(kinova):
    """A continuous joint takes two coordinates (cos, sin) for one velocity: the package's nq - nv is the number of
    such joints, and its reference posture puts every pair on the unit circle (to 1e-12)."""
    continuous = [jm for jm in kinova.model.joints[1:] if jm.nq == 2 and jm.nv == 1]
    assert continuous, "the Kinova Gen2 of example-robot-data has continuous joints: the case under test"
    assert kinova.nq - kinova.nv == len(continuous)
    for jm in continuous:
        c, s = kinova.q_ref[jm.idx_q : jm.idx_q + 2]
        assert c * c + s * s == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize(
    ("name", "frame"),
    [
        ("ur5", "tool0"),
        ("baxter", "right_gripper"),
        ("tiago", "wrist_ft_tool_link"),
        ("g1_with_hands", "right_hand_palm_link"),
    ],
)
def test_default_contact_frame_rule(name, frame):
    """The deepest joint's body frames, tool-like names first, fingers last: not Baxter's last frame, sonar_ring,
    nor a finger tip of its gripper, TIAGo's or the G1's hand."""
    robot = Robot.load(name)
    assert robot.frame_name == frame
    assert default_contact_frame(robot.model) == frame
    if name == "baxter":
        assert robot.model.frames[len(robot.model.frames) - 1].name == "sonar_ring"


def test_the_digits_of_a_hand_and_the_wheels_of_a_base_are_locked_but_not_a_spine():
    tiago = Robot.load("tiago")
    left = [n for n in tiago.joint_names if n.startswith(("hand_", "wheel_", "caster_"))]
    assert left == [], f"TIAGo keeps hand or wheel joints {left}"
    assert {"hand_mrl_joint", "hand_thumb_joint", "wheel_left_joint"} <= set(tiago.locked_joints)
    assert [n for n in tiago.joint_names if n.startswith("arm_")] == [f"arm_{i}_joint" for i in range(1, 8)]
    human = Robot.load("human")
    assert "middle_lumbar_Z" in human.joint_names and not human.locked_joints


@pytest.mark.parametrize(("name", "welded"), [("panda", False), ("so100", True), ("solo12", True), ("tiago", False)])
def test_a_floating_base_is_reported_welded_in_the_listing_and_the_robot(name, welded):
    """example-robot-data's free flyer (legged robots, humanoids, some desk arms): loaded welded to the world,
    and said so in ``defic-arm robots`` and on the robot."""
    assert Robot.load(name).welded_base is welded
    (row,) = describe_robots([name])
    assert ("base=welded" in row) is welded and ("base=fixed" in row) is not welded


_STL = (
    "solid t\n"
    + "".join(
        f"facet normal 0 0 1\nouter loop\n{a}\n{b}\n{c}\nendloop\nendfacet\n"
        for a, b, c in [
            ("vertex 0 0 0", "vertex 0.05 0 0", "vertex 0 0.05 0"),
            ("vertex 0 0 0", "vertex 0 0 0.05", "vertex 0.05 0 0"),
        ]
    )
    + "endsolid t\n"
)


def _urdf_with_package_mesh(tmp_path):
    """The rail with its carriage drawn by ``package://mypkg/meshes/box.stl``, a package kept in ``share/``."""
    mesh = tmp_path / "share" / "mypkg" / "meshes" / "box.stl"
    mesh.parent.mkdir(parents=True)
    mesh.write_text(_STL)
    urdf = tmp_path / "robot" / "rail_mesh.urdf"
    urdf.parent.mkdir()
    text = (scenario_dir() / "rail_1dof.urdf").read_text()
    assert '<box size="0.1 0.1 0.1"/>' in text
    urdf.write_text(text.replace('<box size="0.1 0.1 0.1"/>', '<mesh filename="package://mypkg/meshes/box.stl"/>'))
    return urdf, tmp_path / "share", mesh


def test_package_meshes_are_found_in_the_package_dirs_or_reported_naming_the_folders_searched(tmp_path, monkeypatch):
    urdf, share, mesh = _urdf_with_package_mesh(tmp_path)
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    with pytest.raises(
        RobotLoadError, match=r"package://mypkg/meshes/box\.stl could not be found.*Searched: .*--package-dir"
    ):
        Robot.load(urdf).check_meshes()
    paths = [g.meshPath for g in Robot.load(urdf, package_dirs=[str(share)]).visual_model.geometryObjects]
    assert str(mesh) in paths
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(share))  # the ROS convention
    assert str(mesh) in [g.meshPath for g in Robot.load(urdf).visual_model.geometryObjects]


def test_a_missing_mesh_stops_an_html_run_before_it_starts(tmp_path, monkeypatch, capsys):
    from defic_arm.cli import main

    urdf, share, _ = _urdf_with_package_mesh(tmp_path)
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    out = tmp_path / "out"
    assert main(["simulate", "--robot", str(urdf), "--html", "--quiet", "--out", str(out)]) == 2
    assert "box.stl could not be found" in capsys.readouterr().err
    assert not (out / "run.npz").exists()
    args = ["simulate", "--robot", str(urdf), "--package-dir", str(share), "--html", "--quiet", "--out", str(out)]
    assert main(args) == 0
    assert (out / "run.html").is_file()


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


def test_a_payload_adds_exactly_the_gravity_torque_of_its_point_mass(panda, rng):
    """g_payload(q) - g(q) = J_v(p)^T m (-gravity), p the payload point (contact frame origin + R com), with
    J_v(p) = J_v - [R com]x J_w the Jacobian of that point: to 1e-10 N m at random postures. The total mass
    grows by m exactly."""
    m, com = 2.0, np.array([0.01, -0.02, 0.1])
    heavy = panda.with_payload(m, com)
    gravity = panda.model.gravity.linear
    for q, _ in _states(panda, rng):
        J = panda.frame_jacobian(q)
        offset = panda.frame_placement(q).rotation @ com
        J_point = J[:3] - pin.skew(offset) @ J[3:]
        np.testing.assert_allclose(heavy.gravity(q) - panda.gravity(q), J_point.T @ (-m * gravity), atol=1e-10)
    masses = [sum(r.model.inertias[i].mass for i in range(1, r.model.njoints)) for r in (panda, heavy)]
    assert masses[1] - masses[0] == pytest.approx(m, abs=1e-12)


def test_the_apparent_mass_is_the_ratio_of_a_push_to_the_acceleration_it_gives(panda, rng):
    """A force F along n at the contact frame, at rest, changes the forward-dynamics (ABA) acceleration of the
    frame along n by F / m_n: m_n of :meth:`Robot.apparent_mass` (built on CRBA) against ABA, to 1e-8 relative."""
    F = 1.0
    for q, _ in _states(panda, rng):
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        zero = np.zeros(panda.nv)
        J = panda.frame_jacobian(q)[:3]
        a0 = pin.aba(panda.model, panda.data, q, zero, zero)
        a1 = pin.aba(panda.model, panda.data, q, zero, J.T @ (F * n))
        measured = F / float(n @ J @ (a1 - a0))
        assert panda.apparent_mass(q, n) == pytest.approx(measured, rel=1e-8)


def test_apparent_mass_of_the_rail_is_its_mass(rail):
    assert rail.apparent_mass(rail.q_ref, np.array([1.0, 0, 0])) == pytest.approx(5.0)
    with pytest.raises(ConfigError, match="no joint moves frame .sensor_tip."):
        rail.apparent_mass(rail.q_ref, np.array([0, 0, 1.0]))
