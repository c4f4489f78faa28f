"""The controller contract and the algebra every force law shares.

A controller is built on the **nominal** robot model (never the simulated plant's) and is used as::

    controller.reset(q, v)                  # start a run afresh: integrators to zero, clock to 0
    tau = controller.torque(q, v, f_ext)    # once per control period, (nv,) [N m]

``f_ext`` is the measured contact wrench (6,), world-aligned, about the contact frame
(:mod:`defic_arm.conventions`). Every law returns ``tau = -tau_ref + g_hat(q)``, saturated at the torque
limit it was built with.

What the law regulates is a :class:`~defic_arm.targets.task.Task`: a fixed target (a constant force, wrench
or joint torques: the paper's setting) or a surface task, whose desired force ``f_des(t_k) = f(t_k) n`` follows
a force profile along the normal ``n`` of the law's own surface model under the tool, at the control instants
``t_k = k dt`` counted from :meth:`Controller.reset`. A plain :class:`~defic_arm.targets.force.ForceTarget` is
taken as a fixed target.

The base class holds the force integral shared by all laws,

.. math::  z_F(t_k) = \\sum_{i<k} \\Delta t\\,\\bigl(\\tau_{des}(q_i, t_i) - J(q_i)^T f_{ext,i}\\bigr)
           \\approx \\int_0^{t_k} (\\tau_{des} - J^T f_{ext})\\,dt,

a left-rectangle sum: the measurement of tick ``k`` enters the integral after tick ``k``'s output, so that a
constant-rate law reproduces its closed form at the sampling instants (FIC: ``f = 5 + 575 t`` exactly).
Subclasses implement :meth:`Controller._reference` and keep their own integrators; :attr:`Controller.states`
shows them all.

Torque limits are fixed when the law is built (``torque_limit``): the output is clipped to
``[-limit, limit]``, with anti-windup by back-calculation (after clipping, the force integral moves by
``(tau - tau_applied) / K``, ``K`` the gain that multiplies it), so that the law's state is the one that would
have commanded the applied torque; for DEFIC this keeps its disturbance-observer identity ``S' + K S = 0``
true of the real input.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np
import pinocchio as pin

from defic_arm.errors import ConfigError
from defic_arm.robot import WORLD_ALIGNED, Robot
from defic_arm.targets.force import ForceTarget
from defic_arm.targets.task import Task
from defic_arm.validation import flag, positive


def gain_matrix(name: str, value: Any, n: int) -> np.ndarray | float:
    """A gain given as a scalar, a diagonal (n,) or a full (n, n) matrix, checked finite and non-negative."""
    if isinstance(value, bool):
        raise ConfigError(f"{name} must be a number, a vector or a matrix of numbers, got {value!r}")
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


def torque_limits(robot: Robot, torque_limit: Any) -> np.ndarray | None:
    """The torque limit (nv,) [N m] for ``torque_limit``, or ``None`` for no limit.

    ``torque_limit`` is ``None``/``"none"``, ``"urdf"``, one value for every joint, or nv values > 0.

    ``"urdf"`` reads the model's effort limits, where 0, inf and 1.8e308 mean "not given" (no limit on that
    joint); a URDF with no limit at all gives ``None``.
    """
    if torque_limit is None or (isinstance(torque_limit, str) and torque_limit == "none"):
        return None
    if isinstance(torque_limit, str):
        if torque_limit != "urdf":
            raise ConfigError(
                f"torque_limit must be 'none', 'urdf' or {robot.nv} values > 0 [N m]; got {torque_limit!r}"
            )
        lim = robot.effort_limit
    elif isinstance(torque_limit, (int, float, np.floating)) and not isinstance(torque_limit, bool):
        lim = np.full(robot.nv, positive("torque_limit", torque_limit))
    else:
        if isinstance(torque_limit, bool):
            raise ConfigError(
                f"torque_limit must be 'none', 'urdf' or {robot.nv} values > 0 [N m]; got {torque_limit!r}"
            )
        try:
            lim = np.array(torque_limit, dtype=float).reshape(-1)
        except (TypeError, ValueError) as err:
            raise ConfigError(
                f"torque_limit must be 'none', 'urdf' or {robot.nv} values > 0 [N m]; got {torque_limit!r}"
            ) from err
        if lim.size != robot.nv or np.any(~(lim > 0)):
            raise ConfigError(
                f"torque_limit must be 'none', 'urdf' or {robot.nv} values > 0 [N m] (one per joint); "
                f"got {lim.tolist()!r}"
            )
    return None if np.all(np.isinf(lim)) else lim


class Controller(ABC):
    """Base of every force law: the contract, the desired force, the force integral and gravity compensation.

    Args:
        robot: The nominal model the law computes with (``J``, ``g_hat`` and, for DEFIC, ``M_hat``, ``C_hat``).
        target: The task (or a fixed :class:`~defic_arm.targets.force.ForceTarget`).
        dt: Control period [s]: the integrators and the task's clock advance by ``dt`` at each :meth:`torque` call.
        K_I: Force-integral gain [1/s].
        torque_limit: ``None``/``"none"``, ``"urdf"`` or (nv,) limits [N m] (:func:`torque_limits`).
        anti_windup: Back-calculation of the integrators at the limit.

    Attributes:
        robot, task, dt, K_I: As given.
        limit: The torque limit (nv,) [N m], or ``None``.
        f_des: The desired wrench (6,) of the last tick (world-aligned, live).
    """

    #: The registry name of the law (``"defic"``, ...).
    name: ClassVar[str] = ""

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
        task = Task.fixed(target) if isinstance(target, ForceTarget) else target
        if not isinstance(task, Task):
            raise ConfigError(f"a law's target is a Task or a ForceTarget, got {target!r}")
        if task.target is not None:
            task.target.check(robot.nv)
        self.robot = robot
        self.task = task
        self.dt = positive("control dt", dt)
        self.K_I = positive("K_I", K_I, allow_zero=True)
        self.limit = torque_limits(robot, torque_limit)
        self.anti_windup = flag("anti_windup", anti_windup) and self.limit is not None
        self._z_force = np.zeros(robot.nv)
        self._q0 = robot.q_ref.copy()
        self._k = 0
        self._tau_des_const = task.target is not None and task.target.kind == "torque"
        self.f_des = task.target.wrench if task.target is not None else np.zeros(6)
        self._surface = task.surface
        self._profile = None if task.target is not None else task.profile
        self.normal = np.full(3, np.nan)  # the law's surface normal under the tool at the last tick
        self._one_dof = robot.nv == 1

    # ------------------------------------------------------------------ the contract
    def reset(self, q: np.ndarray, v: np.ndarray) -> None:
        """Start a run afresh at state ``(q, v)``: every integrator to zero, the clock to 0, ``q0 = q``.

        Raises:
            ConfigError: The task cannot be laid out from ``q`` (a path off the surface or out of reach).
        """
        self._z_force[:] = 0.0
        self._q0 = np.array(q, dtype=float)
        self._k = 0
        self._reset_own(q, v)

    def torque(self, q: np.ndarray, v: np.ndarray, wrench_contact_world: np.ndarray) -> np.ndarray:
        """Joint torque (nv,) [N m] for this control tick; advances the integrators and the clock by ``dt``.

        The inner-loop entry point: inputs are not validated (the simulator checked them once).
        """
        model, data = self.robot.model, self.robot.data
        J = pin.computeFrameJacobian(model, data, q, self.robot.frame_id, WORLD_ALIGNED)
        if self._one_dof:
            J = J.reshape(6, 1)  # eigenpy returns (6,) when nv == 1
        g = pin.computeGeneralizedGravity(model, data, q)
        JT = J.T  # (nv, 6)
        if self._tau_des_const:
            tau_des = self.task.target.value  # type: ignore[union-attr]
            eps = tau_des - JT @ wrench_contact_world
        else:
            if self._profile is not None:
                self._desired_wrench(data.oMf[self.robot.frame_id].translation, wrench_contact_world)
            tau_des = JT @ self.f_des
            eps = JT @ (self.f_des - wrench_contact_world)  # tau_des - J^T f_ext
        tau_ref = self._reference(q, v, J, tau_des)
        eps *= self.dt
        self._z_force += eps
        self._k += 1
        tau = g - tau_ref
        if self.limit is not None:
            applied = np.clip(tau, -self.limit, self.limit)
            if self.anti_windup and self._integral_gain > 0:
                # back-calculation: the integral takes back what the actuator could not apply, so that the law's
                # state is the one that would have commanded the applied torque
                self._z_force += (tau - applied) / self._integral_gain
            tau = applied
        return tau

    def _desired_wrench(self, p: np.ndarray, wrench: np.ndarray) -> None:
        """``f_des = f(t_k) n`` with ``n`` the law's surface normal under the tool at ``p``; in place."""
        _, n = self._surface.query(p)  # type: ignore[union-attr]
        f = self._profile.value(self._k * self.dt)  # type: ignore[union-attr]
        self.normal = n
        self.f_des[:3] = f * n
        self._on_force(float(wrench[:3] @ n), f)

    def _on_force(self, f_normal_measured: float, f_normal_desired: float) -> None:
        """Hook: the measured and desired normal forces of this tick, before the law's output (the task clock)."""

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

    def reference_position(self) -> np.ndarray:
        """The tip-centre position (3,) [m] the law steers the tool to at the last tick (NaN: none)."""
        return np.full(3, np.nan)

    def tool_axis(self) -> np.ndarray:
        """The tool's axis (3,) in the contact frame: the task's (``+z`` without a motion task)."""
        return np.array([0.0, 0.0, 1.0])

    def timeline(self) -> dict[str, float | None]:
        """When the task's events happened in the last run [s]: ``touch``, ``path_start``, ``path_end``."""
        return {"touch_time": None, "path_start_time": None, "path_end_time": None}

    @property
    def gains(self) -> dict[str, Any]:
        """The law's gains by name, as given (for logs and summaries)."""
        return {"K_I": self.K_I}

    # ------------------------------------------------------------------ for subclasses
    @abstractmethod
    def _reference(self, q: np.ndarray, v: np.ndarray, J: np.ndarray, tau_des: np.ndarray) -> np.ndarray:
        """Return ``tau_ref`` (nv,) from the state, the Jacobian (6, nv) and ``tau_des``; advance own integrators.

        ``self._z_force`` still holds the integral up to the previous tick and ``self._k`` is this tick's
        index. ``self.robot.data`` holds the kinematics of ``q`` (the Jacobian, the contact frame's placement
        and gravity were just computed).
        """

    def _reset_own(self, q: np.ndarray, v: np.ndarray) -> None:
        """Reset the law's own integrators (none by default)."""

    def _own_states(self) -> dict[str, np.ndarray]:
        """The law's own integrator states, as live arrays updated in place (none by default)."""
        return {}

    def __repr__(self) -> str:
        gains = ", ".join(f"{k}={v!r}" for k, v in self.gains.items())
        return f"{type(self).__name__}({gains})"
