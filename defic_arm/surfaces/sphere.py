"""A sphere, pressed on from the outside: a ball, a dome, a curved work piece."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from defic_arm.surfaces.base import Surface
from defic_arm.validation import finite_vector, positive, unit_vector


@dataclass(frozen=True)
class Sphere(Surface):
    """The outside of a sphere of centre ``center`` (3,) [m] and ``radius`` [m].

    .. math::  d(p) = |p - c| - R, \\qquad n(p) = \\frac{p - c}{|p - c|}
    """

    center: np.ndarray
    radius: float
    kind: ClassVar[str] = "sphere"

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", finite_vector("sphere center", self.center, 3))
        object.__setattr__(self, "radius", positive("sphere radius", self.radius))
        object.__setattr__(self, "_c", tuple(self.center.tolist()))

    def query(self, p: np.ndarray) -> tuple[float, np.ndarray]:
        """``|p - c| - R`` and ``(p - c) / |p - c|`` (``+z`` at the centre itself)."""
        cx, cy, cz = self._c  # type: ignore[attr-defined]
        px, py, pz = p.tolist()
        dx, dy, dz = px - cx, py - cy, pz - cz
        r = math.sqrt(dx * dx + dy * dy + dz * dz)
        if r < 1e-12:
            return -self.radius, np.array((0.0, 0.0, 1.0))
        return r - self.radius, np.array((dx / r, dy / r, dz / r))

    def support(self, direction: np.ndarray) -> np.ndarray:
        """``c - R u`` for the unit approach direction ``u``."""
        return self.center - self.radius * unit_vector("direction", direction)

    def translated(self, offset: np.ndarray) -> Sphere:
        """The sphere moved by ``offset`` (3,) [m]."""
        return Sphere(self.center + finite_vector("offset", offset, 3), self.radius)

    def describe(self) -> dict[str, Any]:
        """``{"kind": "sphere", "center": [...], "radius": R}``."""
        return {"kind": self.kind, "center": self.center.tolist(), "radius": self.radius}
