"""DEFIC, the D'Alembertian-force-Error based Force Integral Control: (4), (7) and (16) of the paper."""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
import pinocchio as pin

from defic_arm.controllers.base import Controller
from defic_arm.robot import Robot, is_prismatic, symmetric_crba
from defic_arm.target import ForceTarget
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
    """

    name = "defic"

    def __init__(
        self,
        robot: Robot,
        target: ForceTarget,
        *,
        dt: float,
        K_I: float,
        momentum: MomentumForm = "paper",
        inertia: InertiaModel = "full",
        coriolis: bool = True,
    ) -> None:
        super().__init__(robot, target, dt=dt, K_I=K_I)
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

    @property
    def _integral_gain(self) -> float:
        return self.gain

    def _reset_own(self, q: np.ndarray, v: np.ndarray) -> None:
        self._z_h[:] = 0.0

    def _own_states(self) -> dict[str, np.ndarray]:
        return {"z_momentum": self._z_h}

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
        s *= self.gain
        s += tau_des
        return s

    @property
    def gains(self) -> dict[str, Any]:
        """``K_I``, ``momentum`` (and ``gamma`` with the auxiliary input)."""
        out: dict[str, Any] = {"K_I": self.K_I, "momentum": self.momentum}
        if self.inertia != "full" or not self.coriolis:
            out.update(inertia=self.inertia, coriolis=self.coriolis)
        if self.gamma is not None:
            out["gamma"] = self.gamma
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
        target: ForceTarget,
        *,
        dt: float,
        K_I: float,
        gamma: float,
        momentum: MomentumForm = "paper",
        inertia: InertiaModel = "full",
        coriolis: bool = True,
    ) -> None:
        super().__init__(robot, target, dt=dt, K_I=K_I, momentum=momentum, inertia=inertia, coriolis=coriolis)
        self.gamma = positive("gamma", gamma)
        self.gain = self.K_I + 1.0 / self.gamma**2
