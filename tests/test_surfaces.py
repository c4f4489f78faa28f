"""Surfaces: the normal is the distance's gradient, closed-form distances, support, placement, meshes, errors."""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from defic_arm.errors import ConfigError
from defic_arm.surfaces import Box, Cylinder, Mesh, Plane, Sphere, Surface, height_field, surface_from_description

EPS = 1e-6  # [m] central-difference step
KINDS = ("plane", "sphere", "cylinder", "box", "height_field", "obj")

# the tetrahedron x, y, z >= 0, x + y + z <= EDGE, its faces wound counter-clockwise seen from outside
EDGE = 0.125  # [m], exact in float32 (the OBJ loader reads single precision)
TETRA_OBJ = f"""# a corner of a cube, cut by x + y + z = {EDGE}
v 0 0 0
v {EDGE} 0 0
v 0 {EDGE} 0
v 0 0 {EDGE}
f 1 3 2
f 1 2 4
f 1 4 3
f 2 3 4
"""


def _bumps() -> Mesh:
    """A 9 x 7 height field of gentle bumps (at most 0.3 of slope) over [-0.1, 0.1] x [-0.08, 0.08] m."""
    x, y = np.linspace(-0.1, 0.1, 9), np.linspace(-0.08, 0.08, 7)
    X, Y = np.meshgrid(x, y)
    return height_field(x, y, 0.008 * np.sin(2 * np.pi * X / 0.2) * np.cos(2 * np.pi * Y / 0.16) + 0.002 * X / 0.1)


def _tetra_file(tmp_path: Path) -> Path:
    path = tmp_path / "tetra.obj"
    path.write_text(TETRA_OBJ)
    return path


def _surface(kind: str, tmp_path: Path) -> Surface:
    """One surface of each kind, placed and turned off the world axes."""
    if kind == "plane":
        return Plane(point=[0.1, -0.2, 0.3], normal=[0.2, -0.3, 1.0])
    if kind == "sphere":
        return Sphere(center=[0.1, 0.0, 0.2], radius=0.05)
    if kind == "cylinder":
        return Cylinder(point=[0.0, 0.1, 0.2], axis=[1.0, 0.5, 0.2], radius=0.04, length=0.5)
    if kind == "box":
        return Box(center=[0.1, -0.1, 0.2], size=[0.2, 0.1, 0.06], rpy=[0.3, -0.2, 0.5])
    if kind == "height_field":
        return _bumps()
    return Mesh.from_file(_tetra_file(tmp_path))


def _unit(rng: np.random.Generator, n: int) -> np.ndarray:
    u = rng.normal(size=(n, 3))
    return u / np.linalg.norm(u, axis=1, keepdims=True)


def _tetra_inside_depths(p: np.ndarray) -> np.ndarray:
    """Distances (4,) of ``p`` inside the tetrahedron to its four face planes."""
    return np.array([p[0], p[1], p[2], (EDGE - p.sum()) / math.sqrt(3.0)])


