"""Paths on a surface for the tool to follow while it presses, and the speed profile along them.

A path is asked for in the **tangent frame at the touch point** (the anchor: where the tool meets the surface
when it comes down along the normal from its start): ``t1`` is the heading (a world direction projected on
the tangent plane), ``t2 = n x t1``, ``n`` the outward normal there. It is traced on the surface itself, for
the centre of the tool's tip: on the *offset surface* at the tip's radius ``r``, ``{x : d(x) = r}``
(:func:`project`), so that a tip of radius ``r`` rolling on the surface has its centre on the path.

=====================  =====================================================================================
:class:`Line`          straight ahead for ``length``: a geodesic of the surface (a meridian on a sphere)
:class:`Circle`        a circle of ``radius`` through the anchor, turning left (counter-clockwise seen from
                       outside), ``turns`` times
:class:`Raster`        the polishing pattern: ``lines`` strokes of ``width`` along ``t1``, ``spacing`` apart
                       along ``t2``, joined by half-circle turns
:class:`Waypoints`     through points given as ``(u, v)`` in the tangent frame or ``(x, y, z)`` in the world
                       (projected on the surface), straight between them with a stop at each
                       (``"linear"``) or through a smooth cubic spline (``"spline"``); from a table or a CSV file
=====================  =====================================================================================

Line, circle and raster are traced intrinsically ("turtle" steps of ``ds`` along the surface: step along the
heading, project back on the surface, transport the heading into the new tangent plane, turn it by the
geodesic curvature), so a line is a geodesic and lengths are surface arc lengths to within ``(ds / rho)^2``
for a curvature radius ``rho`` (2e-5 relative for 0.5 mm steps on a 8.5 cm ball).

The speed profile (:class:`SpeedProfile`) starts and stops each stroke smoothly: the speed rises from zero
to ``speed`` as a raised cosine over ``accel_time``, cruises, and falls back the same way, so the
acceleration is continuous and bounded by ``pi speed / (2 accel_time)``. A stroke too short to reach
``speed`` peaks at ``length / accel_time``.
"""

from __future__ import annotations

import itertools
import math
import os
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from scipy.interpolate import CubicSpline

from defic_arm.errors import ConfigError
from defic_arm.files import read_number_rows
from defic_arm.surfaces import Cylinder, Mesh, Surface
from defic_arm.validation import choice, integer, positive

#: Spacing [m] of the points that trace a path on the surface.
TRACE_STEP = 5e-4

#: Largest angle [deg] between the tip's offset direction and its nearest triangle's normal on a mesh path:
#: beyond it the tip is past the mesh's edge (or over a crease sharper than the path can follow).
MAX_MESH_TILT_DEG = 20.0


def project(surface: Surface, x: np.ndarray, level: float) -> np.ndarray:
    """The point of the offset surface ``{d = level}`` closest to ``x`` (3,): ``x - (d(x) - level) n(x)``.

    Exact in one step for a true distance function with its gradient as normal (moving along the
    closest-point ray keeps the closest point); repeated (at most 8 times, to 1e-10 m) for a surface whose
    normal is smoothed (:meth:`~defic_arm.surfaces.mesh.Mesh.smoothed`).
    """
    for _ in range(8):
        d, n = surface.query(x)
        x = x - (d - level) * n
        if abs(d - level) < 1e-10:
            break
    return x


@dataclass(frozen=True)
class Frame:
    """The tangent frame at the anchor: ``point`` on the offset surface, ``normal``, ``t1`` (heading), ``t2``."""

    point: np.ndarray
    normal: np.ndarray
    t1: np.ndarray
    t2: np.ndarray

    def to_world(self, uv: np.ndarray) -> np.ndarray:
        """Tangent-plane coordinates (K, 2) [m] to world points (K, 3) (not yet projected)."""
        uv = np.atleast_2d(uv)
        return self.point + uv[:, :1] * self.t1 + uv[:, 1:2] * self.t2


