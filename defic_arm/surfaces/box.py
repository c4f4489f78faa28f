"""A box, pressed on from the outside: a block on the table, a step, an edge to follow."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
import pinocchio as pin

from defic_arm.errors import ConfigError
from defic_arm.surfaces.base import Surface
from defic_arm.validation import finite_vector, unit_vector


@dataclass(frozen=True)
class Box(Surface):
    """A box of full edge lengths ``size`` (3,) [m], centred at ``center`` (3,), turned by ``rpy`` (3,) [rad].

    ``rotation_box_to_world = pin.rpy.rpyToMatrix(rpy)``. The exact signed distance of a box: with ``x`` the
    point in box axes and ``e = |x| - size / 2`` per axis,

    .. math::  d = \\bigl|\\max(e, 0)\\bigr| + \\min(\\max_i e_i, 0)

    and the normal its gradient: across a face the face's normal, around an edge or a corner the direction
    from the nearest point of the box (so the normal turns smoothly around edges and corners). Inside,
    the normal of the nearest face.
    """

    center: np.ndarray
    size: np.ndarray
    rpy: np.ndarray = field(default_factory=lambda: np.zeros(3))
    kind: ClassVar[str] = "box"

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", finite_vector("box center", self.center, 3))
        size = finite_vector("box size", self.size, 3)
        if np.any(size <= 0):
            raise ConfigError(f"box size must hold 3 edge lengths > 0 [m], got {size.tolist()!r}")
        object.__setattr__(self, "size", size)
        object.__setattr__(self, "rpy", finite_vector("box rpy", self.rpy, 3))
        R = pin.rpy.rpyToMatrix(*self.rpy.tolist())
        object.__setattr__(self, "rotation", R)
        object.__setattr__(self, "_half", 0.5 * size)

    def query(self, p: np.ndarray) -> tuple[float, np.ndarray]:
        """The box's signed distance and its gradient (see the class docstring)."""
        R: np.ndarray = self.rotation  # type: ignore[attr-defined]
        x = (p - self.center) @ R  # box axes: R^T (p - c)
        e = np.abs(x) - self._half  # type: ignore[attr-defined]
        outside = np.maximum(e, 0.0)
        norm = math.sqrt(float(outside @ outside))
        if norm > 0.0:
            grad = np.sign(x) * outside / norm
            return norm, R @ grad
        i = int(np.argmax(e))  # inside (or on the surface): the nearest face
        grad = np.zeros(3)
        grad[i] = 1.0 if x[i] >= 0 else -1.0
        return float(e[i]), R @ grad

    def support(self, direction: np.ndarray) -> np.ndarray:
        """The point of the box first met coming along ``direction`` (a face centre, an edge midpoint or a corner)."""
        u = unit_vector("direction", direction)
        R: np.ndarray = self.rotation  # type: ignore[attr-defined]
        local = u @ R
        sign = np.where(np.abs(local) > 1e-9, -np.sign(local), 0.0)
        return self.center + R @ (sign * self._half)  # type: ignore[attr-defined]

    def translated(self, offset: np.ndarray) -> Box:
        """The box moved by ``offset`` (3,) [m]."""
        return Box(self.center + finite_vector("offset", offset, 3), self.size, self.rpy)

    def describe(self) -> dict[str, Any]:
        """``{"kind": "box", "center", "size", "rpy"}``."""
        return {"kind": self.kind, "center": self.center.tolist(), "size": self.size.tolist(), "rpy": self.rpy.tolist()}
