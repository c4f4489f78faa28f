"""Paths on a surface: on the offset surface, closed-form lengths and shapes, the speed profile, timing, errors."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from defic_arm.errors import ConfigError
from defic_arm.surfaces import Cylinder, Mesh, Plane, Sphere, Surface, height_field
from defic_arm.targets.paths import (
    TRACE_STEP,
    Circle,
    Frame,
    Line,
    PathSpec,
    Raster,
    SpeedProfile,
    Waypoints,
    anchor_frame,
    check_on_surface,
    time_path,
)

LEVEL = 0.005  # [m] the tip's radius: paths run on the offset surface {d = LEVEL}
PLANE = Plane(point=[0.1, -0.2, 0.3], normal=[0.2, -0.3, 1.0])
HEADING = np.array([1.0, 0.5, 0.0])


def _bumps() -> Mesh:
    """A 9 x 9 height field of gentle bumps (slope at most 0.25) over [-0.1, 0.1]^2 m."""
    x = np.linspace(-0.1, 0.1, 9)
    X, Y = np.meshgrid(x, x)
    return height_field(x, x, 0.006 * np.sin(2 * np.pi * X / 0.2) * np.cos(2 * np.pi * Y / 0.2))


SURFACES: dict[str, tuple[Surface, list[float]]] = {  # each with the tool's start above it
    "plane": (PLANE, [0.12, -0.23, 0.6]),
    "sphere": (Sphere(center=[0.0, 0.0, 0.0], radius=0.08), [0.01, 0.02, 0.3]),
    "cylinder": (Cylinder(point=[0.0, 0.0, 0.0], axis=[1.0, 0.0, 0.0], radius=0.06, length=1.0), [0.0, 0.01, 0.3]),
    "height field": (_bumps(), [0.003, -0.004, 0.2]),
    "smoothed height field": (_bumps().smoothed(), [0.003, -0.004, 0.2]),
}
PATHS: dict[str, PathSpec] = {
    "line": Line(0.06),
    "circle": Circle(0.02),
    "raster": Raster(width=0.04, spacing=0.01, lines=3),
    "waypoints linear": Waypoints([[0.02, 0.0], [0.02, 0.02], [-0.01, 0.01]]),
    "waypoints spline": Waypoints([[0.02, 0.0], [0.02, 0.02], [-0.01, 0.01]], "spline"),
}


def _frame(surface: Surface, start, heading=HEADING) -> Frame:
    return anchor_frame(surface, np.asarray(start, dtype=float), LEVEL, heading)


def _on_plane(path: PathSpec):
    frame = _frame(PLANE, SURFACES["plane"][1])
    return frame, path.trace(PLANE, frame, LEVEL)


def _turn_angles(points: np.ndarray) -> np.ndarray:
    """The angle [rad] between successive segments of a polyline (K, 3)."""
    seg = np.diff(points, axis=0)
    seg /= np.linalg.norm(seg, axis=1, keepdims=True)
    return np.arccos(np.clip(np.sum(seg[1:] * seg[:-1], axis=1), -1.0, 1.0))


# --- traced on the offset surface -----------------------------------------------------------------------------


@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("surface", SURFACES)
def test_every_traced_point_lies_on_the_offset_surface(surface, path):
    """|d(x) - r| < 1e-9 m at every point, and the path starts at the anchor under the tool's start."""
    shape, start = SURFACES[surface]
    frame = _frame(shape, start)
    geometry = PATHS[path].trace(shape, frame, LEVEL)
    d = np.array([shape.signed_distance(p) for p in geometry.points])
    assert np.max(np.abs(d - LEVEL)) < 1e-9
    np.testing.assert_allclose(geometry.points[0], frame.point, atol=1e-12)


def test_anchor_frame_is_orthonormal_with_the_heading_projected_on_the_tangent_plane():
    frame = _frame(PLANE, SURFACES["plane"][1])
    n = PLANE.normal
    t1 = HEADING - (HEADING @ n) * n
    np.testing.assert_allclose(frame.normal, n, atol=1e-15)
    np.testing.assert_allclose(frame.t1, t1 / np.linalg.norm(t1), atol=1e-15)
    np.testing.assert_allclose(frame.t2, np.cross(n, frame.t1), atol=1e-15)
    assert PLANE.signed_distance(frame.point) == pytest.approx(LEVEL, abs=1e-15)


