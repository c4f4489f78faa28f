"""DEFIC with active damping, (12) of the paper, on n joints in joint space or task space."""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
import pinocchio as pin

from defic_arm.controllers.base import gain_matrix
from defic_arm.controllers.defic import DEFIC, InertiaModel, MomentumForm
from defic_arm.controllers.motion import MotionGains
from defic_arm.errors import ConfigError
from defic_arm.robot import Robot
from defic_arm.targets.force import ForceTarget
from defic_arm.targets.task import Task
from defic_arm.validation import choice

DampingSpace = Literal["joint", "task"]
DAMPING_SPACES: tuple[str, ...] = ("joint", "task")


def task_damping(value: Any) -> np.ndarray:
    """Task-space damping (6, 6) from a scalar (translation only), a (3,) or (6,) diagonal, or a (6, 6) matrix."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"task-space b_hat must be numbers, got {value!r}") from err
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


#: Time constant [s] of the mass-proportional damping ``b_hat = "auto"``: ``B = diag(M_hat(q0)) / 0.05 s``.
AUTO_DAMPING_TIME = 0.05


def mass_proportional_damping(robot: Robot, q: np.ndarray, time_constant: float = AUTO_DAMPING_TIME) -> np.ndarray:
    """Joint damping (nv,) ``diag(M(q)) / time_constant``: each joint's own inertia over a time constant.

    What ``b_hat = "auto"`` means in joint space: it scales with the robot (the same law serves a 30 g
    finger and a 30 kg arm) and keeps ``B dt / M`` far below the explicit-Euler limit of 2.
    """
    return np.diag(robot.mass_matrix(q)) / time_constant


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

    With a task that controls its motion, the motion's target dynamics (:mod:`defic_arm.controllers.motion`:
    the tangent spring, the orientation, a redundant arm's posture in its null space) add to ``B qd`` the same
    way, inside the law.

    Args:
        b_hat: Nominal damping [N s/m or N m s/rad]; in joint space ``"auto"`` for
            :func:`mass_proportional_damping` at the reset configuration.
        damping: ``"joint"`` (default) or ``"task"``.
    """

    name = "defic_ad"

    def __init__(
        self,
        robot: Robot,
        target: ForceTarget | Task,
        *,
        dt: float,
        K_I: float,
        b_hat: Any,
        damping: DampingSpace = "joint",
        momentum: MomentumForm = "paper",
        inertia: InertiaModel = "full",
        coriolis: bool = True,
        motion: MotionGains | None = None,
        torque_limit: Any = None,
        anti_windup: bool = True,
    ) -> None:
        super().__init__(
            robot,
            target,
            dt=dt,
            K_I=K_I,
            momentum=momentum,
            inertia=inertia,
            coriolis=coriolis,
            motion=motion,
            torque_limit=torque_limit,
            anti_windup=anti_windup,
        )
        self.damping = choice("damping", damping, DAMPING_SPACES)
        self._b_hat_given = b_hat
        if self.damping == "joint":
            if isinstance(b_hat, str) and b_hat == "auto":
                b_hat_value = mass_proportional_damping(robot, robot.q_ref)
            else:
                b_hat_value = b_hat
            B = gain_matrix("b_hat", b_hat_value, robot.nv)
            self._B = B * np.eye(robot.nv) if np.ndim(B) == 0 else B
        elif isinstance(b_hat, str):
            raise ConfigError(f"b_hat={b_hat!r} is only defined in joint space; give numbers for damping='task'")
        else:
            self._B_x = task_damping(b_hat)
        self._z_B = np.zeros(robot.nv)  # int(B qd), the state shown as z_damping

    def _reset_own(self, q: np.ndarray, v: np.ndarray) -> None:
        super()._reset_own(q, v)
        self._z_B[:] = 0.0
        if isinstance(self._b_hat_given, str):  # "auto": the inertia where the run starts
            self._B = np.diag(mass_proportional_damping(self.robot, np.asarray(q)))

    def _own_states(self) -> dict[str, np.ndarray]:
        return {**super()._own_states(), "z_damping": self._z_B}

    def _reference(self, q: np.ndarray, v: np.ndarray, J: np.ndarray, tau_des: np.ndarray) -> np.ndarray:
        s = self._momentum(q, v)  # leaves M_hat(q) in self.robot.data.M, which the motion's null space needs
        if self.damping == "joint":
            Bv = self._B @ v
            self._z_B[:] = self._B @ pin.difference(self.robot.model, self._q0, q)  # (12)'s b_hat (x - x0)
            s += self._z_B
        else:
            Bv = J.T @ (self._B_x @ (J @ v))
            s += self._z_B
            self._z_B += self.dt * Bv  # int(B qd), online: no closed form in task space
        T = self._motion_torque(q, v, J)
        s += self._z_force
        if T is not None:
            s += self._z_motion
            self._z_motion += self.dt * T
        s *= self.gain
        s += tau_des
        s += Bv
        if T is not None:
            s += T
        return s

    @property
    def gains(self) -> dict[str, Any]:
        """DEFIC's gains with ``b_hat`` and ``damping``."""
        return {**super().gains, "b_hat": self._b_hat_given, "damping": self.damping}
