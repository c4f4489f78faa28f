"""Force integral control, (2) of the paper, and its active-damping variant (11)."""

from __future__ import annotations

from typing import Any

import numpy as np

from defic_arm.controllers.base import Controller, gain_matrix
from defic_arm.robot import Robot
from defic_arm.targets.force import ForceTarget
from defic_arm.targets.task import Task


class FIC(Controller):
    """Force integral control with optional joint-space damping.

    Implements (2) of the paper (``K_V = 0``) and (11):

    .. math::  \\tau_{ref} = \\tau_{des} + K_I \\int (\\tau_{des} - J^T f_{ext})\\,dt + K_V \\dot q,
               \\qquad \\tau = -\\tau_{ref} + \\hat g(q)

    With ``K_V = K_I * m_hat`` on one DOF this is DEFIC (4), term for term. ``fic`` has ``K_V = 0``;
    :class:`FICActiveDamping` (``fic_ad``) takes it. FIC has no target dynamics of its own (it regulates the
    force error alone): a task's motion subspace is not controlled by it, only its force profile is followed.
    """

    name = "fic"

    def __init__(
        self,
        robot: Robot,
        target: ForceTarget | Task,
        *,
        dt: float,
        K_I: float,
        torque_limit: Any = None,
        anti_windup: bool = True,
    ) -> None:
        super().__init__(robot, target, dt=dt, K_I=K_I, torque_limit=torque_limit, anti_windup=anti_windup)
        self._K_V_given: Any = 0.0
        self.K_V: np.ndarray | float = 0.0

    def _reference(self, q: np.ndarray, v: np.ndarray, J: np.ndarray, tau_des: np.ndarray) -> np.ndarray:
        tau_ref = tau_des + self.K_I * self._z_force
        if np.ndim(self.K_V) == 0:
            return tau_ref + self.K_V * v if self.K_V else tau_ref
        return tau_ref + self.K_V @ v


class FICActiveDamping(FIC):
    """FIC with active damping, (11).

    Args:
        K_V: Velocity gain: scalar, diagonal (nv,) or matrix (nv, nv) [N m s/rad].
    """

    name = "fic_ad"

    def __init__(
        self,
        robot: Robot,
        target: ForceTarget | Task,
        *,
        dt: float,
        K_I: float,
        K_V: Any,
        torque_limit: Any = None,
        anti_windup: bool = True,
    ) -> None:
        super().__init__(robot, target, dt=dt, K_I=K_I, torque_limit=torque_limit, anti_windup=anti_windup)
        self._K_V_given = K_V
        self.K_V = gain_matrix("K_V", K_V, robot.nv)

    @property
    def gains(self) -> dict[str, Any]:
        """``K_I`` and ``K_V``."""
        return {"K_I": self.K_I, "K_V": self._K_V_given}
