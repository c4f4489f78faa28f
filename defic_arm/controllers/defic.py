"""DEFIC, the D'Alembertian-force-Error based Force Integral Control: (4), (7) and (16) of the paper.

With a surface task that controls its motion subspace (:mod:`defic_arm.controllers.motion`), the law's
desired generalised force carries the motion's target dynamics, ``w = tau_des - J^T F - N^T tau_0``, in both
places where (16) has ``tau_des``: the closed loop is then (17) with those terms on its right-hand side.
"""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np
import pinocchio as pin

from defic_arm.controllers.base import Controller
from defic_arm.controllers.motion import MotionGains, MotionImpedance
from defic_arm.errors import ConfigError
from defic_arm.robot import Robot, is_prismatic, symmetric_crba
from defic_arm.targets.force import ForceTarget
from defic_arm.targets.task import Task
from defic_arm.validation import choice, flag, positive

MomentumForm = Literal["paper", "exact"]
MOMENTUM_FORMS: tuple[str, ...] = ("paper", "exact")
InertiaModel = Literal["full", "diagonal"]
INERTIA_MODELS: tuple[str, ...] = ("full", "diagonal")


class DEFIC(Controller):
    """DEFIC on n joints, (16) of the paper, with the momentum term in the paper's form or the exact one.

    .. math::  \\tau_{ref} = \\tau_{des} + K \\int (\\tau_{des} - J^T f_{ext})\\,dt
               + K \\Bigl(\\hat M(q)\\dot q - \\int h(q, \\dot q)\\,dt\\Bigr), \\qquad \\tau = -\\tau_{ref} + \\hat g(q)

    with ``h = 1/2 Mdot qd`` (``momentum="paper"``, (16) as written) or ``h = C^T qd`` (``momentum="exact"``).
    Integrating ``M qdd + C qd`` by parts gives ``M qd - int((Mdot - C) qd)``, and with Pinocchio's
    Christoffel-consistent ``C`` (``Mdot = C + C^T``) the integrand is ``C^T qd``. The paper's ``1/2 Mdot qd``
    differs from it by ``1/2 (C^T - C) qd``, a torque that does no work but is not small on an arm. With
    ``exact`` the closed loop is (17), ``J^T (f_ext - f_des) = M qdd + C qd``; with ``paper`` it carries that
    residual (:func:`defic_arm.analysis.closed_loop_residual` measures it). On one DOF both are (4).

    The integral constant ``M(q(0)) qd(0)`` is omitted, as in (16); it is zero from rest.

    The gain is ``K = K_I`` (:class:`DEFICAuxiliary` adds ``1/gamma^2``).

    The nominal model can be simplified as the paper suggests after (17): ``inertia="diagonal"`` uses
    ``diag(M_hat)`` (decoupled joints), whose momentum integrand is ``diag(C) qd`` in both forms (for a diagonal
    inertia ``1/2 Mdot = diag(C)``; the cross terms of the exact gradient are dropped with the coupling);
    ``coriolis=False`` drops the integral of ``h`` altogether. The DOB view says the loop still behaves like
    the nominal model at frequencies below ``K_I``.

    Args:
        momentum: ``"paper"`` (default) or ``"exact"``.
        inertia: ``"full"`` (default) or ``"diagonal"``.
        coriolis: Whether the momentum term integrates ``h`` (default ``True``).
        motion: The motion subspace's target dynamics (:class:`~defic_arm.controllers.motion.MotionGains`),
            used when the task controls its motion; default gains if ``None``.
        torque_limit, anti_windup: As :class:`~defic_arm.controllers.base.Controller`.
    """

    name = "defic"

    def __init__(
        self,
        robot: Robot,
        target: ForceTarget | Task,
        *,
        dt: float,
        K_I: float,
        momentum: MomentumForm = "paper",
        inertia: InertiaModel = "full",
        coriolis: bool = True,
        motion: MotionGains | None = None,
        torque_limit: Any = None,
        anti_windup: bool = True,
    ) -> None:
        super().__init__(robot, target, dt=dt, K_I=K_I, torque_limit=torque_limit, anti_windup=anti_windup)
        self.momentum = choice("momentum", momentum, MOMENTUM_FORMS)
        self.inertia = choice("inertia", inertia, INERTIA_MODELS)
        self.coriolis = flag("coriolis", coriolis)
        self._diagonal = self.inertia == "diagonal"
        self.gamma: float | None = None
        #: The gain that multiplies both integrals: ``K_I``, or ``K_I + 1/gamma^2`` with the auxiliary input.
        self.gain = self.K_I
        self._z_h = np.zeros(robot.nv)
        self._exact = self.momentum == "exact"
        self._half_dt = 0.5 * self.dt
        # On a model whose inertia cannot change (prismatic joints only), C = 0: skip computing it.
        self._constant_inertia = all(is_prismatic(j) for j in robot.model.joints[1:])
        self._use_h = self.coriolis and not self._constant_inertia
        self.motion: MotionImpedance | None = None
        if self.task.motion or (self.task.surface is not None and self.task.approach_speed is not None):
            # the motion's target dynamics; without the motion task, only its damper along the normal
            self.motion = MotionImpedance(robot, self.task, motion or MotionGains(), self.dt)
        self._z_motion = np.zeros(robot.nv)  # int(-J^T F - N^T tau_0) dt: the motion's part of the integral

    @property
    def _integral_gain(self) -> float:
        return self.gain

    def _reset_own(self, q: np.ndarray, v: np.ndarray) -> None:
        self._z_h[:] = 0.0
        self._z_motion[:] = 0.0
        if self.motion is not None:
            self.motion.reset(q)

    def _own_states(self) -> dict[str, np.ndarray]:
        if self.motion is None:
            return {"z_momentum": self._z_h}
        return {"z_momentum": self._z_h, "z_motion": self._z_motion}

    def _on_force(self, f_normal_measured: float, f_normal_desired: float) -> None:
        if self.motion is not None:
            self.motion.update_clock(self._k, f_normal_measured, f_normal_desired)

    def reference_position(self) -> np.ndarray:
        """The tip-centre position (3,) [m] the motion task steers to at the last tick (NaN without motion)."""
        if self.motion is None or self.motion.reference is None:
            return np.full(3, np.nan)
        return self.motion.reference.position[self.motion.row(self._k - 1)]

    def tool_axis(self) -> np.ndarray:
        """The motion task's tool axis (3,) in the contact frame (``+z`` without one)."""
        if self.motion is None or self.motion.reference is None:
            return super().tool_axis()
        return self.motion.reference.tool_axis

    def timeline(self) -> dict[str, float | None]:
        """The touch, and the path's start and end [s] in the last run (``None``: did not happen)."""
        motion = self.motion
        if motion is None or motion.touch is None:
            return super().timeline()
        assert motion.reference is not None and motion.path_start is not None
        start = motion.path_start * self.dt
        end = None
        if motion.reference.path is not None:
            end = start + motion.reference.path.duration
        return {"touch_time": motion.touch * self.dt, "path_start_time": start, "path_end_time": end}

    def _motion_torque(self, q: np.ndarray, v: np.ndarray, J: np.ndarray) -> np.ndarray | None:
        """``-(J^T F + N^T tau_0)`` (nv,): the motion's part of ``w``; ``None`` without motion.

        Needs ``self.robot.data.M`` from this tick's ``crba`` (:meth:`_momentum` computed it); the inertia at
        the contact frame, ``Lambda = (J M^-1 J^T)^-1``, is the law's own model's (diagonal if so configured).
        """
        motion = self.motion
        if motion is None:
            return None
        M = symmetric_crba(self.robot.data.M)
        Jc = J[: motion.rows]  # the rows the motion controls
        X = np.linalg.solve(np.diag(np.diag(M)) if self._diagonal else M, Jc.T)  # M^-1 J_c^T (nv, rows)
        Lam = np.linalg.pinv(Jc @ X, rcond=1e-8, hermitian=True)
        placement = self.robot.data.oMf[self.robot.frame_id]
        F = motion.wrench(self._k, placement.translation, placement.rotation, J @ v, self.normal, Lam)
        T = Jc.T @ F
        if motion._use_posture:
            T += motion.null_torque(q, v, X, Lam, Jc)
        T *= -1.0
        return T

    def _momentum(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``M_hat(q) v - int(h)`` (a fresh array); advances ``int(h)`` by ``dt``."""
        model, data = self.robot.model, self.robot.data
        M = pin.crba(model, data, q)
        p = np.diag(M) * v if self._diagonal else symmetric_crba(M) @ v
        p -= self._z_h
        if self._use_h:
            C = pin.computeCoriolisMatrix(model, data, q, v)
            if self._diagonal:  # the diagonal model's own Mdot: diag(C + C^T) = 2 diag(C)
                self._z_h += np.diag(C) * (self.dt * v)
            elif self._exact:
                self._z_h += (self.dt * v) @ C  # dt C^T v
            else:
                self._z_h += (C + C.T) @ (self._half_dt * v)  # dt/2 Mdot v
        return p

    def _reference(self, q: np.ndarray, v: np.ndarray, J: np.ndarray, tau_des: np.ndarray) -> np.ndarray:
        s = self._momentum(q, v)
        s += self._z_force
        T = self._motion_torque(q, v, J)
        if T is not None:
            s += self._z_motion
            self._z_motion += self.dt * T
        s *= self.gain
        s += tau_des
        if T is not None:
            s += T
        return s

    @property
    def gains(self) -> dict[str, Any]:
        """``K_I``, ``momentum`` (and ``gamma`` with the auxiliary input)."""
        out: dict[str, Any] = {"K_I": self.K_I, "momentum": self.momentum}
        if self.inertia != "full" or not self.coriolis:
            out.update(inertia=self.inertia, coriolis=self.coriolis)
        if self.gamma is not None:
            out["gamma"] = self.gamma
        if self.motion is not None:
            out["motion"] = self.motion.describe()
        return out


class DEFICAuxiliary(DEFIC):
    """DEFIC with the auxiliary input (7), ``f_u = -S / gamma^2``: DEFIC of gain ``K = K_I + 1/gamma^2``.

    Args:
        gamma: The L2-gain parameter of (7), > 0.
    """

    name = "defic_aux"

    def __init__(
        self,
        robot: Robot,
        target: ForceTarget | Task,
        *,
        dt: float,
        K_I: float,
        gamma: float,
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
        self.gamma = positive("gamma", gamma)
        try:
            gain = self.K_I + 1.0 / (self.gamma * self.gamma)
        except ZeroDivisionError:
            gain = math.inf
        if not math.isfinite(gain) or gain * self.dt >= 2.0:
            raise ConfigError(
                f"gamma={self.gamma!r} gives DEFIC's gain K_I + 1/gamma^2 = {gain:.4g} 1/s, which the sampled observer "
                f"S' = -K S cannot follow at dt={self.dt:g} s (K dt must be < 2): gamma must be > "
                f"{1.0 / math.sqrt(max(2.0 / self.dt - self.K_I, 1e-300)):.4g}"
            )
        self.gain = gain