def _points(kind: str, surface: Surface, rng: np.random.Generator, n: int = 24) -> np.ndarray:
    """Seeded points (n, 3) where the signed distance is differentiable, at least 1 mm from its kinks.

    A box's and a closed mesh's distances have kinks inside (where two faces are equally near): inside points
    are kept only if the nearest face is nearer than the next by 1 mm. Outside a convex body the distance is
    C1 everywhere. Over a height field of gentle bumps the points are within 1 cm above or below the sheet,
    where the nearest point is unique except on the sheets rising from its creases, of zero measure.
    """
    if kind == "plane":
        return surface.point + rng.uniform(-0.1, 0.1, size=(n, 3))
    if kind == "sphere":
        return surface.center + _unit(rng, n) * rng.uniform(0.2, 3.0, size=(n, 1)) * surface.radius
    if kind == "cylinder":
        radial = _unit(rng, n)
        radial -= (radial @ surface.axis)[:, None] * surface.axis
        radial /= np.linalg.norm(radial, axis=1, keepdims=True)
        along = rng.uniform(-0.2, 0.2, size=(n, 1)) * surface.axis
        return surface.point + along + radial * rng.uniform(0.2, 3.0, size=(n, 1)) * surface.radius
    out: list[np.ndarray] = []
    while len(out) < n:
        if kind == "box":
            x = rng.uniform(-1.5, 1.5, size=3) * surface.size / 2
            p = surface.center + surface.rotation @ x
            e = np.sort(np.abs(x) - surface.size / 2)
            keep = e[-1] > 1e-3 or (e[-1] < -1e-3 and e[-1] - e[-2] > 1e-3)
        elif kind == "height_field":
            xy = rng.uniform([-0.07, -0.05], [0.07, 0.05])
            p = np.array([*xy, _sheet_height(surface, xy) + rng.choice([-1, 1]) * rng.uniform(1e-3, 1e-2)])
            keep = True
        else:  # the tetrahedron
            p = rng.uniform(-0.05, 0.15, size=3)
            depth = np.sort(_tetra_inside_depths(p))
            inside = depth[0] > 0
            keep = (inside and depth[0] > 1e-3 and depth[1] - depth[0] > 1e-3) or (
                not inside and surface.signed_distance(p) > 1e-3
            )
        if keep:
            out.append(p)
    return np.array(out)


def _sheet_height(mesh: Mesh, xy: np.ndarray) -> float:
    """The height of a height field's sheet over ``xy`` (2,): the linear interpolation on its triangle."""
    for tri in mesh.triangles:
        a, b, c = mesh.vertices[tri]
        m = np.column_stack([b[:2] - a[:2], c[:2] - a[:2]])
        w1, w2 = np.linalg.solve(m, xy - a[:2])
        if min(w1, w2, 1 - w1 - w2) >= -1e-12:
            return float(a[2] + w1 * (b[2] - a[2]) + w2 * (c[2] - a[2]))
    raise AssertionError(f"{xy} is not over the height field")


def _closest_on_triangle(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """The point of triangle abc nearest to p (Ericson, Real-Time Collision Detection, 5.1.5): the reference."""
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = ab @ ap, ac @ ap
    if d1 <= 0 and d2 <= 0:
        return a
    bp = p - b
    d3, d4 = ab @ bp, ac @ bp
    if d3 >= 0 and d4 <= d3:
        return b
    vc = d1 * d4 - d3 * d2
    if vc <= 0 and d1 >= 0 and d3 <= 0:
        return a + d1 / (d1 - d3) * ab
    cp = p - c
    d5, d6 = ab @ cp, ac @ cp
    if d6 >= 0 and d5 <= d6:
        return c
    vb = d5 * d2 - d1 * d6
    if vb <= 0 and d2 >= 0 and d6 <= 0:
        return a + d2 / (d2 - d6) * ac
    va = d3 * d6 - d5 * d4
    if va <= 0 and d4 - d3 >= 0 and d5 - d6 >= 0:
        return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b)
    den = 1.0 / (va + vb + vc)
    return a + ab * (vb * den) + ac * (vc * den)


def _brute_distance(mesh: Mesh, p: np.ndarray) -> float:
    """Unsigned distance of ``p`` to the mesh: the minimum over every triangle."""
    return min(float(np.linalg.norm(p - _closest_on_triangle(p, *mesh.vertices[t]))) for t in mesh.triangles)


# --- the normal is the gradient of the signed distance --------------------------------------------------------


@pytest.mark.parametrize("kind", KINDS)
def test_normal_is_the_central_difference_gradient_of_the_distance(kind, rng, tmp_path):
    """d(p + e) - d(p - e) = 2 n . e + O(e^3): each component within 1e-6 at a 1e-6 m step."""
    surface = _surface(kind, tmp_path)
    for p in _points(kind, surface, rng):
        grad = np.array(
            [
                (surface.signed_distance(p + EPS * e) - surface.signed_distance(p - EPS * e)) / (2 * EPS)
                for e in np.eye(3)
            ]
        )
        np.testing.assert_allclose(surface.normal_at(p), grad, atol=1e-6, err_msg=f"at {p.tolist()}")