def anchor_frame(surface: Surface, start: np.ndarray, level: float, heading: np.ndarray | None = None) -> Frame:
    """The tangent frame at the point of the offset surface under ``start`` (3,), the tool's start position.

    ``heading`` (3,) is projected on the tangent plane (default: world x, or world y if x is along the normal).
    """
    point = project(surface, np.asarray(start, dtype=float), level)
    normal = np.array(surface.query(point)[1], dtype=float)
    candidates = [np.asarray(heading, dtype=float)] if heading is not None else [np.eye(3)[0], np.eye(3)[1]]
    for h in candidates:
        t1 = h - (h @ normal) * normal
        if np.linalg.norm(t1) > 1e-6:
            t1 /= np.linalg.norm(t1)
            return Frame(point, normal, t1, np.cross(normal, t1))
    raise ConfigError(
        f"path heading {np.round(candidates[0], 4).tolist()} is along the surface normal {normal.round(4).tolist()} "
        "at the touch point: give a heading that has a component in the tangent plane"
    )


@dataclass(frozen=True)
class Geometry:
    """A traced path: strokes of points on the offset surface, the tool stopping at the end of each.

    Attributes:
        strokes: One (K_i, 3) array of points [m] per stroke, ``TRACE_STEP`` apart, each starting where the
            previous one ended.
    """

    strokes: tuple[np.ndarray, ...]

    @property
    def points(self) -> np.ndarray:
        """Every point (K, 3) [m], strokes joined."""
        return np.vstack([s if i == 0 else s[1:] for i, s in enumerate(self.strokes)])

    @property
    def length(self) -> float:
        """Total arc length [m]."""
        return float(sum(np.linalg.norm(np.diff(s, axis=0), axis=1).sum() for s in self.strokes))


def _turtle(surface: Surface, frame: Frame, level: float, pieces: list[tuple[float, float]], ds: float) -> np.ndarray:
    """Trace ``(length [m], curvature [1/m])`` pieces from the anchor along its heading; returns points (K, 3)."""
    x, n, t = frame.point.copy(), frame.normal.copy(), frame.t1.copy()
    out = [x.copy()]
    for length, curvature in pieces:
        steps = max(1, math.ceil(length / ds))
        h = length / steps
        turn = 0.5 * curvature * h
        for _ in range(steps):
            t = t * math.cos(turn) + np.cross(n, t) * math.sin(turn)
            x = project(surface, x + h * t, level)
            n = np.array(surface.query(x)[1], dtype=float)
            t = t - (t @ n) * n
            t /= np.linalg.norm(t)
            t = t * math.cos(turn) + np.cross(n, t) * math.sin(turn)
            out.append(x.copy())
    return np.array(out)


class PathSpec(ABC):
    """A path as asked for (module docstring); :meth:`trace` lays it on a surface."""

    kind: ClassVar[str] = ""

    @abstractmethod
    def trace(self, surface: Surface, frame: Frame, level: float, ds: float = TRACE_STEP) -> Geometry:
        """The path on the offset surface ``{d = level}`` of ``surface``, from the anchor ``frame``."""

    @abstractmethod
    def describe(self) -> dict[str, Any]:
        """Plain data."""


@dataclass(frozen=True)
class Line(PathSpec):
    """Straight ahead along the heading for ``length`` [m] of surface arc: a geodesic."""

    length: float
    kind: ClassVar[str] = "line"

    def __post_init__(self) -> None:
        object.__setattr__(self, "length", positive("path length", self.length))

    def trace(self, surface: Surface, frame: Frame, level: float, ds: float = TRACE_STEP) -> Geometry:
        """One stroke."""
        return Geometry((_turtle(surface, frame, level, [(self.length, 0.0)], ds),))

    def describe(self) -> dict[str, Any]:
        """``{"kind": "line", "length": L}``."""
        return {"kind": self.kind, "length": self.length}


