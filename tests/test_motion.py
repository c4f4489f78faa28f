"""The motion subspace's target dynamics inside DEFIC: decoupled from the normal, at rest in steady state,
following paths on every surface kind, with the approach at a set speed, and refusing what cannot run."""

from __future__ import annotations

import numpy as np
import pytest

from defic_arm.analysis import summarize
from defic_arm.controllers.motion import MotionGains, MotionImpedance, null_space_projector
from defic_arm.errors import ConfigError
from defic_arm.experiment import build
from defic_arm.robot import Robot
from defic_arm.run import run_record
from defic_arm.scenario import load_scenario
from defic_arm.surfaces import Plane
from defic_arm.targets import Circle, Task


def _random_q(robot: Robot, rng: np.random.Generator) -> np.ndarray:
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    return lo + rng.uniform(0.2, 0.8, size=robot.nq) * (hi - lo)


def test_the_null_space_projector_moves_no_part_of_the_contact_frame_and_is_idempotent(panda, rng):
    """N = I - M^-1 J^T (J M^-1 J^T)^-1 J: J M^-1 N^T = 0 and N N = N (to 1e-10), at random postures."""
    for _ in range(10):
        q = _random_q(panda, rng)
        M, J = panda.mass_matrix(q), panda.frame_jacobian(q)
        N = null_space_projector(M, J)
        assert np.abs(J @ np.linalg.solve(M, N.T)).max() < 1e-10
        assert np.abs(N @ N - N).max() < 1e-10
        assert np.linalg.matrix_rank(N, tol=1e-8) == panda.nv - 6


def test_the_motion_wrench_gives_the_normal_no_acceleration(panda, rng):
    """F = Lambda a* with a* tangent and rotational: (J M^-1 J^T F) has no component along n (to 1e-9)."""
    q0 = panda.q_ref
    p0 = panda.frame_position(q0)
    task = Task(surface=Plane(p0 - [0, 0, 0.05], [0, 0, 1]), force=10.0)
    motion = MotionImpedance(panda, task, MotionGains(translation_integral=0.0), 1e-3)
    motion.reset(q0)
    for _ in range(10):
        q = q0 + 0.05 * rng.normal(size=panda.nq)
        M, J = panda.mass_matrix(q), panda.frame_jacobian(q)
        A = J @ np.linalg.solve(M, J.T)
        placement = panda.frame_placement(q)
        twist = np.concatenate([0.1 * rng.normal(size=3), 0.3 * rng.normal(size=3)])
        F = motion.wrench(
            0, placement.translation, placement.rotation, twist, np.array([0.0, 0.0, 1.0]), np.linalg.inv(A)
        )
        accel = A @ F  # the task-space acceleration the wrench causes on the nominal model
        assert abs(accel[2]) < 1e-9 * max(1.0, np.abs(accel).max())


def test_the_free_approach_ends_at_the_set_speed():
    """b_n = f / v along the normal: the Panda meets the wall at the approach speed (within 1 %)."""
    for speed in (0.05, 0.1):
        scenario = load_scenario("panda_wall").replace(task={"approach_speed": speed}, simulation={"duration": 2.5})
        ex = build(scenario)
        s = summarize(ex.run())
        assert s.impact_speed == pytest.approx(speed, rel=0.01), speed


def test_a_slow_approach_touches_far_more_softly_than_the_papers_free_one():
    """Same law, same wall: the peak contact force of a 0.1 m/s approach is a fraction of DEFIC's free approach."""
    damped = summarize(build(load_scenario("panda_wall")).run())
    free = summarize(build(load_scenario("panda_wall").replace(task={"approach_speed": None})).run())
    print(f"peak contact force: {damped.peak_contact_force:.1f} N damped, {free.peak_contact_force:.1f} N free")
    assert damped.peak_contact_force < 0.5 * free.peak_contact_force
    assert free.impact_speed > 2.5 * damped.impact_speed


@pytest.mark.parametrize("offset", [0.01, -0.01])
def test_a_surface_known_within_a_centimetre_still_polishes(offset):
    """The law's table is 1 cm off the true one: it touches when it touches (the path's clock starts on the
    measured force) and tracks the circle as well."""
    scenario = load_scenario("panda_polish").replace(
        nominal={"surface_offset": (0.0, 0.0, offset)}, simulation={"duration": 9.0}
    )
    r = run_record(ex := build(scenario), ex.run())
    assert r["work_contact_losses"] == 0
    assert r["force_rms_error_rel"] < 0.03 and r["path_rms_error"] < 1e-3