@pytest.mark.parametrize("kind", KINDS)
def test_normal_is_a_unit_vector(kind, rng, tmp_path):
    surface = _surface(kind, tmp_path)
    for p in _points(kind, surface, rng):
        assert np.linalg.norm(surface.normal_at(p)) == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("kind", KINDS)
def test_closest_point_is_on_the_surface_at_the_distance_along_the_normal(kind, rng, tmp_path):
    """c = closest_point(p): d(c) = 0, |p - c| = |d(p)| and c + d(p) n(p) = p, to 1e-12 m."""
    surface = _surface(kind, tmp_path)
    for p in _points(kind, surface, rng):
        d, n = surface.query(p)
        c = surface.closest_point(p)
        assert surface.signed_distance(c) == pytest.approx(0.0, abs=1e-12)
        assert np.linalg.norm(p - c) == pytest.approx(abs(d), abs=1e-12)
        np.testing.assert_allclose(c + d * n, p, atol=1e-12)


# --- closed forms ---------------------------------------------------------------------------------------------


def test_plane_distance_is_n_dot_p_minus_p0(rng):
    plane = Plane(point=[0.1, -0.2, 0.3], normal=[0.2, -0.3, 1.0])
    n = np.array([0.2, -0.3, 1.0]) / np.linalg.norm([0.2, -0.3, 1.0])
    for p in rng.uniform(-1, 1, size=(20, 3)):
        d, normal = plane.query(p)
        assert d == pytest.approx(n @ (p - [0.1, -0.2, 0.3]), abs=1e-15)
        np.testing.assert_allclose(normal, n, atol=1e-15)


def test_sphere_distance_is_the_distance_to_the_centre_minus_the_radius(rng):
    sphere = Sphere(center=[0.1, 0.0, 0.2], radius=0.05)
    for p in rng.uniform(-0.5, 0.5, size=(20, 3)):
        r = np.linalg.norm(p - sphere.center)
        d, n = sphere.query(p)
        assert d == pytest.approx(r - 0.05, abs=1e-15)
        np.testing.assert_allclose(n, (p - sphere.center) / r, atol=1e-15)


def test_cylinder_distance_is_the_radial_distance_minus_the_radius_at_any_height(rng):
    axis = np.array([1.0, 0.5, 0.2]) / np.linalg.norm([1.0, 0.5, 0.2])
    cylinder = Cylinder(point=[0.0, 0.1, 0.2], axis=axis, radius=0.04)
    for p in rng.uniform(-0.5, 0.5, size=(20, 3)):
        rho = (p - cylinder.point) - ((p - cylinder.point) @ axis) * axis
        d, n = cylinder.query(p)
        assert d == pytest.approx(np.linalg.norm(rho) - 0.04, abs=1e-15)
        np.testing.assert_allclose(n, rho / np.linalg.norm(rho), atol=1e-14)
        assert cylinder.signed_distance(p + rng.uniform(-10, 10) * axis) == pytest.approx(d, abs=1e-14)


_HALF = np.array([0.1, 0.05, 0.03])


@pytest.mark.parametrize(
    ("local", "distance", "normal_local"),
    [
        pytest.param([0.1 + 0.01, 0.0, 0.0], 0.01, [1, 0, 0], id="off a face centre"),
        pytest.param([0.02, -0.05 - 0.004, 0.01], 0.004, [0, -1, 0], id="off a face, away from its centre"),
        pytest.param([0.1 + 0.003, 0.05 + 0.004, 0.0], 0.005, [0.6, 0.8, 0], id="off an edge"),
        pytest.param([-0.1 - 0.002, 0.05 + 0.003, -0.03 - 0.006], 0.007, [-2 / 7, 3 / 7, -6 / 7], id="off a corner"),
        pytest.param([0.0, 0.0, 0.0], -0.03, [0, 0, 1], id="the centre (nearest the +z face)"),
        pytest.param([0.09, 0.01, -0.005], -0.01, [1, 0, 0], id="inside, nearest the +x face"),
        pytest.param([0.1, 0.0, 0.0], 0.0, [1, 0, 0], id="on a face"),
    ],
)
def test_box_distance_is_the_exact_box_distance_at_known_points(local, distance, normal_local):
    """Face: the offset; edge and corner: the norm of the offsets (3-4-5 and 2-3-6-7); inside: minus the depth."""
    box = Box(center=[0.1, -0.1, 0.2], size=2 * _HALF, rpy=[0.3, -0.2, 0.5])
    R = pin.rpy.rpyToMatrix(0.3, -0.2, 0.5)
    d, n = box.query(box.center + R @ np.array(local))
    assert d == pytest.approx(distance, abs=1e-15)
    np.testing.assert_allclose(n, R @ np.array(normal_local, dtype=float), atol=1e-14)