@dataclass(frozen=True)
class Circle(PathSpec):
    """A circle of ``radius`` [m] through the anchor, starting along the heading and turning left, ``turns`` times."""

    radius: float
    turns: float = 1.0
    kind: ClassVar[str] = "circle"

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", positive("path radius", self.radius))
        object.__setattr__(self, "turns", positive("path turns", self.turns))

    def trace(self, surface: Surface, frame: Frame, level: float, ds: float = TRACE_STEP) -> Geometry:
        """One stroke of ``2 pi radius turns`` of arc, curvature ``1 / radius``."""
        length = 2.0 * math.pi * self.radius * self.turns
        return Geometry((_turtle(surface, frame, level, [(length, 1.0 / self.radius)], ds),))

    def describe(self) -> dict[str, Any]:
        """Kind, radius and turns."""
        return {"kind": self.kind, "radius": self.radius, "turns": self.turns}


@dataclass(frozen=True)
class Raster(PathSpec):
    """``lines`` strokes of ``width`` [m] along the heading, ``spacing`` [m] apart, joined by half-circle turns.

    The turns alternate left and right (radius ``spacing / 2``), so the pattern advances along ``t2``. The whole
    raster is one stroke: the tool slows down only at its ends (the turns have a bounded curvature).
    """

    width: float
    spacing: float
    lines: int
    kind: ClassVar[str] = "raster"

    def __post_init__(self) -> None:
        object.__setattr__(self, "width", positive("raster width", self.width))
        object.__setattr__(self, "spacing", positive("raster spacing", self.spacing))
        lines = integer("raster lines", self.lines)
        if lines < 1:
            raise ConfigError(f"raster lines must be >= 1, got {lines}")
        object.__setattr__(self, "lines", lines)

    def trace(self, surface: Surface, frame: Frame, level: float, ds: float = TRACE_STEP) -> Geometry:
        """Strokes and turns as pieces of one turtle walk."""
        pieces: list[tuple[float, float]] = []
        r = 0.5 * self.spacing
        for i in range(self.lines):
            pieces.append((self.width, 0.0))
            if i < self.lines - 1:
                pieces.append((math.pi * r, (1.0 if i % 2 == 0 else -1.0) / r))
        return Geometry((_turtle(surface, frame, level, pieces, ds),))

    def describe(self) -> dict[str, Any]:
        """Kind, width, spacing and lines."""
        return {"kind": self.kind, "width": self.width, "spacing": self.spacing, "lines": self.lines}


INTERPOLATIONS = ("linear", "spline")


