"""The controller contract and the algebra every force law shares.

A controller is built on the **nominal** robot model (never the simulated plant's) and is used as::

    controller.reset(q, v)                  # start a run afresh: integrators to zero
    tau = controller.torque(q, v, f_ext)    # once per control period, (nv,) [N m]

``f_ext`` is the measured contact wrench (6,), world-aligned, about the contact frame
(:mod:`defic_arm.conventions`). Every law returns ``tau = -tau_ref + g_hat(q)``.

The base class holds the force integral shared by all laws,

.. math::  z_F(t_k) = \\sum_{i<k} \\Delta t\\,\\bigl(\\tau_{des}(q_i) - J(q_i)^T f_{ext,i}\\bigr)
           \\approx \\int_0^{t_k} (\\tau_{des} - J^T f_{ext})\\,dt,

a left-rectangle sum: the measurement of tick ``k`` enters the integral after tick ``k``'s output, so that a
constant-rate law reproduces its closed form at the sampling instants (FIC: ``f = 5 + 575 t`` exactly).
Subclasses implement :meth:`Controller._reference` and keep their own integrators; :attr:`Controller.states`
shows them all.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np
import pinocchio as pin

from defic_arm.errors import ConfigError
from defic_arm.robot import WORLD_ALIGNED, Robot
from defic_arm.target import ForceTarget
from defic_arm.validation import positive


def gain_matrix(name: str, value: Any, n: int) -> np.ndarray | float:
    """A gain given as a scalar, a diagonal (n,) or a full (n, n) matrix, checked finite and non-negative."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{name} must be a number, a vector or a matrix of numbers, got {value!r}") from err
    if arr.ndim == 0:
        return positive(name, float(arr), allow_zero=True)
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} must be finite, got {arr.tolist()!r}")
    if arr.shape == (n,):
        if np.any(arr < 0):
            raise ConfigError(f"{name} must be >= 0, got {arr.tolist()!r}")
        return np.diag(arr)
    if arr.shape == (n, n):
        return arr
    raise ConfigError(f"{name} must be a scalar, a ({n},) diagonal or a ({n}, {n}) matrix; got shape {arr.shape}")


