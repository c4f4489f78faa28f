"""An infinite plane: a table, a wall, an inclined board."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from defic_arm.surfaces.base import Surface
from defic_arm.validation import finite_vector, unit_vector


@dataclass(frozen=True)
class Plane(Surface):
    """The plane through ``point`` (3,) [m] with unit outward ``normal`` (3,), which points toward the robot.

    .. math::  d(p) = n^T (p - p_0), \\qquad n(p) = n
    """

    point: np.ndarray
    normal: np.ndarray
    kind: ClassVar[str] = "plane"

    def __post_init__(self) -> None:
        object.__setattr__(self, "point", finite_vector("plane point", self.point, 3))
        object.__setattr__(self, "normal", unit_vector("plane normal", self.normal))
        self.normal.flags.writeable = False
        object.__setattr__(self, "_offset", float(self.normal @ self.point))
        object.__setattr__(self, "_n", tuple(self.normal.tolist()))

    def query(self, p: np.ndarray) -> tuple[float, np.ndarray]:
        """``n . (p - p0)`` and ``n``."""
        nx, ny, nz = self._n  # type: ignore[attr-defined]
        px, py, pz = p.tolist()  # plain floats: cheaper than NumPy calls on 3-vectors
        return nx * px + ny * py + nz * pz - self._offset, self.normal  # type: ignore[attr-defined]

    def support(self, direction: np.ndarray) -> np.ndarray:
        """``point``: a plane has no extreme point; its reference point is where the approach is aimed."""
        return self.point.copy()

    def translated(self, offset: np.ndarray) -> Plane:
        """The plane moved by ``offset`` (3,) [m] (only its component along the normal changes the plane)."""
        return Plane(self.point + finite_vector("offset", offset, 3), self.normal)

    def describe(self) -> dict[str, Any]:
        """``{"kind": "plane", "point": [...], "normal": [...]}``."""
        return {"kind": self.kind, "point": self.point.tolist(), "normal": self.normal.tolist()}
