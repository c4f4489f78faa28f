"""The contract of a rigid surface: signed distance, outward normal, closest point, placement.

A :class:`Surface` answers one question in the inner loop, :meth:`Surface.query`: for a point ``p`` (the
centre of the tool's tip sphere), the signed distance ``d`` from ``p`` to the surface (positive on the
robot's side, negative inside the body) and the unit **outward normal** ``n`` at the closest point, the normal
that points from the surface toward the robot (:mod:`defic_arm.conventions`). The closest point is
``p - d n``. Where the distance is differentiable, ``n`` is its gradient: ``d(p + e) = d(p) + n . e + O(e^2)``
(``tests/test_surfaces.py`` checks it by finite differences on every kind).

Every other method serves set-up, paths and drawing, never the inner loop: :meth:`Surface.support` (the
first point a body moving along a direction touches), :meth:`Surface.translated` (the same surface moved, for
a nominal model that is off by some millimetres), :meth:`Surface.describe` (plain data, stored with a
trajectory and read back by :func:`~defic_arm.surfaces.surface_from_description`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np


class Surface(ABC):
    """A rigid surface the tool presses on (see the module docstring for the contract)."""

    #: The registry name of the surface kind (``"plane"``, ``"sphere"``, ...).
    kind: ClassVar[str] = ""

    @abstractmethod
    def query(self, p: np.ndarray) -> tuple[float, np.ndarray]:
        """Signed distance [m] of ``p`` (3,) to the surface and the unit outward normal (3,) at its closest point.

        An inner-loop function: no validation, and the returned normal must not be written to.
        """

    def closest_point(self, p: np.ndarray) -> np.ndarray:
        """The point (3,) [m] of the surface closest to ``p`` (3,)."""
        d, n = self.query(np.asarray(p, dtype=float))
        return np.asarray(p, dtype=float) - d * n

    @abstractmethod
    def support(self, direction: np.ndarray) -> np.ndarray:
        """The point (3,) [m] that a body coming along the unit ``direction`` (3,) touches first.

        The surface's extreme point against ``direction``: ``argmin over the surface of direction . x``
        (for an unbounded surface, the point where the line of approach through the surface's reference point
        meets it).
        """

    @abstractmethod
    def translated(self, offset: np.ndarray) -> Surface:
        """The same surface moved by ``offset`` (3,) [m]."""

    @abstractmethod
    def describe(self) -> dict[str, Any]:
        """Plain data (JSON-able) that :func:`~defic_arm.surfaces.surface_from_description` turns back into it."""

    def signed_distance(self, p: np.ndarray) -> float:
        """Signed distance [m] of ``p`` (3,): positive on the robot's side."""
        return self.query(np.asarray(p, dtype=float))[0]

    def normal_at(self, p: np.ndarray) -> np.ndarray:
        """Unit outward normal (3,) at the point of the surface closest to ``p`` (a copy)."""
        return np.array(self.query(np.asarray(p, dtype=float))[1], dtype=float)