def test_mesh_distance_is_the_distance_to_the_nearest_triangle(rng):
    """Against a brute-force minimum over every triangle, to 1e-12 m; positive above the sheet, negative under."""
    mesh = _bumps()
    for p in _points("height_field", mesh, rng):
        d = mesh.signed_distance(p)
        assert abs(d) == pytest.approx(_brute_distance(mesh, p), abs=1e-12)
        assert np.sign(d) == np.sign(p[2] - _sheet_height(mesh, p[:2]))


def test_closed_mesh_signed_distance_matches_the_tetrahedron(rng, tmp_path):
    """Inside: minus the depth below the nearest face; outside: the brute-force distance; to 1e-12 m."""
    mesh = Mesh.from_file(_tetra_file(tmp_path))
    for p in rng.uniform(-0.05, 0.15, size=(60, 3)):
        depth = _tetra_inside_depths(p)
        expected = -depth.min() if depth.min() > 0 else _brute_distance(mesh, p)
        assert mesh.signed_distance(p) == pytest.approx(expected, abs=1e-12), f"at {p.tolist()}"


@pytest.mark.parametrize("lean", [0.0, 0.2, 0.4])
def test_a_point_just_outside_an_edge_is_outside(lean, tmp_path):
    """1 cm off each of the tetrahedron's 6 edges, at 5 places along it, along one face's normal tilted by ``lean``
    toward the other's: d = 0.01 m and n the direction out, to 1e-12. At its three 55-degree edges the other face's
    normal points away from such a point: the sign comes from the edge's pseudonormal, not from one face."""
    mesh = Mesh.from_file(_tetra_file(tmp_path))
    normals = mesh.triangle_normals
    for i, j in itertools.combinations(range(4), 2):
        a, b = (f for f, tri in enumerate(mesh.triangles) if i in tri and j in tri)
        for face, other in ((a, b), (b, a)):
            out = (normals[face] + lean * normals[other]) / np.linalg.norm(normals[face] + lean * normals[other])
            for s in (0.2, 0.35, 0.5, 0.65, 0.8):
                p = (1 - s) * mesh.vertices[i] + s * mesh.vertices[j] + 0.01 * out
                d, n = mesh.query(p)
                assert d == pytest.approx(0.01, abs=1e-12), f"at {p.tolist()}"
                np.testing.assert_allclose(n, out, atol=1e-12)


# --- support, translation, description ------------------------------------------------------------------------


def _sphere_samples(sphere: Sphere, rng: np.random.Generator) -> np.ndarray:
    return sphere.center + sphere.radius * _unit(rng, 4000)


def _box_corners(box: Box) -> np.ndarray:
    signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], dtype=float)
    return box.center + (signs * box.size / 2) @ box.rotation.T


@pytest.mark.parametrize("kind", ["sphere", "box", "height_field", "obj"])
def test_support_is_the_surface_point_lowest_along_the_direction(kind, rng, tmp_path):
    """u . support(u) = min over the surface of u . x (sphere: c . u - R, to 1e-15 and below 4000 samples; box
    and mesh: the lowest of their vertices, where a linear function is least), and support(u) is on it."""
    surface = _surface(kind, tmp_path)
    for u in _unit(rng, 12):
        s = surface.support(u)
        assert surface.signed_distance(s) == pytest.approx(0.0, abs=1e-12)
        if kind == "sphere":
            assert u @ s == pytest.approx(u @ surface.center - surface.radius, abs=1e-15)
            assert u @ s <= np.min(_sphere_samples(surface, rng) @ u)
        else:
            vertices = _box_corners(surface) if kind == "box" else surface.vertices
            assert u @ s == pytest.approx(np.min(vertices @ u), abs=1e-15)