class Controller(ABC):
    """Base of every force law: the contract, the force integral and gravity compensation.

    Args:
        robot: The nominal model the law computes with (``J``, ``g_hat`` and, for DEFIC, ``M_hat``, ``C_hat``).
        target: The desired force ``f_des``.
        dt: Control period [s]: the integrators advance by ``dt`` at each :meth:`torque` call.
        K_I: Force-integral gain [1/s].

    Attributes:
        robot, target, dt, K_I: As given.
    """

    #: The registry name of the law (``"defic"``, ...).
    name: ClassVar[str] = ""

    def __init__(self, robot: Robot, target: ForceTarget, *, dt: float, K_I: float) -> None:
        target.check(robot.nv)
        self.robot = robot
        self.target = target
        self.dt = positive("control dt", dt)
        self.K_I = positive("K_I", K_I, allow_zero=True)
        self._z_force = np.zeros(robot.nv)
        self._q0 = robot.q_ref.copy()
        self._tau_des_const = target.kind == "torque"
        self._f_des6 = target.wrench  # (6,): tau_des = J^T f_des6 for a force or wrench target
        self._one_dof = robot.nv == 1
        self._limit: np.ndarray | None = None
        self.anti_windup = False

    # ------------------------------------------------------------------ the contract
    def reset(self, q: np.ndarray, v: np.ndarray) -> None:
        """Start a run afresh at state ``(q, v)``: every integrator to zero, ``q0 = q``."""
        self._z_force[:] = 0.0
        self._q0 = np.array(q, dtype=float)
        self._reset_own(q, v)

    def torque(self, q: np.ndarray, v: np.ndarray, wrench_contact_world: np.ndarray) -> np.ndarray:
        """Joint torque (nv,) [N m] for this control tick; advances the integrators by ``dt``.

        The inner-loop entry point: inputs are not validated (the simulator checked them once).
        """
        model, data = self.robot.model, self.robot.data
        J = pin.computeFrameJacobian(model, data, q, self.robot.frame_id, WORLD_ALIGNED)
        if self._one_dof:
            J = J.reshape(6, 1)  # eigenpy returns (6,) when nv == 1
        g = pin.computeGeneralizedGravity(model, data, q)
        JT = J.T  # (nv, 6)
        if self._tau_des_const:
            tau_des = self.target.value
            eps = tau_des - JT @ wrench_contact_world
        else:
            tau_des = JT @ self._f_des6
            eps = JT @ (self._f_des6 - wrench_contact_world)  # tau_des - J^T f_ext
        tau_ref = self._reference(q, v, J, tau_des)
        eps *= self.dt
        self._z_force += eps
        tau = g - tau_ref
        if self._limit is not None:
            applied = np.clip(tau, -self._limit, self._limit)
            if self.anti_windup:
                # back-calculation: the integral takes back what the actuator could not apply, so that the law's
                # state is the one that would have commanded the applied torque
                self._z_force += (tau - applied) / self._integral_gain
            tau = applied
        return tau

    def set_torque_limit(self, limit: np.ndarray | None, *, anti_windup: bool = True) -> None:
        """Saturate the output at ``[-limit, limit]`` (nv,) [N m] (``None``: no limit), with or without anti-windup.

        Anti-windup is back-calculation with the tracking time of one control period: after clipping, the force
        integral moves by ``(tau - tau_applied) / K``, where ``K`` multiplies it in the law. The law's state then
        matches the torque actually applied; for DEFIC this keeps its disturbance-observer identity
        ``S' + K S = 0`` true of the real input, so that the state does not wind up while the limit binds.
        """
        if limit is None:
            self._limit = None
            return
        lim = np.array(limit, dtype=float).reshape(-1)
        if lim.size != self.robot.nv or np.any(~(lim > 0)):
            raise ConfigError(f"torque limit must hold {self.robot.nv} values > 0, got {lim.tolist()!r}")
        self._limit = lim
        self.anti_windup = bool(anti_windup) and self._integral_gain > 0

    @property
    def _integral_gain(self) -> float:
        """The gain that multiplies the force integral in ``tau_ref``."""
        return self.K_I

    @property
    def states(self) -> dict[str, np.ndarray]:
        """Copies of the integrator states, by name: ``z_force`` (nv,) and the law's own."""
        return {k: s.copy() for k, s in self.state_views().items()}

    def state_views(self) -> dict[str, np.ndarray]:
        """Live views of the integrator states (updated in place every tick): read them, never write them."""
        return {"z_force": self._z_force, **self._own_states()}

    @property
    def gains(self) -> dict[str, Any]:
        """The law's gains by name, as given (for logs and summaries)."""
        return {"K_I": self.K_I}

    # ------------------------------------------------------------------ for subclasses
    @abstractmethod
    def _reference(self, q: np.ndarray, v: np.ndarray, J: np.ndarray, tau_des: np.ndarray) -> np.ndarray:
        """Return ``tau_ref`` (nv,) from the state, the Jacobian (6, nv) and ``tau_des``; advance own integrators.

        ``self._z_force`` still holds the integral up to the previous tick. ``self.robot.data`` holds the
        kinematics of ``q`` (the Jacobian and gravity were just computed).
        """

    def _reset_own(self, q: np.ndarray, v: np.ndarray) -> None:
        """Reset the law's own integrators (none by default)."""

    def _own_states(self) -> dict[str, np.ndarray]:
        """The law's own integrator states, as live arrays updated in place (none by default)."""
        return {}

    def __repr__(self) -> str:
        gains = ", ".join(f"{k}={v!r}" for k, v in self.gains.items())
        return f"{type(self).__name__}({gains})"
