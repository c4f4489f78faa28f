"""DEFIC with active damping, (12) of the paper, on n joints in joint space or task space."""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
import pinocchio as pin

from defic_arm.controllers.base import gain_matrix
from defic_arm.controllers.defic import DEFIC, MomentumForm
from defic_arm.errors import ConfigError
from defic_arm.robot import Robot
from defic_arm.target import ForceTarget
from defic_arm.validation import choice

DampingSpace = Literal["joint", "task"]
DAMPING_SPACES: tuple[str, ...] = ("joint", "task")


def task_damping(value: Any) -> np.ndarray:
    """Task-space damping (6, 6) from a scalar (translation only), a (3,) or (6,) diagonal, or a (6, 6) matrix."""
    arr = np.array(value, dtype=float)
    if arr.ndim == 0 or arr.shape == (3,):
        diag = np.zeros(6)
        diag[:3] = arr
        arr = diag
    if arr.shape == (6,):
        arr = np.diag(arr)
    if arr.shape != (6, 6) or not np.all(np.isfinite(arr)) or np.any(np.diag(arr) < 0):
        raise ConfigError(
            f"task-space b_hat must be a scalar, a (3,) or (6,) non-negative diagonal or a (6, 6) matrix; got {value!r}"
        )
    return arr


class DEFICActiveDamping(DEFIC):
    """DEFIC whose target closed loop has a damper: (12) of the paper and its n-DOF form.

    On one DOF, (12) is ``f_ref = f_des + K_I int(f_des - f_ext) + (K_I m_hat + b_hat) xd + K_I b_hat (x - x0)``,
    whose closed loop is ``f_ext - f_des = m_hat xdd + b_hat xd``: in free motion the velocity tends to
    ``|f_des| / b_hat`` with time constant ``m_hat / b_hat``. On n joints the target is

    .. math::  J^T (f_{ext} - f_{des}) = \\hat M \\ddot q + \\hat C \\dot q + B \\dot q,

    reached by DEFIC (16) with ``tau_des' = tau_des + B qd`` in place of ``tau_des``:

    .. math::  \\tau_{ref} = \\tau_{des} + B\\dot q + K\\Bigl(\\int(\\tau_{des} - J^T f_{ext})\\,dt
               + \\int B\\dot q\\,dt + \\hat M\\dot q - \\int h\\,dt\\Bigr)

    ``damping="joint"``: ``B = b_hat`` (scalar, (nv,) or (nv, nv)) and ``int(B qd) = B * difference(q0, q)``,
    exactly (12)'s ``K_I b_hat (x - x0)``. ``damping="task"``: ``B = J^T B_x J`` with ``B_x`` (6, 6) at the
    contact frame (a scalar damps translation only), ``int(B qd)`` integrated online. On the rail both coincide.

    Args:
        b_hat: Nominal damping [N s/m or N m s/rad].
        damping: ``"joint"`` (default) or ``"task"``.
    """

    name = "defic_ad"

    def __init__(
        self,
        robot: Robot,
        target: ForceTarget,
        *,
        dt: float,
        K_I: float,
        b_hat: Any,
        damping: DampingSpace = "joint",
        momentum: MomentumForm = "paper",
    ) -> None:
        super().__init__(robot, target, dt=dt, K_I=K_I, momentum=momentum)
        self.damping = choice("damping", damping, DAMPING_SPACES)
        self._b_hat_given = b_hat
        if self.damping == "joint":
            B = gain_matrix("b_hat", b_hat, robot.nv)
            self._B = B * np.eye(robot.nv) if np.ndim(B) == 0 else B
        else:
            self._B_x = task_damping(b_hat)
        self._z_B = np.zeros(robot.nv)

    def _reset_own(self, q: np.ndarray, v: np.ndarray) -> None:
        super()._reset_own(q, v)
        self._z_B[:] = 0.0

    def _own_states(self) -> dict[str, np.ndarray]:
        return {**super()._own_states(), "z_damping": self._z_B}

    def _reference(self, q: np.ndarray, v: np.ndarray, J: np.ndarray, tau_des: np.ndarray) -> np.ndarray:
        if self.damping == "joint":
            Bv = self._B @ v
            self._z_B[:] = self._B @ pin.difference(self.robot.model, self._q0, q)
            z_B = self._z_B
        else:
            Bv = J.T @ (self._B_x @ (J @ v))
            z_B = self._z_B.copy()
            self._z_B += self.dt * Bv
        s = self._momentum(q, v)
        s += self._z_force
        s += z_B
        s *= self.gain
        s += tau_des
        s += Bv
        return s

    @property
    def gains(self) -> dict[str, Any]:
        """DEFIC's gains with ``b_hat`` and ``damping``."""
        return {**super().gains, "b_hat": self._b_hat_given, "damping": self.damping}
