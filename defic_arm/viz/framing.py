"""Framing a run in 3-D: how long its force arrows are, and where the camera stands to show it all.

**The arrows' scale.** ``force_scale=None`` (the default of every viewer function) picks the scale so that
the arrow of the run's reference force (the largest desired force, else the typical measured one) is about
:data:`ARROW_SCENE_FRACTION` of the scene's radius, rounded to the nearest 1, 2 or 5 times a power of ten (in
m/N), so that the legend can state it plainly. No arrow grows beyond :data:`ARROW_CAP` times that reference arrow:
an impact's spike (hundreds of newtons) would otherwise draw an arrow metres long.

**The camera.** A side view: the camera looks across the plane that holds the surface's normal at the
contact and the robot's reach (from its first joint to the contact), so that the arm is seen in profile, the
force arrows (along the normal) lie across the view at their full length, and the surface is seen from
slightly above its face. Its distance fits every frame's robot geometry (a bounding sphere per object), the
tool's path, the arrows and the surface around the contact into a :data:`CAMERA_FOV_DEG` field of view,
:data:`CAMERA_MARGIN` included, less the bands at the top and bottom of the page that its legend and its
controls cover (:data:`VIEW_TOP_BAND`, :data:`VIEW_BOTTOM_BAND`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from defic_arm.surfaces import Box, Cylinder, Mesh, Sphere, Surface

#: The reference force's arrow, as a share of the scene's radius.
ARROW_SCENE_FRACTION = 0.4
#: The longest arrow, as a multiple of the reference force's arrow.
ARROW_CAP = 2.5
#: Vertical field of view [deg] of the camera (meshcat's default, 75 deg, is a wide angle that distorts).
CAMERA_FOV_DEG = 35.0
#: The width-to-height ratio the framing assumes (a wider view only adds room at the sides).
CAMERA_ASPECT = 4.0 / 3.0
#: Room around the framed scene, as a share of the camera's distance.
CAMERA_MARGIN = 0.08
#: Shares of the view's height kept free at the top (the page's legend) and at the bottom (its controls).
VIEW_TOP_BAND = 0.14
VIEW_BOTTOM_BAND = 0.1
#: How far the camera looks down on a horizontal surface and toward the robot's side of a wall.
CAMERA_TILT_NORMAL = 0.3
CAMERA_TILT_UP = 0.2
#: Radius [m] of the patch of a large surface (a plane, a big mesh) kept in view around the contact.
SURFACE_VIEW_RADIUS = 0.12

_Z_AXIS = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class Extent:
    """Spheres that together hold what the view must show.

    Attributes:
        centres: (K, 3) [m] world positions.
        radii: (K,) [m] (zero for points).
    """

    centres: np.ndarray
    radii: np.ndarray

    @property
    def centre(self) -> np.ndarray:
        """The middle (3,) [m] of the axis-aligned box around the spheres."""
        lo = (self.centres - self.radii[:, None]).min(axis=0)
        hi = (self.centres + self.radii[:, None]).max(axis=0)
        return 0.5 * (lo + hi)

    @property
    def radius(self) -> float:
        """The radius [m] of a sphere about :attr:`centre` that holds every sphere."""
        return float(np.max(np.linalg.norm(self.centres - self.centre, axis=1) + self.radii))

    def __add__(self, other: Extent) -> Extent:
        return Extent(np.vstack([self.centres, other.centres]), np.concatenate([self.radii, other.radii]))


def points(p: np.ndarray, radius: float = 0.0) -> Extent:
    """An extent of points (K, 3) [m], each a sphere of ``radius`` [m]."""
    p = np.asarray(p, dtype=float).reshape(-1, 3)
    p = p[np.all(np.isfinite(p), axis=1)]
    return Extent(p, np.full(len(p), float(radius)))


def geometry_extent(visual_model: pin.GeometryModel, placements: np.ndarray) -> Extent:
    """Bounding spheres of the visual geometry at every frame: ``placements`` (F, G, 4, 4), world."""
    centres_local = np.zeros((visual_model.ngeoms, 3))
    radii = np.full(visual_model.ngeoms, 0.05)  # [m] a guess for a shape that Coal cannot bound
    for g, obj in enumerate(visual_model.geometryObjects):
        try:
            obj.geometry.computeLocalAABB()
            centres_local[g] = obj.geometry.aabb_center
            radii[g] = obj.geometry.aabb_radius
        except (AttributeError, RuntimeError, TypeError):
            pass
    rotations, translations = placements[:, :, :3, :3], placements[:, :, :3, 3]
    centres = np.einsum("fgij,gj->fgi", rotations, centres_local) + translations  # (F, G, 3)
    return Extent(centres.reshape(-1, 3), np.tile(radii, len(placements)))


def surface_extent(surface: Surface, contact: np.ndarray, scene_radius: float) -> Extent:
    """What of the surface the view must hold: all of a small one, a patch about ``contact`` (3,) of a large one."""
    if isinstance(surface, Sphere) and surface.radius < scene_radius:
        return Extent(surface.center[None, :], np.array([surface.radius]))
    if isinstance(surface, Cylinder) and max(surface.radius, surface.length / 2) < scene_radius:
        return points(surface.point, math.hypot(surface.radius, surface.length / 2))
    if isinstance(surface, Box) and float(np.linalg.norm(surface.size)) / 2 < scene_radius:
        return points(surface.center, float(np.linalg.norm(surface.size)) / 2)
    if isinstance(surface, Mesh):
        near = surface.vertices[np.linalg.norm(surface.vertices - contact, axis=1) < SURFACE_VIEW_RADIUS]
        if len(near):
            return points(near)
    return points(contact, SURFACE_VIEW_RADIUS)


def reference_force(f_des: np.ndarray, f_ext: np.ndarray) -> float:
    """The force [N] the arrows are scaled for: the largest desired one, else the typical measured one, else 1 N."""
    desired = np.linalg.norm(np.asarray(f_des, dtype=float)[:, :3], axis=1)
    if np.isfinite(desired).any() and np.nanmax(desired) > 0:
        return float(np.nanmax(desired))
    measured = np.linalg.norm(np.asarray(f_ext, dtype=float)[:, :3], axis=1)
    measured = measured[np.isfinite(measured) & (measured > 0)]
    return float(np.median(measured)) if measured.size else 1.0


def nice_scale(value: float) -> float:
    """The one of 1, 2 or 5 times a power of ten nearest to ``value`` (> 0), by ratio."""
    exponent = math.floor(math.log10(value))
    candidates = [m * 10.0**e for e in (exponent, exponent + 1) for m in (1.0, 2.0, 5.0)]
    return min(candidates, key=lambda c: abs(math.log(c / value)))


def auto_force_scale(scene_radius: float, force: float) -> float:
    """Arrow length per newton [m/N]: the arrow of ``force`` [N] near :data:`ARROW_SCENE_FRACTION` of the scene."""
    return nice_scale(ARROW_SCENE_FRACTION * max(scene_radius, 0.05) / max(force, 1e-9))


def view_direction(
    contact: np.ndarray, normal: np.ndarray | None, base: np.ndarray, *, tilt: tuple[float, float] | None = None
) -> np.ndarray:
    """The unit vector (3,) from the scene toward the camera: a side view of the contact (module docstring).

    Args:
        contact: Where the tool touches (or ends, with no surface) (3,) [m].
        normal: The surface's outward normal there (3,), or ``None`` without a surface.
        base: The robot's first joint (3,) [m].
        tilt: How much of the normal and of the vertical to add to the side direction (default
            :data:`CAMERA_TILT_NORMAL`, :data:`CAMERA_TILT_UP`).
    """
    tilt_normal, tilt_up = tilt if tilt is not None else (CAMERA_TILT_NORMAL, CAMERA_TILT_UP)
    reach = np.asarray(contact, dtype=float) - np.asarray(base, dtype=float)
    reach_h = reach - (reach @ _Z_AXIS) * _Z_AXIS
    n = _Z_AXIS if normal is None else np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    side = np.zeros(3)
    for first, second in ((n, reach_h), (n, _Z_AXIS), (_Z_AXIS, reach_h)):
        side = np.cross(first, second)
        length = float(np.linalg.norm(second))
        if length > 1e-6 and float(np.linalg.norm(side)) > 0.2 * length:
            break
    else:
        side = np.array([0.0, -1.0, 0.0])
    side /= np.linalg.norm(side)
    if side @ np.array([0.3, -1.0, 0.0]) < 0:  # one of the two sides, the same for alike scenes: from -y
        side = -side
    direction = side + tilt_normal * n + tilt_up * _Z_AXIS
    return direction / np.linalg.norm(direction)


@dataclass(frozen=True)
class Camera:
    """Where the camera looks and stands.

    Attributes:
        target: The point it looks at (3,) [m], world.
        offset: The camera's position minus ``target`` (3,) [m], world.
        fov_deg: Its vertical field of view [deg].
    """

    target: np.ndarray
    offset: np.ndarray
    fov_deg: float

    @property
    def position(self) -> np.ndarray:
        """The camera's position (3,) [m], world."""
        return self.target + self.offset


