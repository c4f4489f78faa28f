"""A triangle mesh: any shape, a scanned work piece, a height field; distance queries by coal.

The mesh is a sheet of triangles (open or closed). Its outward side is the side its triangles' normals point
to: the winding order (counter-clockwise seen from outside), or, when ``up`` is given, the side of ``up``
(each triangle is turned to face it, the natural choice for a height field or a terrain-like sheet).

Queries use coal (the collision library that the pin wheel installs): the distance from ``p`` to the mesh
and its nearest point ``c`` come from ``coal.distance`` between a point-sized sphere at ``p`` and the mesh's
bounding-volume hierarchy; the sign is that of ``(p - c) . n_T`` with ``n_T`` the normal of the nearest
triangle (or, where ``c`` is on an edge or a corner, its pseudonormal: the sum of the faces' normals at an
edge, their angle-weighted sum at a corner, which a sharp edge needs), and the outward normal is
``sign * (p - c) / |p - c|`` (the gradient of the distance, which turns smoothly around the mesh's edges), or
``n_T`` where ``p`` is on the mesh. Inside a closed mesh, or under a sheet, the distance is the depth below the
nearest triangle: valid as long as the tip does not sink past the sheet's thickness, which a contact stiff
enough for the task never lets it.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import coal
import numpy as np
import pinocchio as pin

from defic_arm.errors import ConfigError
from defic_arm.surfaces.base import Surface
from defic_arm.validation import finite_vector, positive, unit_vector

#: Radius [m] of the sphere that stands for the query point (coal's distance needs a shape).
_POINT_RADIUS = 1e-9


@dataclass(frozen=True)
class Mesh(Surface):
    """A triangle mesh in world coordinates.

    Attributes:
        vertices: (V, 3) [m].
        triangles: (T, 3) vertex indices.
        up: Optional (3,): every triangle is turned to face this side; ``None`` keeps the winding order.
        source: Where it came from (plain data for :meth:`describe`): a file, its scale and pose.
        smooth: Whether :meth:`query` gives the smooth (Phong) normal, the vertex normals interpolated at the
            closest point, instead of the distance's gradient (which jumps from facet to facet). The distance is
            the same. A controller's model of a surface is smooth (:meth:`smoothed`); the plant's is not.
    """

    vertices: np.ndarray
    triangles: np.ndarray
    up: np.ndarray | None = None
    source: dict[str, Any] = field(default_factory=dict)
    smooth: bool = False
    kind: ClassVar[str] = "mesh"

    def __post_init__(self) -> None:
        V = np.asarray(self.vertices, dtype=float)
        T = np.asarray(self.triangles)
        if V.ndim != 2 or V.shape[1] != 3 or len(V) < 3 or not np.all(np.isfinite(V)):
            raise ConfigError(f"mesh vertices must be a finite (V, 3) array with V >= 3, got shape {V.shape}")
        if T.ndim != 2 or T.shape[1] != 3 or len(T) < 1 or not np.issubdtype(T.dtype, np.integer):
            raise ConfigError(f"mesh triangles must be a (T, 3) array of vertex indices, got shape {T.shape}")
        if T.min() < 0 or T.max() >= len(V):
            raise ConfigError(f"mesh triangles index vertices 0..{len(V) - 1}, got indices {T.min()}..{T.max()}")
        normals = np.cross(V[T[:, 1]] - V[T[:, 0]], V[T[:, 2]] - V[T[:, 0]])
        area2 = np.linalg.norm(normals, axis=1)
        if np.any(area2 <= 1e-18):
            raise ConfigError(f"mesh has {int(np.sum(area2 <= 1e-18))} degenerate (zero-area) triangles")
        normals /= area2[:, None]
        if self.up is not None:
            up = unit_vector("mesh up", self.up)
            flip = normals @ up < 0.0
            T = T.copy()
            T[flip] = T[flip][:, ::-1]
            normals[flip] *= -1.0
            object.__setattr__(self, "up", up)
        object.__setattr__(self, "vertices", V)
        object.__setattr__(self, "triangles", T.astype(np.int64))
        object.__setattr__(self, "triangle_normals", normals)
        vertex_normals = np.zeros_like(V)
        for k in range(3):  # each face's area-weighted normal onto its corners
            np.add.at(vertex_normals, T[:, k], normals * area2[:, None])
        vertex_normals /= np.maximum(np.linalg.norm(vertex_normals, axis=1), 1e-300)[:, None]
        object.__setattr__(self, "vertex_normals", vertex_normals)
        # the sign where the nearest point is on an edge or a corner comes from its pseudonormal (the sum of the
        # faces' normals at an edge, their angle-weighted sum at a corner: Baerentzen and Aanaes, 2005); one
        # adjacent face's normal can point away from p there (a sharp edge)
        edges = np.sort(np.stack([T[:, [1, 2, 0]], T[:, [2, 0, 1]]], axis=-1), axis=-1).reshape(-1, 2)
        _, inverse = np.unique(edges, axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        edge_sum = np.zeros((inverse.max() + 1, 3))
        np.add.at(edge_sum, inverse, np.repeat(normals, 3, axis=0))
        object.__setattr__(self, "_edge_normals", edge_sum[inverse].reshape(len(T), 3, 3))  # edge opposite corner k
        corner_normals = np.zeros_like(V)
        for k in range(3):
            e1, e2 = V[T[:, (k + 1) % 3]] - V[T[:, k]], V[T[:, (k + 2) % 3]] - V[T[:, k]]
            cos = np.sum(e1 * e2, axis=1) / (np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1))
            np.add.at(corner_normals, T[:, k], normals * np.arccos(np.clip(cos, -1.0, 1.0))[:, None])
        object.__setattr__(self, "_corner_normals", corner_normals)
        bvh = coal.BVHModelOBBRSS()
        bvh.beginModel(len(T), len(V))
        bvh.addVertices(V)
        bvh.addTriangles(T)
        bvh.endModel()
        object.__setattr__(self, "_bvh", bvh)
        object.__setattr__(self, "_point", coal.Sphere(_POINT_RADIUS))
        object.__setattr__(self, "_request", coal.DistanceRequest())
        object.__setattr__(self, "_identity", coal.Transform3s())
        object.__setattr__(self, "_at", coal.Transform3s())

    @classmethod
    def from_file(
        cls,
        path: str | os.PathLike[str],
        *,
        scale: float = 1.0,
        position: np.ndarray | None = None,
        rpy: np.ndarray | None = None,
        up: np.ndarray | None = None,
    ) -> Mesh:
        """Load a mesh file (STL, OBJ, DAE, ... through coal's assimp loader), scaled, then turned and placed.

        ``x_world = R(rpy) (scale x_file) + position``.

        Raises:
            ConfigError: The file is missing or holds no triangles.
        """
        path = Path(path)
        if not path.is_file():
            raise ConfigError(f"mesh file not found: {str(path)!r}")
        scale = positive("mesh scale", scale)
        position = np.zeros(3) if position is None else finite_vector("mesh position", position, 3)
        rpy = np.zeros(3) if rpy is None else finite_vector("mesh rpy", rpy, 3)
        try:
            loaded = coal.MeshLoader().load(str(path), np.full(3, scale))
        except (RuntimeError, ValueError) as err:
            raise ConfigError(f"cannot load the mesh file {str(path)!r}: {err}") from err
        if loaded.num_tris == 0:
            raise ConfigError(f"the mesh file {str(path)!r} holds no triangles")
        V = np.array([loaded.vertex(i) for i in range(loaded.num_vertices)])
        T = np.array([[loaded.tri_indices(i)[k] for k in range(3)] for i in range(loaded.num_tris)], dtype=np.int64)
        R = pin.rpy.rpyToMatrix(*rpy.tolist())
        source = {"file": str(path.resolve()), "scale": scale, "position": position.tolist(), "rpy": rpy.tolist()}
        return cls(V @ R.T + position, T, up=up, source=source)

    def query(self, p: np.ndarray) -> tuple[float, np.ndarray]:
        """Signed distance to the nearest triangle and the outward normal there (module docstring)."""
        at: coal.Transform3s = self._at  # type: ignore[attr-defined]
        at.setTranslation(p)
        result = coal.DistanceResult()
        dist = coal.distance(self._point, at, self._bvh, self._identity, self._request, result)  # type: ignore[attr-defined]
        c = result.getNearestPoint2()
        tri = result.b1 if 0 <= result.b1 < len(self.triangles) else result.b2
        n_tri = self.triangle_normals[tri]  # type: ignore[attr-defined]
        dx, dy, dz = (p - c).tolist()
        r = math.sqrt(dx * dx + dy * dy + dz * dz)
        dot = dx * n_tri[0] + dy * n_tri[1] + dz * n_tri[2]
        if abs(dot) < r * (1.0 - 1e-9):  # p - c not along n_tri: c is on an edge or a corner of the triangle
            dot = float((p - c) @ self._pseudonormal(tri, c))
        sign = 1.0 if dot >= 0.0 else -1.0
        del dist  # the unsigned distance is r (coal's is r minus the point sphere's radius)
        if self.smooth:
            return sign * r, self._phong(tri, c)
        if r < 1e-9:
            return 0.0, n_tri
        return sign * r, np.array((sign * dx / r, sign * dy / r, sign * dz / r))

    def _pseudonormal(self, tri: int, c: np.ndarray) -> np.ndarray:
        """The pseudonormal at the point ``c`` of triangle ``tri``: of its corner, its edge, or its face."""
        w = self._barycentric(tri, c)
        small = np.abs(w) < 1e-9
        if np.count_nonzero(small) >= 2:
            return self._corner_normals[self.triangles[tri, int(np.argmax(w))]]  # type: ignore[attr-defined]
        if np.count_nonzero(small) == 1:
            return self._edge_normals[tri, int(np.argmax(small))]  # type: ignore[attr-defined]
        return self.triangle_normals[tri]  # type: ignore[attr-defined]

    def _barycentric(self, tri: int, c: np.ndarray) -> np.ndarray:
        """The barycentric coordinates (3,) of the point ``c`` in triangle ``tri``'s plane."""
        a, b, d = self.vertices[self.triangles[tri]]
        v0, v1, v2 = b - a, d - a, c - a
        d00, d01, d11 = v0 @ v0, v0 @ v1, v1 @ v1
        d20, d21 = v2 @ v0, v2 @ v1
        den = d00 * d11 - d01 * d01
        w1 = (d11 * d20 - d01 * d21) / den
        w2 = (d00 * d21 - d01 * d20) / den
        return np.array([1.0 - w1 - w2, w1, w2])

    def _phong(self, tri: int, c: np.ndarray) -> np.ndarray:
        """The vertex normals of triangle ``tri`` interpolated at its point ``c`` (barycentric), normalised."""
        w = np.clip(self._barycentric(tri, c), 0.0, 1.0)
        n = w @ self.vertex_normals[self.triangles[tri]]  # type: ignore[attr-defined]
        return n / np.linalg.norm(n)

    def smoothed(self) -> Mesh:
        """The same mesh with smooth (Phong) normals: a controller's model of the surface."""
        return Mesh(self.vertices, self.triangles, up=self.up, source=self.source, smooth=True)

    def nearest_triangle(self, p: np.ndarray) -> int:
        """Index of the triangle nearest to ``p`` (3,)."""
        at: coal.Transform3s = self._at  # type: ignore[attr-defined]
        at.setTranslation(np.asarray(p, dtype=float))
        result = coal.DistanceResult()
        coal.distance(self._point, at, self._bvh, self._identity, self._request, result)  # type: ignore[attr-defined]
        return int(result.b1 if 0 <= result.b1 < len(self.triangles) else result.b2)

    def support(self, direction: np.ndarray) -> np.ndarray:
        """The vertex that a body coming along ``direction`` meets first (lowest ``direction . x``).

        Of vertices that tie (a flat top, repeated bumps), the one nearest the mesh's middle.
        """
        u = unit_vector("direction", direction)
        height = self.vertices @ u
        ties = np.nonzero(height <= height.min() + 1e-9 * max(1.0, float(np.ptp(height))))[0]
        middle = self.vertices.mean(axis=0)
        best = ties[int(np.argmin(np.linalg.norm(self.vertices[ties] - middle, axis=1)))]
        return self.vertices[best].copy()

    def translated(self, offset: np.ndarray) -> Mesh:
        """The mesh moved by ``offset`` (3,) [m]."""
        offset = finite_vector("offset", offset, 3)
        source = dict(self.source)
        if "position" in source:
            source["position"] = (np.asarray(source["position"]) + offset).tolist()
        return Mesh(self.vertices + offset, self.triangles, up=self.up, source=source, smooth=self.smooth)

    def describe(self) -> dict[str, Any]:
        """The file, scale, pose and ``up`` it was loaded with; the arrays themselves if it came from none."""
        out: dict[str, Any] = {"kind": self.kind, "up": None if self.up is None else self.up.tolist()}
        if self.smooth:
            out["smooth"] = True
        if "file" in self.source:
            return out | self.source
        return out | {"vertices": self.vertices.tolist(), "triangles": self.triangles.tolist()}


def height_field(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> Mesh:
    """A mesh of the height field ``z[i, j]`` [m] over the grid ``x[j]``, ``y[i]`` [m], facing ``+z``."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    z = np.asarray(z, dtype=float)
    if z.shape != (len(y), len(x)) or len(x) < 2 or len(y) < 2:
        raise ConfigError(f"height field z must have shape (len(y), len(x)) with both >= 2, got {z.shape}")
    X, Y = np.meshgrid(x, y)
    V = np.column_stack([X.ravel(), Y.ravel(), z.ravel()])
    nx = len(x)
    i, j = np.meshgrid(np.arange(len(y) - 1), np.arange(nx - 1), indexing="ij")
    a = (i * nx + j).ravel()
    T = np.vstack([np.column_stack([a, a + 1, a + nx + 1]), np.column_stack([a, a + nx + 1, a + nx])])
    return Mesh(V, T, up=np.array([0.0, 0.0, 1.0]))