def test_mesh_support_among_tied_vertices_is_the_one_nearest_the_middle():
    """A flat 5 x 7 grid approached from above: every vertex ties, the centre vertex (0.02, -0.01, 0.05) wins."""
    flat = height_field(np.linspace(-0.02, 0.06, 5), np.linspace(-0.04, 0.02, 7), np.full((7, 5), 0.05))
    np.testing.assert_allclose(flat.support(np.array([0.0, 0.0, -1.0])), [0.02, -0.01, 0.05], atol=1e-15)


def test_plane_support_is_its_reference_point(rng):
    plane = Plane(point=[0.1, -0.2, 0.3], normal=[0.2, -0.3, 1.0])
    for u in _unit(rng, 3):
        np.testing.assert_array_equal(plane.support(u), [0.1, -0.2, 0.3])


def test_cylinder_support_faces_the_approach_at_the_reference_height(rng):
    """support(u) is on the face, level with ``point`` along the axis, its normal against u's transverse part."""
    cylinder = _surface("cylinder", Path())
    for u in _unit(rng, 8):
        s = cylinder.support(u)
        across = u - (u @ cylinder.axis) * cylinder.axis
        assert cylinder.signed_distance(s) == pytest.approx(0.0, abs=1e-15)
        assert (s - cylinder.point) @ cylinder.axis == pytest.approx(0.0, abs=1e-15)
        np.testing.assert_allclose(cylinder.normal_at(s), -across / np.linalg.norm(across), atol=1e-12)


def test_cylinder_cannot_be_approached_along_its_axis():
    cylinder = _surface("cylinder", Path())
    with pytest.raises(ConfigError, match="cannot be approached along its own axis"):
        cylinder.support(-cylinder.axis)


@pytest.mark.parametrize("kind", KINDS)
def test_translated_moves_the_distance_field(kind, rng, tmp_path):
    """d_moved(p + o) = d(p) and n_moved(p + o) = n(p), to 1e-12."""
    surface = _surface(kind, tmp_path)
    offset = np.array([0.013, -0.021, 0.008])
    moved = surface.translated(offset)
    for p in _points(kind, surface, rng):
        d, n = surface.query(p)
        d_moved, n_moved = moved.query(p + offset)
        assert d_moved == pytest.approx(d, abs=1e-12)
        np.testing.assert_allclose(n_moved, n, atol=1e-12)


@pytest.mark.parametrize("kind", [*KINDS, "obj placed", "obj placed and translated"])
def test_describe_round_trips_through_json_to_the_same_distances(kind, rng, tmp_path):
    """surface_from_description(json(describe())) has the same distances, to 1e-12 m; a file mesh keeps its pose."""
    if kind.startswith("obj placed"):
        surface = Mesh.from_file(_tetra_file(tmp_path), scale=2.0, position=[0.3, -0.1, 0.2], rpy=[0.1, 0.2, 0.3])
        if kind.endswith("translated"):
            surface = surface.translated([0.0, 0.0, 0.05])
        points = surface.vertices.mean(axis=0) + rng.uniform(-0.3, 0.3, size=(24, 3))
    else:
        surface = _surface(kind, tmp_path)
        points = _points(kind, surface, rng)
    rebuilt = surface_from_description(json.loads(json.dumps(surface.describe())))
    assert type(rebuilt) is type(surface)
    for p in points:
        assert rebuilt.signed_distance(p) == pytest.approx(surface.signed_distance(p), abs=1e-12)


# --- meshes ---------------------------------------------------------------------------------------------------


def test_height_field_triangles_all_face_up():
    assert np.all(_bumps().triangle_normals[:, 2] > 0)