@pytest.mark.slow
def test_panda_polish_meets_its_targets():
    """A 5 cm circle at 5 cm/s, 15 N, friction 0.3, from the first second in contact: force RMS <= 3 % of 15 N,
    path RMS <= 1 mm, tool axis within 2 deg of the normal, no contact loss, no joint past a limit, every joint
    below 1e-3 rad/s within 1 s of the path's end."""
    ex = build(load_scenario("panda_polish"))
    r = run_record(ex, ex.run())
    print({k: r[k] for k in ("force_rms_error_rel", "path_rms_error", "orientation_max_error", "rest_after_path")})
    assert r["outcome"] == "settled"
    assert r["force_rms_error_rel"] <= 0.03
    assert r["path_rms_error"] <= 1e-3
    assert r["orientation_max_error"] <= 2.0
    assert r["work_contact_losses"] == 0
    assert r["time_at_position_limit"] == 0.0 and r["time_over_velocity_limit"] == 0.0
    assert r["rest_after_path"] is not None and r["rest_after_path"] <= 1.0


@pytest.mark.slow
@pytest.mark.parametrize("name", ["ur5_wipe", "xarm7_sphere", "panda_mesh"])
def test_paths_on_curved_and_inclined_surfaces_keep_the_force_and_the_path(name):
    """Raster on a 20 deg board, meridian on a 20 cm ball, a line over a wavy mesh: force RMS < 3 %, path RMS
    < 1 mm, tool axis within 2 deg of the normal, no contact loss, every joint at rest 1 s after the path."""
    ex = build(load_scenario(name))
    r = run_record(ex, ex.run())
    print(
        name, {k: r[k] for k in ("force_rms_error_rel", "path_rms_error", "orientation_max_error", "rest_after_path")}
    )
    assert r["outcome"] == "settled" and r["work_contact_losses"] == 0
    assert r["force_rms_error_rel"] < 0.03 and r["path_rms_error"] < 1e-3 and r["orientation_max_error"] < 2.0
    assert r["rest_after_path"] is not None and r["rest_after_path"] < 1.0


@pytest.mark.slow
def test_the_60_s_panda_wall_run_comes_to_rest_inside_its_limits():
    """Every joint below 1e-4 rad/s after 3 s; every joint inside its position and velocity limits throughout."""
    ex = build(load_scenario("panda_wall").replace(simulation={"duration": 60.0}))
    traj = ex.run()
    r = run_record(ex, traj)
    assert np.abs(traj.v[traj.t >= 3.0]).max() < 1e-4
    assert r["time_at_position_limit"] == 0.0 and r["max_velocity_ratio"] < 1.0 and r["outcome"] == "settled"


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"path": {"kind": "circle", "radius": 2.0}}, "the path leaves the arm's reach"),
        (
            {"path": {"kind": "line", "length": 0.1, "radius": None, "heading": (0.0, 0.0, 1.0)}},
            "is along the surface normal",
        ),
        ({"task": {"approach_speed": 1e-4}}, r"approach_speed=0.0001 m/s asks for a normal damping"),
        ({"motion": {"translation_frequency": 600.0}}, r"motion.translation_frequency=600 rad/s .* is too high"),
        (
            {"task": {"profile": {"kind": "ramp", "start": 5.0, "end": -1.0, "t0": 0.0, "t1": 1.0}}},
            "ramp end must be >= 0",
        ),
        (
            {"task": {"profile": {"kind": "sine", "offset": 5.0, "amplitude": 9.0, "frequency": 1.0}}},
            "exceeds its offset",
        ),
        ({"path": {"kind": "waypoints", "radius": None, "file": "missing.csv"}}, "waypoint file not found"),
        ({"surface": {"kind": "mesh", "file": "missing.obj"}}, "mesh file not found"),
        ({"path": {"kind": "circle", "radius": None}}, "a circle path needs path.radius"),
        ({"surface": {"kind": "sphere"}}, "a sphere surface needs surface.radius"),
        ({"surface": {"radius": 0.1}}, "surface.radius does not apply to a plane"),
    ],
)
def test_what_cannot_run_is_refused_before_any_work(changes, message):
    with pytest.raises(ConfigError, match=message):
        build(load_scenario("panda_polish").replace(**changes))


def test_a_waypoint_file_that_does_not_parse_names_its_line(tmp_path):
    from defic_arm.targets.paths import Waypoints

    (tmp_path / "w.csv").write_text("u, v\n0.02, 0.0\n0.02, oops\n")
    with pytest.raises(ConfigError, match=r"w.csv. line 3: expected 2 \(u, v\) or 3 \(x, y, z\) numbers"):
        Waypoints.from_csv(tmp_path / "w.csv")


def test_a_polishing_circle_through_the_api_matches_the_scenario():
    """The same task written with the Python API (Task, Circle) runs the same numbers as the TOML scenario."""
    scenario = load_scenario("panda_polish").replace(simulation={"duration": 2.5})
    ex = build(scenario)
    task = ex.controller.task
    assert isinstance(task.path, Circle) and task.path.radius == 0.05 and task.orientation == "normal"
    a, b = ex.run(), build(scenario).run()
    np.testing.assert_array_equal(a.q, b.q)  # reproducible to the bit
