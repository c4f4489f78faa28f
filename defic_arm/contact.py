"""Compliant contact between a sphere (or point) on the contact frame and a surface of any kind.

The normal force is a linear spring-damper (Kelvin-Voigt) that never pulls:

.. math::  f_n = \\max(0,\\; k\\,\\delta - c\\,\\dot{s}), \\qquad \\delta = r - d(p), \\quad
           \\dot{s} = n^T \\dot{p},

with the surface's signed distance :math:`d(p)` of the tip's centre :math:`p` and its outward normal
:math:`n` at the closest point (:class:`~defic_arm.surfaces.base.Surface`), penetration :math:`\\delta > 0`,
tip radius :math:`r`. The force acts along the local normal, so on a curved surface it turns with the
contact point. The damping comes from
a coefficient of restitution :math:`e` through the damping ratio :math:`\\zeta`, with :math:`c = 2\\zeta
\\sqrt{k m}` for the robot's apparent mass :math:`m` along :math:`n` (:meth:`Robot.apparent_mass`).

Restitution mapping. Because the force is clamped at zero, the body leaves the surface when
:math:`k\\delta + c\\dot\\delta = 0`, before the spring is back at rest. Solving the damped oscillator up to that
instant gives, for :math:`\\zeta < 1`,

.. math::  e(\\zeta) = \\exp\\left(-\\frac{\\zeta\\,(\\pi - 2\\arcsin\\zeta)}{\\sqrt{1-\\zeta^2}}\\right),

which :func:`damping_ratio` inverts. It falls from 1 at :math:`\\zeta = 0` to :math:`e^{-2} \\approx 0.135`
as :math:`\\zeta \\to 1`: restitutions below that are refused. (The unclamped formula
:math:`e^{-\\pi\\zeta/\\sqrt{1-\\zeta^2}}` would give a bouncier contact than asked.)

Friction (optional) is regularised Coulomb: :math:`f_t = -\\mu f_n\\, v_t / \\sqrt{|v_t|^2 + v_\\epsilon^2}`.

Signs follow :mod:`defic_arm.conventions`: the wrench is the one the surface exerts on the robot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from defic_arm.errors import ConfigError
from defic_arm.surfaces.base import Surface
from defic_arm.validation import positive

#: The lowest restitution that a clamped, under-damped spring-damper can produce, ``exp(-2)``.
MIN_RESTITUTION = math.exp(-2.0)

#: Largest ``omega * physics_dt`` accepted, with ``omega = sqrt(k / m)``: the semi-implicit Euler step is
#: stable below ``2 (sqrt(1 + zeta^2) - zeta)`` (about 1.7); 0.1 keeps about 30 steps in each contact. The
#: restitution's error is first order in ``omega * dt`` and grows as ``e`` falls: measured on the rail at
#: ``omega * dt = 0.07``, -0.2 % for e = 0.9, -1.5 % for e = 0.597, -5 % for e = 0.3 (1 % at 0.014).
MAX_OMEGA_DT = 0.1


def restitution(zeta: float) -> float:
    """Coefficient of restitution of the clamped spring-damper of damping ratio ``0 <= zeta < 1``."""
    if zeta <= 0.0:
        return 1.0
    return math.exp(-zeta * (math.pi - 2.0 * math.asin(zeta)) / math.sqrt(1.0 - zeta * zeta))


def damping_ratio(e: float) -> float:
    """Damping ratio of the clamped spring-damper that bounces back with restitution ``e``.

    The inverse of :func:`restitution`.
    """
    if not (MIN_RESTITUTION < e <= 1.0):
        raise ConfigError(
            f"restitution must be in ({MIN_RESTITUTION:.4f}, 1] for a spring-damper that never pulls, got {e!r}"
        )
    if e == 1.0:
        return 0.0
    return float(brentq(lambda z: restitution(z) - e, 0.0, 1.0 - 1e-12, xtol=1e-14))


@dataclass(frozen=True)
class CompliantContact:
    """A compliant contact on a surface: stiffness, restitution, friction and the tip's radius.

    Attributes:
        surface: The surface (:mod:`defic_arm.surfaces`).
        stiffness: Normal stiffness ``k`` [N/m].
        restitution: Coefficient of restitution ``e`` of an impact, in (0.135, 1].
        friction: Coulomb friction coefficient ``mu`` (0 for a frictionless surface).
        radius: Radius [m] of the sphere on the contact frame (0 for a point).
        slip_velocity: Regularisation velocity ``v_eps`` [m/s] of the friction law.
    """

    surface: Surface
    stiffness: float = 1e5
    restitution: float = 0.597
    friction: float = 0.0
    radius: float = 0.0
    slip_velocity: float = 1e-3
    zeta: float = field(init=False)

    def __post_init__(self) -> None:
        if not isinstance(self.surface, Surface):
            raise ConfigError(f"contact surface must be a defic_arm Surface (Plane, Sphere, ...), got {self.surface!r}")
        object.__setattr__(self, "stiffness", positive("contact stiffness", self.stiffness))
        object.__setattr__(self, "friction", positive("friction coefficient", self.friction, allow_zero=True))
        object.__setattr__(self, "radius", positive("tip radius", self.radius, allow_zero=True))
        object.__setattr__(self, "slip_velocity", positive("slip velocity", self.slip_velocity))
        object.__setattr__(self, "zeta", damping_ratio(positive("restitution", self.restitution)))

    def damping(self, apparent_mass: float) -> float:
        """Damping ``c = 2 zeta sqrt(k m)`` [N s/m] that gives the restitution for a body of ``apparent_mass`` [kg]."""
        return 2.0 * self.zeta * math.sqrt(self.stiffness * apparent_mass)

    def max_physics_dt(self, apparent_mass: float) -> float:
        """Largest physics step [s] accepted for this stiffness: ``MAX_OMEGA_DT * sqrt(m / k)``."""
        return MAX_OMEGA_DT * math.sqrt(apparent_mass / self.stiffness)

    def max_physics_dt_friction(self, tangent_mass: float, normal_force: float) -> float:
        """Largest physics step [s] that resolves the friction's slope near rest, ``mu f_n / v_eps``.

        The regularised friction is a damper of that slope below the slip velocity; the semi-implicit step
        keeps it stable and monotone while ``h slope / m_t <= 1`` (a light arm pressing hard needs small steps).
        ``inf`` without friction.
        """
        if self.friction == 0.0 or normal_force <= 0.0:
            return math.inf
        return tangent_mass * self.slip_velocity / (self.friction * normal_force)

    def wrench(
        self, p: np.ndarray, pdot: np.ndarray, damping: float, omega: np.ndarray | None = None
    ) -> tuple[np.ndarray | None, np.ndarray]:
        """Wrench (6,) the surface exerts on the robot, about the frame origin, world-aligned, and the local normal.

        Returns ``(wrench, n)``: ``wrench`` is ``None`` while apart; ``n`` (3,) is the outward normal at the
        surface point closest to ``p`` (read-only). An inner-loop function: a handful of NumPy calls, no
        validation.

        Args:
            p: Position (3,) [m] of the contact frame's origin (the sphere's centre).
            pdot: Its velocity (3,) [m/s].
            damping: Normal damping [N s/m], from :meth:`damping`.
            omega: The frame's angular velocity (3,) [rad/s]; with a sphere and friction, the slip is that of
                its lowest point, ``pdot + omega x (-r n)`` (a rolling sphere does not slip).
        """
        distance, normal = self.surface.query(p)
        depth = self.radius - distance
        if depth <= 0.0:
            return None, normal
        nx, ny, nz = normal.tolist()
        vx, vy, vz = pdot.tolist()
        vn = nx * vx + ny * vy + nz * vz
        fn = self.stiffness * depth - damping * vn
        if fn <= 0.0:
            return None, normal
        a, b = fn, 0.0  # force = a n - b pdot
        if self.friction > 0.0 and omega is not None:
            vx, vy, vz = (pdot + np.cross(omega, -self.radius * normal)).tolist()
            vn = nx * vx + ny * vy + nz * vz  # the rim's normal velocity equals the centre's: omega x n is tangent
        if self.friction > 0.0:
            # f_t = -mu fn v_t / sqrt(|v_t|^2 + v_eps^2), with v_t = pdot - vn n
            b = self.friction * fn / math.sqrt(max(vx * vx + vy * vy + vz * vz - vn * vn, 0.0) + self.slip_velocity**2)
            a = fn + b * vn
        force = (a * nx - b * vx, a * ny - b * vy, a * nz - b * vz)
        if self.radius > 0.0:
            return np.concatenate((force, np.cross(-self.radius * normal, force))), normal
        return np.array((*force, 0.0, 0.0, 0.0)), normal