def test_up_turns_every_triangle_to_face_it():
    """Two triangles wound clockwise seen from +z face -z; with up = +z they face +z, their winding reversed."""
    V = np.array([[0, 0, 0], [0.1, 0, 0], [0.1, 0.1, 0], [0, 0.1, 0]], dtype=float)
    T = np.array([[0, 2, 1], [0, 3, 2]])
    as_wound, facing_up = Mesh(V, T), Mesh(V, T, up=[0, 0, 1])
    np.testing.assert_array_equal(as_wound.triangle_normals, [[0, 0, -1], [0, 0, -1]])
    np.testing.assert_array_equal(facing_up.triangle_normals, [[0, 0, 1], [0, 0, 1]])
    np.testing.assert_array_equal(facing_up.triangles, T[:, ::-1])
    above = np.array([0.03, 0.06, 0.02])
    assert as_wound.signed_distance(above) == pytest.approx(-0.02, abs=1e-15)
    assert facing_up.signed_distance(above) == pytest.approx(0.02, abs=1e-15)


def _valley() -> Mesh:
    """z = 0.3 |x|: a crease along y at x = 0 between faces tilted by atan(0.3) either way."""
    x, y = np.linspace(-0.1, 0.1, 5), np.linspace(-0.1, 0.1, 5)
    return height_field(x, y, 0.3 * np.abs(np.meshgrid(x, y)[0]))


@pytest.mark.parametrize("make", [_bumps, _valley], ids=["bumps", "valley"])
def test_smoothed_mesh_keeps_the_distance(make, rng):
    mesh = make()
    smooth = mesh.smoothed()
    for p in _points("height_field", mesh, rng):
        assert smooth.signed_distance(p) == mesh.signed_distance(p)


@pytest.mark.parametrize("make", [_bumps, _valley], ids=["bumps", "valley"])
def test_smoothed_normal_is_within_the_dihedral_angle_of_the_face_normal(make, rng):
    """angle(n_smooth, n_face) <= the largest angle between n_face and a face sharing a corner with it (+1e-9)."""
    mesh = make()
    smooth = mesh.smoothed()
    normals = mesh.triangle_normals
    for p in _points("height_field", mesh, rng):
        tri = mesh.nearest_triangle(p)
        neighbours = np.any(np.isin(mesh.triangles, mesh.triangles[tri]), axis=1)
        bound = np.max(np.arccos(np.clip(normals[neighbours] @ normals[tri], -1, 1)))
        n = smooth.normal_at(p)
        assert np.linalg.norm(n) == pytest.approx(1.0, abs=1e-12)
        assert math.acos(min(1.0, n @ normals[tri])) <= bound + 1e-9


def test_smoothed_normal_is_continuous_across_an_interior_edge():
    """1e-6 m apart across the valley's crease, 1e-8 m above it: the raw normals differ by the dihedral angle
    (|n_left - n_right| = 2 sin(atan 0.3)), the smoothed ones by less than 1e-4."""
    mesh = _valley()
    smooth = mesh.smoothed()
    left, right = (np.array([s * 0.5e-6, 0.013, 0.3 * 0.5e-6 + 1e-8]) for s in (-1, 1))
    raw_jump = np.linalg.norm(mesh.normal_at(left) - mesh.normal_at(right))
    smooth_jump = np.linalg.norm(smooth.normal_at(left) - smooth.normal_at(right))
    assert raw_jump == pytest.approx(2 * math.sin(math.atan(0.3)), abs=1e-9)
    assert smooth_jump < 1e-4


# --- bad inputs -----------------------------------------------------------------------------------------------

_SQUARE = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]


