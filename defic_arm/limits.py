"""The joints' own limits in the plant: a stiff, damped stop at each URDF position limit.

Each joint of one coordinate (revolute, prismatic) whose URDF gives finite position limits ``lo < hi`` meets
a one-sided spring-damper there, in the plant only (the controller does not know it):

.. math::  \\tau_{lim} = \\begin{cases} \\min\\bigl(0,\\; -k (q - q_{hi}) - c\\,\\dot q\\bigr) & q > q_{hi} \\\\
           \\max\\bigl(0,\\; -k (q - q_{lo}) - c\\,\\dot q\\bigr) & q < q_{lo} \\\\ 0 & \\text{otherwise,}
           \\end{cases}

a stop that pushes the joint back and never pulls it in. Its stiffness and damping come from the joint's
own inertia ``M_jj(q0)`` and the physics step ``h``: ``k = M_jj w^2``, ``c = 2 M_jj w`` (critically damped)
with ``w h = LIMIT_OMEGA_DT``, the stiffest stop that the semi-implicit Euler step still resolves with margin.
A torque ``tau`` pressing a joint into its stop sinks it by about ``tau / k`` (a few milliradians on an arm).
Continuous joints (two coordinates) and joints without finite limits have no stop. A run that reaches a
stop says so in its summary (:mod:`defic_arm.analysis`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from defic_arm.errors import ConfigError
from defic_arm.robot import Robot

#: ``w h`` of the joint stops: ``w = LIMIT_OMEGA_DT / physics_dt``.
LIMIT_OMEGA_DT = 0.05


@dataclass(frozen=True)
class JointLimits:
    """The URDF's position and velocity limits of a robot's one-coordinate joints.

    Attributes:
        q_index: (L,) indices into ``q`` of the limited joints.
        v_index: (L,) their indices into ``v``.
        lower, upper: (L,) position limits [rad or m].
        names: (L,) joint names.
        velocity: (nv,) velocity limits [rad/s or m/s], ``inf`` where the URDF gives none (0, inf or 1.8e308).
    """

    q_index: np.ndarray
    v_index: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    names: tuple[str, ...]
    velocity: np.ndarray

    @classmethod
    def of(cls, robot: Robot) -> JointLimits:
        """The limits that ``robot``'s model gives."""
        model = robot.model
        qi, vi, lo, hi, names = [], [], [], [], []
        for j in range(1, model.njoints):
            joint = model.joints[j]
            if joint.nq != 1 or joint.nv != 1:
                continue
            low, high = float(model.lowerPositionLimit[joint.idx_q]), float(model.upperPositionLimit[joint.idx_q])
            if np.isfinite(low) and np.isfinite(high) and low < high and max(abs(low), abs(high)) < 1e10:
                qi.append(joint.idx_q)
                vi.append(joint.idx_v)
                lo.append(low)
                hi.append(high)
                names.append(model.names[j])
        velocity = np.array(model.velocityLimit, dtype=float)
        velocity[(velocity <= 0) | (velocity > 1e300)] = np.inf
        return cls(np.array(qi, dtype=int), np.array(vi, dtype=int), np.array(lo), np.array(hi), tuple(names), velocity)

    def check_inside(self, q: np.ndarray, name: str = "q0") -> None:
        """Refuse a configuration outside the position limits, naming the joint, its value and its range.

        Raises:
            ConfigError: A joint is outside ``[lower, upper]``.
        """
        x = np.asarray(q, dtype=float)[self.q_index]
        bad = np.nonzero((x < self.lower - 1e-9) | (x > self.upper + 1e-9))[0]
        if bad.size:
            i = int(bad[0])
            raise ConfigError(
                f"{name}: joint {self.names[i]!r} is at {x[i]:.6g}, outside its URDF limits "
                f"[{self.lower[i]:.6g}, {self.upper[i]:.6g}]"
                + (f" (and {bad.size - 1} more joints)" if bad.size > 1 else "")
            )

    def stops(self, robot: Robot, q0: np.ndarray, physics_dt: float) -> JointStops | None:
        """The plant's stops for a physics step (``None`` if no joint has a limit)."""
        if self.q_index.size == 0:
            return None
        w = LIMIT_OMEGA_DT / physics_dt
        inertia = np.diag(robot.mass_matrix(q0))[self.v_index]
        return JointStops(self, inertia * w * w, 2.0 * inertia * w)


@dataclass(frozen=True)
class JointStops:
    """The one-sided spring-dampers at the position limits (module docstring): stiffness and damping (L,)."""

    limits: JointLimits
    stiffness: np.ndarray
    damping: np.ndarray

    def torque(self, q: np.ndarray, v: np.ndarray) -> np.ndarray | None:
        """The stops' torque (nv,) [N m], or ``None`` while every joint is inside its limits (the common case)."""
        lim = self.limits
        x = q[lim.q_index]
        above, below = x > lim.upper, x < lim.lower
        if not (above.any() or below.any()):
            return None
        xd = v[lim.v_index]
        push = np.zeros_like(x)
        push[above] = np.minimum(
            0.0, -self.stiffness[above] * (x[above] - lim.upper[above]) - self.damping[above] * xd[above]
        )
        push[below] = np.maximum(
            0.0, -self.stiffness[below] * (x[below] - lim.lower[below]) - self.damping[below] * xd[below]
        )
        out = np.zeros(v.shape[0])
        out[lim.v_index] = push
        return out


__all__ = ["LIMIT_OMEGA_DT", "JointLimits", "JointStops"]