@dataclass(frozen=True)
class Waypoints(PathSpec):
    """Through ``points``: (K, 2) ``(u, v)`` [m] in the anchor's tangent frame, or (K, 3) world points [m].

    Each point is projected on the surface. The path starts at the anchor (prepended when the first point is
    more than 1 mm from it). ``"linear"``: straight (then projected) between points, stopping at each;
    ``"spline"``: one smooth stroke through a cubic spline of the points (chord-length parameter).
    """

    points: np.ndarray
    interpolation: str = "linear"
    source: str = field(default="")
    kind: ClassVar[str] = "waypoints"

    def __post_init__(self) -> None:
        try:
            pts = np.array(self.points, dtype=float)
        except (TypeError, ValueError) as err:
            raise ConfigError(f"waypoints must be rows of 2 or 3 numbers [m], got {self.points!r}") from err
        if pts.ndim != 2 or pts.shape[1] not in (2, 3) or len(pts) < 1:
            raise ConfigError(f"waypoints must be a (K, 2) or (K, 3) table [m], got shape {pts.shape}")
        if not np.all(np.isfinite(pts)):
            raise ConfigError(f"waypoints must be finite, got {pts.tolist()!r}")
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "interpolation", choice("waypoints interpolation", self.interpolation, INTERPOLATIONS))

    @classmethod
    def from_csv(cls, path: str | os.PathLike[str], interpolation: str = "linear") -> Waypoints:
        """Read a CSV of rows ``u, v`` (tangent frame) or ``x, y, z`` (world) [m], with or without a header.

        Raises:
            ConfigError: The file is missing, or a row does not parse (its line is named).
        """
        rows = read_number_rows(
            path,
            (2, 3),
            what="the waypoint file",
            expected="2 (u, v) or 3 (x, y, z) numbers [m]",
            empty="waypoints",
        )
        return cls(rows, interpolation, source=str(Path(path).resolve()))

    def trace(self, surface: Surface, frame: Frame, level: float, ds: float = TRACE_STEP) -> Geometry:
        """Project the points; join them straight (one stroke per segment) or by one spline stroke."""
        world = frame.to_world(self.points) if self.points.shape[1] == 2 else self.points
        world = np.array([project(surface, p, level) for p in world])
        if np.linalg.norm(world[0] - frame.point) > 1e-3:
            world = np.vstack([frame.point, world])
        if len(world) < 2:
            raise ConfigError("waypoints must lead somewhere: give at least one point away from the touch point")
        if np.any(np.linalg.norm(np.diff(world, axis=0), axis=1) < 1e-4):
            raise ConfigError("two successive waypoints are within 0.1 mm of each other on the surface")
        if self.interpolation == "spline":
            chord = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(world, axis=0), axis=1))])
            spline = CubicSpline(chord, world, bc_type="natural")
            u = np.linspace(0.0, chord[-1], max(2, math.ceil(chord[-1] / ds) + 1))
            return Geometry((np.array([project(surface, p, level) for p in spline(u)]),))
        strokes = []
        for a, b in itertools.pairwise(world):
            k = max(1, math.ceil(np.linalg.norm(b - a) / ds))
            chord = a + np.linspace(0.0, 1.0, k + 1)[:, None] * (b - a)
            strokes.append(np.array([project(surface, p, level) for p in chord]))
        return Geometry(tuple(strokes))

    def describe(self) -> dict[str, Any]:
        """Kind, points, interpolation and the file they came from."""
        out: dict[str, Any] = {"kind": self.kind, "points": self.points.tolist(), "interpolation": self.interpolation}
        if self.source:
            out["file"] = self.source
        return out


#: Every path kind by name.
PATHS: dict[str, type[PathSpec]] = {c.kind: c for c in (Line, Circle, Raster, Waypoints)}