@pytest.mark.parametrize(
    ("build", "message"),
    [
        pytest.param(
            lambda: Plane([0, 0, 0], [0, 0, 0]),
            r"plane normal must be a non-zero 3-vector, got \[0.0, 0.0, 0.0\]",
            id="zero normal",
        ),
        pytest.param(
            lambda: Plane([0, 0, float("nan")], [0, 0, 1]),
            r"plane point must be finite, got \[0.0, 0.0, nan\]",
            id="nan point",
        ),
        pytest.param(lambda: Sphere([0, 0, 0], -0.1), r"sphere radius must be > 0, got -0.1", id="negative radius"),
        pytest.param(lambda: Sphere([0, 0], 0.1), r"sphere center must have 3 entries, got 2", id="2-d centre"),
        pytest.param(
            lambda: Cylinder([0, 0, 0], [0, 0, 1], 0.0), r"cylinder radius must be > 0, got 0.0", id="zero radius"
        ),
        pytest.param(
            lambda: Cylinder([0, 0, 0], [0, 0, 1], 0.1, length=-1),
            r"cylinder length must be > 0, got -1.0",
            id="negative length",
        ),
        pytest.param(
            lambda: Box([0, 0, 0], [0.1, 0.0, 0.1]),
            r"box size must hold 3 edge lengths > 0 \[m\], got \[0.1, 0.0, 0.1\]",
            id="zero size",
        ),
        pytest.param(lambda: Box([0, 0, 0], [0.1, -0.2, 0.1]), r"got \[0.1, -0.2, 0.1\]", id="negative size"),
        pytest.param(
            lambda: Mesh(_SQUARE, [[0, 1, 2], [0, 2, 2]]),
            r"mesh has 1 degenerate \(zero-area\) triangles",
            id="degenerate triangle",
        ),
        pytest.param(
            lambda: Mesh([[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 1, 2]]), r"1 degenerate", id="collinear corners"
        ),
        pytest.param(
            lambda: Mesh(_SQUARE, [[0, 1, 4]]), r"index vertices 0..3, got indices 0..4", id="index too large"
        ),
        pytest.param(
            lambda: Mesh(_SQUARE, [[-1, 1, 2]]), r"index vertices 0..3, got indices -1..2", id="negative index"
        ),
        pytest.param(
            lambda: Mesh(_SQUARE, [[0.0, 1.0, 2.0]]), r"array of vertex indices, got shape \(1, 3\)", id="float indices"
        ),
        pytest.param(
            lambda: Mesh([[0, 0], [1, 0], [1, 1]], [[0, 1, 2]]),
            r"finite \(V, 3\) array with V >= 3, got shape \(3, 2\)",
            id="2-d vertices",
        ),
        pytest.param(
            lambda: Mesh(_SQUARE, [[0, 1, 2]], up=[0, 0, 0]), r"mesh up must be a non-zero 3-vector", id="zero up"
        ),
        pytest.param(
            lambda: Mesh.from_file("/no/such/dir/part.stl"),
            r"mesh file not found: '/no/such/dir/part.stl'",
            id="missing file",
        ),
        pytest.param(
            lambda: height_field([0, 1], [0, 1, 2], np.zeros((2, 3))),
            r"shape \(len\(y\), len\(x\)\).*got \(2, 3\)",
            id="height field shape",
        ),
        pytest.param(
            lambda: surface_from_description({"kind": "torus"}),
            r"unknown surface kind 'torus'; valid: plane, sphere, cylinder, box, mesh",
            id="unknown kind",
        ),
        pytest.param(
            lambda: surface_from_description({"kind": "spheer"}),
            r"unknown surface kind 'spheer' \(did you mean 'sphere'\?\)",
            id="misspelt kind",
        ),
        pytest.param(
            lambda: surface_from_description({"radius": 1.0}),
            r"a surface description is a table with a 'kind', got \{'radius': 1.0\}",
            id="no kind",
        ),
        pytest.param(
            lambda: surface_from_description({"kind": "sphere", "centre": [0, 0, 0], "radius": 1}),
            r"does not fit a sphere",
            id="unknown field",
        ),
        pytest.param(
            lambda: surface_from_description({"kind": "mesh"}),
            r"a mesh description needs a 'file' or 'vertices' and 'triangles', got \{'kind': 'mesh'\}",
            id="mesh without data",
        ),
    ],
)
def test_bad_surface_inputs_are_refused_naming_the_value(build, message):
    with pytest.raises(ConfigError, match=message):
        build()


def test_a_file_that_is_not_a_mesh_is_refused(tmp_path):
    path = tmp_path / "empty.obj"
    path.write_text("# no faces\nv 0 0 0\n")
    with pytest.raises(ConfigError, match=rf"{path.name}"):
        Mesh.from_file(path)