def test_default_heading_is_world_y_where_world_x_is_along_the_normal():
    wall = Plane(point=[0.5, 0.0, 0.0], normal=[-1.0, 0.0, 0.0])
    frame = anchor_frame(wall, np.array([0.2, 0.1, 0.3]), LEVEL)
    np.testing.assert_allclose(frame.t1, [0.0, 1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(frame.point, [0.5 - LEVEL, 0.1, 0.3], atol=1e-15)


def test_a_heading_along_the_normal_is_refused():
    with pytest.raises(
        ConfigError, match=r"path heading \[0\.0, 0\.0, 2\.0\] is along the surface normal \[0\.0, 0\.0, 1\.0\]"
    ):
        anchor_frame(Plane([0, 0, 0], [0, 0, 1]), np.array([0.0, 0.0, 0.1]), LEVEL, np.array([0.0, 0.0, 2.0]))


# --- closed forms on a plane ----------------------------------------------------------------------------------


def test_line_on_a_plane_runs_straight_along_the_heading_for_its_length():
    """Arc length = 0.06 m to 1e-9 relative; every point is anchor + s t1, to 1e-12 m."""
    frame, geometry = _on_plane(Line(0.06))
    assert geometry.length == pytest.approx(0.06, rel=1e-9)
    offsets = geometry.points - frame.point
    s = offsets @ frame.t1
    np.testing.assert_allclose(offsets, s[:, None] * frame.t1, atol=1e-12)
    assert s[-1] == pytest.approx(0.06, rel=1e-9)


def test_circle_on_a_plane_closes_after_one_turn_at_its_radius():
    """Closes to 1e-9 m, length 2 pi r to 1e-9 relative, every point r from anchor + r t2 to 1e-6 m.

    The trace is the regular polygon of N chords h = 2 pi r / N <= ds: every corner is at its circumradius
    R = h / (2 sin(h / 2r)) from anchor + R t2 (to 1e-12 m), R - r = r (h / r)^2 / 24 = 0.05 um for r = 5 cm.
    """
    r = 0.05
    frame, geometry = _on_plane(Circle(r))
    points = geometry.points
    h = 2 * math.pi * r / math.ceil(2 * math.pi * r / TRACE_STEP)
    R = h / (2 * math.sin(h / (2 * r)))
    np.testing.assert_allclose(points[-1], points[0], atol=1e-9)
    assert geometry.length == pytest.approx(2 * math.pi * r, rel=1e-9)
    np.testing.assert_allclose(np.linalg.norm(points - (frame.point + R * frame.t2), axis=1), R, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(points - (frame.point + r * frame.t2), axis=1), r, rtol=0, atol=1e-6)


def test_circle_turns_left_seen_from_outside():
    """((x_k - c) x (x_k+1 - c)) . n > 0 at every step: counter-clockwise about the outward normal."""
    frame, geometry = _on_plane(Circle(0.02, turns=0.75))
    rel = geometry.points - (frame.point + 0.02 * frame.t2)
    assert np.all(np.cross(rel[:-1], rel[1:]) @ frame.normal > 0)
    assert geometry.length == pytest.approx(0.75 * 2 * math.pi * 0.02, rel=1e-9)


@pytest.mark.parametrize("lines", [1, 2, 3, 4])
def test_raster_length_is_its_strokes_and_half_turns(lines):
    """lines * width + (lines - 1) * pi * spacing / 2, to 1e-9 relative."""
    _, geometry = _on_plane(Raster(width=0.04, spacing=0.01, lines=lines))
    assert geometry.length == pytest.approx(lines * 0.04 + (lines - 1) * math.pi * 0.01 / 2, rel=1e-9)


@pytest.mark.parametrize("lines", [2, 3, 4])
def test_raster_advances_one_spacing_per_turn_along_t2(lines):
    """It ends at (width if lines is odd else 0) t1 + (lines - 1) 2R t2, to 1e-12 m, with R the circumradius
    h / (2 sin(h / 2r)) of the turns' polygon (steps h = pi r / ceil(pi r / ds), r = spacing / 2)."""
    frame, geometry = _on_plane(Raster(width=0.04, spacing=0.01, lines=lines))
    r = 0.005
    h = math.pi * r / math.ceil(math.pi * r / TRACE_STEP)
    across = (lines - 1) * 2 * h / (2 * math.sin(h / (2 * r)))
    end = geometry.points[-1] - frame.point
    assert end @ frame.t1 == pytest.approx(0.04 if lines % 2 else 0.0, abs=1e-12)
    assert end @ frame.t2 == pytest.approx(across, abs=1e-12)
    assert across == pytest.approx((lines - 1) * 0.01, rel=(TRACE_STEP / r) ** 2 / 24 * 1.01)


def test_linear_waypoints_stop_at_each_point_on_straight_strokes():
    """One stroke per leg (the anchor first), each straight from point to point to 1e-12 m; the length is the
    polyline's, the corner between two legs their angle (90 degrees at (0.02, 0)), to 1e-9."""
    frame, geometry = _on_plane(PATHS["waypoints linear"])
    corners = np.vstack([frame.point, frame.to_world(PATHS["waypoints linear"].points)])
    assert len(geometry.strokes) == 3
    for stroke, a, b in zip(geometry.strokes, corners[:-1], corners[1:], strict=True):
        np.testing.assert_allclose(stroke[[0, -1]], [a, b], atol=1e-12)
        u = (stroke - a) @ (b - a) / np.linalg.norm(b - a) ** 2
        np.testing.assert_allclose(stroke, a + u[:, None] * (b - a), atol=1e-12)
        assert np.all(np.diff(u) > 0)
    assert geometry.length == pytest.approx(np.sum(np.linalg.norm(np.diff(corners, axis=0), axis=1)), rel=1e-12)
    leg1, leg2 = geometry.strokes[0][-1] - geometry.strokes[0][-2], geometry.strokes[1][1] - geometry.strokes[1][0]
    angle = math.acos(leg1 @ leg2 / np.linalg.norm(leg1) / np.linalg.norm(leg2))
    assert angle == pytest.approx(math.pi / 2, abs=1e-9)


def test_spline_waypoints_are_one_smooth_stroke_through_the_points():
    """One stroke from the anchor to the last point (1e-12 m), within ds of every waypoint, turning less than
    0.1 rad per step where the linear path turns by 90 degrees or more; longer than the polyline."""
    frame, spline = _on_plane(PATHS["waypoints spline"])
    _, linear = _on_plane(PATHS["waypoints linear"])
    corners = frame.to_world(PATHS["waypoints spline"].points)
    assert len(spline.strokes) == 1
    np.testing.assert_allclose(spline.points[[0, -1]], [frame.point, corners[-1]], atol=1e-12)
    for corner in corners:
        assert np.min(np.linalg.norm(spline.points - corner, axis=1)) < TRACE_STEP
    assert np.max(_turn_angles(spline.points)) < 0.1
    assert spline.length > linear.length


def test_world_waypoints_are_projected_onto_the_offset_surface():
    """(x, y, z) points off the surface: the path runs through x - (d(x) - r) n, to 1e-12 m."""
    frame = _frame(PLANE, SURFACES["plane"][1])
    world = frame.point + np.array([[0.02, 0.0, 0.01], [0.0, 0.03, -0.02]])
    geometry = Waypoints(world).trace(PLANE, frame, LEVEL)
    n = PLANE.normal
    projected = world - ((world - PLANE.point) @ n - LEVEL)[:, None] * n
    np.testing.assert_allclose([s[-1] for s in geometry.strokes], projected, atol=1e-12)


# --- on a sphere ----------------------------------------------------------------------------------------------

SPHERE, SPHERE_START = SURFACES["sphere"]
RHO = 0.08 + LEVEL  # [m] the offset sphere's radius


def test_line_on_a_sphere_is_a_great_circle():
    """Every point in the plane through the centre spanned by the anchor's normal and heading, to 1e-9 m; the k-th
    at the angle k atan(h / rho) ahead of the anchor: c + rho (cos(phi_k) n + sin(phi_k) t1), to 1e-12 m."""
    frame = _frame(SPHERE, SPHERE_START, [1.0, 0.3, 0.0])
    length = 0.2
    geometry = Line(length).trace(SPHERE, frame, LEVEL)
    np.testing.assert_allclose((geometry.points - SPHERE.center) @ np.cross(frame.normal, frame.t1), 0.0, atol=1e-9)
    steps = math.ceil(length / TRACE_STEP)
    phi = np.arange(steps + 1) * math.atan(length / steps / RHO)
    expected = SPHERE.center + RHO * (np.cos(phi)[:, None] * frame.normal + np.sin(phi)[:, None] * frame.t1)
    np.testing.assert_allclose(geometry.points, expected, rtol=0, atol=1e-12)


def test_line_on_a_sphere_is_as_long_as_asked():
    """Each step ``h`` along the tangent, projected back on the offset sphere of radius rho, is a chord of
    2 rho sin(atan(h / rho) / 2): the length is N times that (1e-12 relative), the asked length less a relative
    (h / rho)^2 3 / 8 < (ds / rho)^2 / 2 (2e-5 here)."""
    frame = _frame(SPHERE, SPHERE_START, [1.0, 0.3, 0.0])
    length = 0.2
    geometry = Line(length).trace(SPHERE, frame, LEVEL)
    steps = math.ceil(length / TRACE_STEP)
    h = length / steps
    assert geometry.length == pytest.approx(steps * 2 * RHO * math.sin(math.atan(h / RHO) / 2), rel=1e-12)
    assert geometry.length == pytest.approx(length, rel=(TRACE_STEP / RHO) ** 2 / 2)


# --- the speed profile ----------------------------------------------------------------------------------------

SPEED = SpeedProfile(speed=0.05, accel_time=0.4)
STROKES = {"long": 0.1, "short": 0.012}  # [m]: above and below speed * accel_time = 0.02 m


def _peak(length: float) -> float:
    return 0.05 if length > 0.05 * 0.4 else length / 0.4


@pytest.mark.parametrize("stroke", STROKES)
def test_speed_profile_duration(stroke):
    """2 T + (L / v - T) for a stroke that reaches the speed v, 2 T for a shorter one."""
    length = STROKES[stroke]
    expected = 2 * 0.4 + (length / 0.05 - 0.4 if stroke == "long" else 0.0)
    assert SPEED.duration(length) == pytest.approx(expected, abs=1e-15)


@pytest.mark.parametrize("stroke", STROKES)
def test_speed_profile_starts_and_ends_at_rest_covering_the_stroke(stroke):
    """s(0) = 0, s(T) = L, v(0) = v(T) = 0; before and after, at rest at the ends."""
    length = STROKES[stroke]
    total = SPEED.duration(length)
    s, v = SPEED.at(length, np.array([-1.0, 0.0, total, total + 1.0]))
    np.testing.assert_allclose(s, [0.0, 0.0, length, length], atol=1e-15)
    np.testing.assert_array_equal(v, 0.0)


@pytest.mark.parametrize("stroke", STROKES)
def test_speed_profile_peaks_at_the_speed_or_at_length_over_accel_time(stroke):
    length = STROKES[stroke]
    _, v = SPEED.at(length, np.linspace(0.0, SPEED.duration(length), 4001))
    assert np.max(v) == pytest.approx(_peak(length), abs=1e-15)
    assert _peak(length) == (0.05 if stroke == "long" else 0.012 / 0.4)


@pytest.mark.parametrize("stroke", STROKES)
def test_speed_profile_acceleration_is_bounded_by_pi_peak_over_2_accel_time(stroke):
    """max |dv/dt| by differences over 1e-5 s: pi v_peak / (2 T), reached, to 1e-6 relative."""
    length = STROKES[stroke]
    dt = 1e-5
    t = np.arange(0.0, SPEED.duration(length) + dt, dt)
    _, v = SPEED.at(length, t)
    accel = np.diff(v) / dt
    bound = math.pi * _peak(length) / (2 * 0.4)
    assert np.max(np.abs(accel)) <= bound * (1 + 1e-6)
    assert np.max(np.abs(accel)) == pytest.approx(bound, rel=1e-6)


@pytest.mark.parametrize("stroke", STROKES)
def test_speed_profile_arc_length_is_the_integral_of_the_speed(stroke):
    """s(t) = trapezoid integral of v from 0, within its error bound duration dt^2 max|v''| / 12."""
    length = STROKES[stroke]
    dt = 1e-4
    t = np.arange(0.0, SPEED.duration(length) + dt / 2, dt)
    s, v = SPEED.at(length, t)
    integral = np.concatenate([[0.0], np.cumsum((v[1:] + v[:-1]) * dt / 2)])
    tol = t[-1] * dt**2 * _peak(length) * (math.pi / 0.4) ** 2 / 2 / 12
    np.testing.assert_allclose(integral, s, rtol=0, atol=tol)


# --- timing ---------------------------------------------------------------------------------------------------

TIMED = {  # (surface, path, tolerance [m/s] of the central difference at dt = 0.5 ms)
    "circle on the plane": ("plane", Circle(0.02), 1e-6),
    "linear waypoints on the plane": ("plane", PATHS["waypoints linear"], 1e-6),
    "spline waypoints on the plane": ("plane", PATHS["waypoints spline"], 1e-6),
    "line on the sphere": ("sphere", Line(0.1), 1e-6),
    "raster on the cylinder": ("cylinder", PATHS["raster"], 1e-5),
}


@pytest.mark.parametrize("case", TIMED)
def test_time_path_velocity_is_the_derivative_of_the_position(case):
    """(x_k+1 - x_k-1) / 2 dt = v_k to dt^2 max|x'''| / 6, with |x'''| ~ pi^2 v / (2 T^2) + v^3 kappa^2 < 2 m/s^3
    here: under 2e-7 m/s at dt = 0.5 ms, tolerance 1e-6. A raster's curvature jumps by 2 / spacing where a stroke
    meets a turn, spread over one step ds by the spline through its trace: |x'''| ~ v^3 (2 / spacing) / ds = 50 m/s^3,
    2e-6 m/s, tolerance 1e-5."""
    surface_name, path, tol = TIMED[case]
    surface, start = SURFACES[surface_name]
    geometry = path.trace(surface, _frame(surface, start), LEVEL)
    dt = 5e-4
    ref = time_path(geometry, surface, SpeedProfile(0.05, 0.4), dt)
    fd = (ref.position[2:] - ref.position[:-2]) / (2 * dt)
    np.testing.assert_allclose(ref.velocity[1:-1], fd, rtol=0, atol=tol)


def test_time_path_runs_from_the_anchor_to_the_end_stopping_between_strokes():
    """Rows dt apart; at rest at each stroke's end; the arc covered ends at the path's length (1e-12 m); the
    duration is that of the strokes' profiles, each rounded up to a whole tick."""
    frame, geometry = _on_plane(PATHS["waypoints linear"])
    dt = 1e-3
    ref = time_path(geometry, PLANE, SPEED, dt)
    lengths = [float(np.sum(np.linalg.norm(np.diff(s, axis=0), axis=1))) for s in geometry.strokes]
    ticks = [math.ceil(SPEED.duration(length) / dt) for length in lengths]
    assert len(ref.position) == sum(ticks) + 1
    np.testing.assert_allclose(ref.position[[0, -1]], [frame.point, geometry.points[-1]], atol=1e-12)
    assert ref.arc[-1] == pytest.approx(geometry.length, abs=1e-12)
    assert np.all(np.diff(ref.arc) >= 0)
    np.testing.assert_array_equal(ref.velocity[np.cumsum([0, *ticks])], 0.0)
    np.testing.assert_allclose(ref.normal, np.tile(PLANE.normal, (len(ref.position), 1)), atol=1e-15)


# --- bounded surfaces -----------------------------------------------------------------------------------------

CYLINDER = Cylinder(point=[0.0, 0.0, 0.0], axis=[1.0, 0.0, 0.0], radius=0.05, length=0.2)


@pytest.mark.parametrize("length", [0.05, 0.1])
def test_check_on_surface_accepts_a_path_within_the_cylinders_length(length):
    """Along the axis from the middle: up to half the length, the end itself included."""
    frame = _frame(CYLINDER, [0.0, 0.0, 0.3], [1.0, 0.0, 0.0])
    geometry = Line(length).trace(CYLINDER, frame, LEVEL)
    assert geometry.points[-1] @ CYLINDER.axis == pytest.approx(length, abs=1e-12)
    check_on_surface(geometry, CYLINDER, LEVEL)


def test_check_on_surface_refuses_a_path_past_the_cylinders_end():
    frame = _frame(CYLINDER, [0.0, 0.0, 0.3], [1.0, 0.0, 0.0])
    geometry = Line(0.11).trace(CYLINDER, frame, LEVEL)
    with pytest.raises(
        ConfigError, match=r"reaches \+0\.1005 m along the axis .* beyond the cylinder's half length 0\.1 m"
    ):
        check_on_surface(geometry, CYLINDER, LEVEL)


PATCH = height_field(np.linspace(-0.05, 0.05, 6), np.linspace(-0.05, 0.05, 6), np.zeros((6, 6)))


def test_check_on_surface_accepts_a_path_over_the_mesh():
    """A raster over [0, 0.045] x [0, 0.03] m (the turns reach 0.005 m past the strokes) of the 0.1 m square patch
    centred on the origin; to 0.1 mm (the turns' polygons are wider than their circles by 2 r (h / r)^2 / 24)."""
    frame = _frame(PATCH, [0.0, 0.0, 0.1], [1.0, 0.0, 0.0])
    geometry = Raster(width=0.04, spacing=0.01, lines=4).trace(PATCH, frame, LEVEL)
    np.testing.assert_allclose(geometry.points.max(axis=0), [0.04 + 0.005, 0.03, LEVEL], atol=1e-4)
    check_on_surface(geometry, PATCH, LEVEL)


def test_check_on_surface_refuses_a_path_off_the_meshs_edge():
    """Past the edge at x = 0.05 the tip's centre rolls over it, tilted asin((x - 0.05) / r) from the face normal:
    the first point tilted more than 20 degrees is named."""
    frame = _frame(PATCH, [0.0, 0.0, 0.1], [1.0, 0.0, 0.0])
    geometry = Line(0.06).trace(PATCH, frame, LEVEL)
    beyond = geometry.points[geometry.points[:, 0] > 0.05 + LEVEL * math.sin(math.radians(20.0))][0]
    with pytest.raises(ConfigError, match=re.escape(f"leaves the mesh near {np.round(beyond, 4).tolist()!r} m")):
        check_on_surface(geometry, PATCH, LEVEL)


# --- waypoint files and bad inputs ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "points"),
    [
        ("0.01, 0.0\n0.01,0.02\n", [[0.01, 0.0], [0.01, 0.02]]),
        ("u [m],v [m]\n# a comment\n\n0.01,0.0\n0.01,0.02\n", [[0.01, 0.0], [0.01, 0.02]]),
        ("x,y,z\n0.1,0.2,0.3\n", [[0.1, 0.2, 0.3]]),
    ],
    ids=["uv", "uv with a header", "xyz with a header"],
)
def test_waypoints_from_csv_reads_rows_with_or_without_a_header(text, points, tmp_path):
    path = tmp_path / "path.csv"
    path.write_text(text)
    waypoints = Waypoints.from_csv(path, "spline")
    np.testing.assert_array_equal(waypoints.points, points)
    assert waypoints.describe() == {
        "kind": "waypoints",
        "points": points,
        "interpolation": "spline",
        "file": str(path.resolve()),
    }


@pytest.mark.parametrize(
    ("text", "line"),
    [
        ("0.0,0.0\n0.01,oops\n", 2),
        ("u,v\n0.0,0.0\n0.01\n", 3),
        ("0.0,0.0\n# ok\n0.1,0.2,0.3\n", 3),
        ("0.0,0.0,0.0,0.0\n0.01,0.0\n", 1),
        ("0.0,0.0\nu,v\n", 2),
    ],
    ids=["not a number", "one column", "columns change", "a first row of four numbers", "a header after the data"],
)
def test_waypoints_from_csv_names_the_line_that_does_not_parse(text, line, tmp_path):
    path = tmp_path / "path.csv"
    path.write_text(text)
    with pytest.raises(ConfigError, match=rf"path\.csv' line {line}: expected 2 \(u, v\) or 3 \(x, y, z\) numbers"):
        Waypoints.from_csv(path)


def _trace_on_plane(waypoints: Waypoints) -> None:
    _on_plane(waypoints)


@pytest.mark.parametrize(
    ("build", "message"),
    [
        pytest.param(lambda: Line(0.0), r"path length must be > 0, got 0\.0", id="zero length"),
        pytest.param(lambda: Line(float("nan")), r"path length must be finite, got nan", id="nan length"),
        pytest.param(lambda: Circle(-0.02), r"path radius must be > 0, got -0\.02", id="negative radius"),
        pytest.param(lambda: Circle(0.02, turns=0), r"path turns must be > 0, got 0\.0", id="no turns"),
        pytest.param(lambda: Raster(0.04, 0.01, 0), r"raster lines must be >= 1, got 0", id="no lines"),
        pytest.param(
            lambda: Raster(0.04, 0.01, 2.5), r"raster lines must be a whole number, got 2\.5", id="half a line"
        ),
        pytest.param(lambda: Raster(0.04, -0.01, 2), r"raster spacing must be > 0, got -0\.01", id="negative spacing"),
        pytest.param(lambda: Raster(0.0, 0.01, 2), r"raster width must be > 0, got 0\.0", id="zero width"),
        pytest.param(
            lambda: Waypoints([[0.0, 0.0, 0.0, 0.0]]),
            r"waypoints must be a \(K, 2\) or \(K, 3\) table \[m\], got shape \(1, 4\)",
            id="four columns",
        ),
        pytest.param(
            lambda: Waypoints([[0.0, float("inf")]]),
            r"waypoints must be finite, got \[\[0\.0, inf\]\]",
            id="infinite point",
        ),
        pytest.param(
            lambda: Waypoints([["a", "b"]]),
            r"waypoints must be rows of 2 or 3 numbers \[m\], got \[\['a', 'b'\]\]",
            id="strings",
        ),
        pytest.param(
            lambda: Waypoints([[0.01, 0.0]], "cubic"),
            r"waypoints interpolation must be one of 'linear', 'spline'; got 'cubic'",
            id="unknown interpolation",
        ),
        pytest.param(
            lambda: Waypoints.from_csv("/no/such/path.csv"),
            r"waypoint file not found: '/no/such/path\.csv'",
            id="missing file",
        ),
        pytest.param(
            lambda: _trace_on_plane(Waypoints([[0.0, 0.0]])), r"waypoints must lead somewhere", id="only the anchor"
        ),
        pytest.param(
            lambda: _trace_on_plane(Waypoints([[0.01, 0.0], [0.01, 5e-5]])),
            r"within 0\.1 mm of each other",
            id="repeated point",
        ),
        pytest.param(lambda: SpeedProfile(0.0), r"path speed must be > 0, got 0\.0", id="zero speed"),
        pytest.param(
            lambda: SpeedProfile(0.05, accel_time=-0.1),
            r"path accel_time must be > 0, got -0\.1",
            id="negative accel_time",
        ),
    ],
)
def test_bad_path_inputs_are_refused_naming_the_value(build, message):
    with pytest.raises(ConfigError, match=message):
        build()