@dataclass(frozen=True)
class SpeedProfile:
    """Speed along each stroke: raised-cosine rise over ``accel_time`` [s] to ``speed`` [m/s], cruise, fall."""

    speed: float
    accel_time: float = 0.5

    def __post_init__(self) -> None:
        object.__setattr__(self, "speed", positive("path speed", self.speed))
        object.__setattr__(self, "accel_time", positive("path accel_time", self.accel_time))

    def duration(self, length: float) -> float:
        """Time [s] to cover a stroke of ``length`` [m], at rest at both ends."""
        _peak, cruise = self._peak(length)
        return 2.0 * self.accel_time + cruise

    def _peak(self, length: float) -> tuple[float, float]:
        """Peak speed [m/s] and cruise time [s] for a stroke of ``length``."""
        if length <= self.speed * self.accel_time:
            return length / self.accel_time, 0.0
        return self.speed, length / self.speed - self.accel_time

    def at(self, length: float, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Arc length ``s`` [m] and speed ``ds/dt`` [m/s] at times ``t`` (N,) [s] of a stroke of ``length``."""
        t = np.asarray(t, dtype=float)
        peak, cruise = self._peak(length)
        T = self.accel_time
        total = 2.0 * T + cruise
        tt = np.clip(t, 0.0, total)
        rise = tt < T
        fall = tt > T + cruise
        s = np.where(rise, peak * (tt / 2 - T / (2 * np.pi) * np.sin(np.pi * tt / T)), 0.0)
        v = np.where(rise, peak * 0.5 * (1 - np.cos(np.pi * tt / T)), peak)
        s_cruise = peak * T / 2 + peak * (tt - T)
        s = np.where(~rise & ~fall, s_cruise, s)
        tf = np.clip(total - tt, 0.0, T)  # time left, mirrored
        s_fall = length - peak * (tf / 2 - T / (2 * np.pi) * np.sin(np.pi * tf / T))
        v_fall = peak * 0.5 * (1 - np.cos(np.pi * tf / T))
        s = np.where(fall, s_fall, s)
        v = np.where(fall, v_fall, v)
        v = np.where((t <= 0.0) | (t >= total), 0.0, v)
        return s, v

    def describe(self) -> dict[str, Any]:
        """Speed and acceleration time."""
        return {"speed": self.speed, "accel_time": self.accel_time}


@dataclass(frozen=True)
class PathReference:
    """A path timed at the control rate: where the tip's centre should be at each tick from the path's start.

    Attributes:
        position: (P, 3) [m] on the offset surface.
        velocity: (P, 3) [m/s].
        normal: (P, 3) outward normals of the surface under each position.
        arc: (P,) arc length [m] covered.
        dt: Control period [s] between rows; row ``P - 1`` is the end, held after.
        geometry: The traced path.
    """

    position: np.ndarray
    velocity: np.ndarray
    normal: np.ndarray
    arc: np.ndarray
    dt: float
    geometry: Geometry

    @property
    def duration(self) -> float:
        """Time [s] from the path's start to its end."""
        return (len(self.position) - 1) * self.dt


def time_path(geometry: Geometry, surface: Surface, speed: SpeedProfile, dt: float) -> PathReference:
    """Sample a traced path at the control rate under ``speed`` (a speed profile per stroke)."""
    positions, velocities, arcs = [], [], []
    covered = 0.0
    for k, stroke in enumerate(geometry.strokes):
        seg = np.linalg.norm(np.diff(stroke, axis=0), axis=1)
        s_knots = np.concatenate([[0.0], np.cumsum(seg)])
        length = float(s_knots[-1])
        spline = CubicSpline(s_knots, stroke)
        n = max(1, math.ceil(speed.duration(length) / dt))
        t = np.arange(n + 1) * dt
        s, sdot = speed.at(length, t)
        s = np.minimum(s, length)
        first = 0 if k == 0 else 1  # a stroke starts where the previous one ended: skip its duplicate row
        positions.append(spline(s)[first:])
        velocities.append((spline(s, 1) * sdot[:, None])[first:])
        arcs.append(covered + s[first:])
        covered += length
    position = np.vstack(positions)
    normal = np.array([surface.query(p)[1] for p in position])
    return PathReference(position, np.vstack(velocities), normal, np.concatenate(arcs), dt, geometry)


def check_on_surface(geometry: Geometry, surface: Surface, level: float) -> None:
    """Refuse a path that leaves a bounded surface (a cylinder's drawn length, a mesh's edge).

    Raises:
        ConfigError: naming the first point that is off the surface.
    """
    pts = geometry.points
    if isinstance(surface, Cylinder):
        axial = (pts - surface.point) @ surface.axis
        bad = np.nonzero(np.abs(axial) > surface.length / 2 + 1e-9)[0]  # 1 nm: a path that ends at the end is on it
        if bad.size:
            raise ConfigError(
                f"the path leaves the cylinder: it reaches {axial[bad[0]]:+.4g} m along the axis from its centre, "
                f"beyond the cylinder's half length {surface.length / 2:g} m"
            )
    if isinstance(surface, Mesh):
        # over the mesh's interior the tip's centre sits along its nearest triangle's normal; past an outer edge it
        # sits beside the edge, its offset direction tilted away from that normal
        for p in pts[:: max(1, len(pts) // 4000)]:
            _d, n = surface.query(p)
            tri = surface.nearest_triangle(p)
            face = surface.triangle_normals[tri]  # type: ignore[attr-defined]
            if abs(float(n @ face)) < math.cos(math.radians(MAX_MESH_TILT_DEG)):
                raise ConfigError(
                    f"the path leaves the mesh near {np.round(p, 4).tolist()} m: no triangle lies under the tip there"
                )


__all__ = [
    "INTERPOLATIONS",
    "PATHS",
    "TRACE_STEP",
    "Circle",
    "Frame",
    "Geometry",
    "Line",
    "PathReference",
    "PathSpec",
    "Raster",
    "SpeedProfile",
    "Waypoints",
    "anchor_frame",
    "check_on_surface",
    "project",
    "time_path",
]
