"""A cylinder, pressed on from the outside on its curved face: a pipe, a roller, a drum."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from defic_arm.errors import ConfigError
from defic_arm.surfaces.base import Surface
from defic_arm.validation import finite_vector, positive, unit_vector


@dataclass(frozen=True)
class Cylinder(Surface):
    """The curved face of a cylinder of ``radius`` [m] about the axis through ``point`` (3,) along ``axis`` (3,).

    For contact the cylinder is infinitely long (its caps are never touched); ``length`` [m] only sets how
    much of it the viewer draws, centred on ``point``. With ``rho`` the component of ``p - point`` orthogonal
    to the axis:

    .. math::  d(p) = |\\rho| - R, \\qquad n(p) = \\rho / |\\rho|
    """

    point: np.ndarray
    axis: np.ndarray
    radius: float
    length: float = 1.0
    kind: ClassVar[str] = "cylinder"

    def __post_init__(self) -> None:
        object.__setattr__(self, "point", finite_vector("cylinder point", self.point, 3))
        object.__setattr__(self, "axis", unit_vector("cylinder axis", self.axis))
        object.__setattr__(self, "radius", positive("cylinder radius", self.radius))
        object.__setattr__(self, "length", positive("cylinder length", self.length))
        object.__setattr__(self, "_c", tuple(self.point.tolist()))
        object.__setattr__(self, "_a", tuple(self.axis.tolist()))

    def query(self, p: np.ndarray) -> tuple[float, np.ndarray]:
        """``|rho| - R`` and ``rho / |rho|``."""
        cx, cy, cz = self._c  # type: ignore[attr-defined]
        ax, ay, az = self._a  # type: ignore[attr-defined]
        px, py, pz = p.tolist()
        dx, dy, dz = px - cx, py - cy, pz - cz
        s = dx * ax + dy * ay + dz * az
        rx, ry, rz = dx - s * ax, dy - s * ay, dz - s * az
        r = math.sqrt(rx * rx + ry * ry + rz * rz)
        if r < 1e-12:
            return -self.radius, np.array(_orthogonal(self.axis))
        return r - self.radius, np.array((rx / r, ry / r, rz / r))

    def support(self, direction: np.ndarray) -> np.ndarray:
        """The line of the curved face first met coming along ``direction``, at ``point``'s height on the axis."""
        u = unit_vector("direction", direction)
        across = u - (u @ self.axis) * self.axis
        norm = float(np.linalg.norm(across))
        if norm < 1e-9:
            raise ConfigError(
                f"a cylinder cannot be approached along its own axis {self.axis.round(3).tolist()}: its caps are "
                "not part of the contact surface"
            )
        return self.point - self.radius * across / norm

    def translated(self, offset: np.ndarray) -> Cylinder:
        """The cylinder moved by ``offset`` (3,) [m]."""
        return Cylinder(self.point + finite_vector("offset", offset, 3), self.axis, self.radius, self.length)

    def describe(self) -> dict[str, Any]:
        """``{"kind": "cylinder", "point", "axis", "radius", "length"}``."""
        return {
            "kind": self.kind,
            "point": self.point.tolist(),
            "axis": self.axis.tolist(),
            "radius": self.radius,
            "length": self.length,
        }


def _orthogonal(u: np.ndarray) -> tuple[float, float, float]:
    """A unit vector orthogonal to the unit ``u``."""
    other = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    w = np.cross(u, other)
    w /= np.linalg.norm(w)
    return float(w[0]), float(w[1]), float(w[2])