def fit_camera(
    extent: Extent,
    direction: np.ndarray,
    *,
    fov_deg: float = CAMERA_FOV_DEG,
    aspect: float = CAMERA_ASPECT,
    bands: tuple[float, float] = (VIEW_TOP_BAND, VIEW_BOTTOM_BAND),
) -> Camera:
    """The camera on ``direction`` (unit, from the scene toward the camera) that holds every sphere of ``extent``.

    The camera's up is the world's +z (meshcat's orbit controls keep it so). It stands at the distance where
    the sphere farthest from the view's axis just fits, :data:`CAMERA_MARGIN` added, inside the view less the
    ``bands`` (shares of its height) kept free at the top and the bottom; it looks at the point that centres
    the scene in what is left.
    """
    d = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    up = _Z_AXIS - (_Z_AXIS @ d) * d
    up = up / np.linalg.norm(up) if np.linalg.norm(up) > 1e-6 else np.array([0.0, 1.0, 0.0])
    right = np.cross(up, d)
    c, r = extent.centres, extent.radii
    u, v, w = c @ right, c @ up, c @ d
    u_mid = 0.5 * ((u - r).min() + (u + r).max())
    v_mid = 0.5 * ((v - r).min() + (v + r).max())
    w_mid = 0.5 * ((w - r).min() + (w + r).max())
    top, bottom = bands
    free = 1.0 - top - bottom  # the share of the view's half-height the scene may fill
    tan_v = math.tan(math.radians(fov_deg) / 2)
    tan_h = aspect * tan_v
    depth = w - w_mid  # toward the camera
    fits = np.maximum((np.abs(v - v_mid) + r) / (free * tan_v), (np.abs(u - u_mid) + r) / tan_h)
    distance = float(max(np.max(fits + depth + 0.5 * r), (depth + r).max() + 0.05)) * (1 + CAMERA_MARGIN)
    shift = (top - bottom) * distance * tan_v  # the free part's middle is this far below the view's middle
    target = u_mid * right + (v_mid + shift) * up + w_mid * d
    return Camera(target, distance * d, fov_deg)


def robot_base(robot_model: pin.Model, q: np.ndarray) -> np.ndarray:
    """The world position (3,) [m] of the robot's first joint at ``q`` (its base, for a fixed-base arm)."""
    if robot_model.njoints < 2:
        return np.zeros(3)
    data = robot_model.createData()
    pin.forwardKinematics(robot_model, data, q)
    return np.array(data.oMi[1].translation, dtype=float)


__all__ = [
    "Camera",
    "Extent",
    "auto_force_scale",
    "fit_camera",
    "geometry_extent",
    "nice_scale",
    "points",
    "reference_force",
    "robot_base",
    "surface_extent",
    "view_direction",
]
