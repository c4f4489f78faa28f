"""The target dynamics of the motion subspace: what DEFIC makes the robot do where the force does not command.

DEFIC (16) makes the robot behave like its nominal model driven by the force error: with the exact momentum
form its closed loop is (17), ``M qdd + C qd = J^T (f_ext - f_des)``. A point contact exerts no moment and
the force target says nothing about the tangent plane, the tool's orientation or a redundant arm's self
motion: (17) has neither stiffness nor damping there, and those motions never stop. This module gives them
target dynamics of their own, which the law enforces **inside** DEFIC: the law's desired generalised force
``tau_des = J^T f_des`` becomes

.. math::  w = J^T (f_{des} - F) - N^T \\tau_0, \\qquad
           \\tau_{ref} = w + K\\Bigl(\\int (w - J^T f_{ext})\\,dt + \\hat M \\dot q - \\int h\\,dt\\Bigr),

so that the closed loop is

.. math::  \\hat M \\ddot q + \\hat C \\dot q = J^T (f_{ext} - f_{des}) + J^T F + N^T \\tau_0 .

A torque added outside the law would instead be rejected by DEFIC as a disturbance. ``F = [F_v; F_w]`` is a
wrench at the contact frame (world-aligned) and ``tau_0`` a joint torque, with ``n`` the outward normal of
the law's surface model under the tool, ``P = I - n n^T`` the tangent projector, ``c_d, v_d, R_d, w_d`` the
task's references (:class:`~defic_arm.targets.task.TaskReference`), ``p, v, R, w`` the tool's pose and twist:

- **normal** (force-controlled): ``n . F_v = -b_n n . v``: damping only, ``b_n = f / v_approach`` when the
  task sets an approach speed (so the free approach ends at ``v_approach``: (12) along ``n``), else none.
  In contact the loop along ``n`` is ``m_n xdd = f_ext,n - f_des,n - b_n xd`` against the surface;
- **tangent plane**: ``P F_v = K_t P (c_d - p) + D_t P (v_d - v) + K_i P int(c_d - p) dt``: a spring-damper
  to the path with an integral that takes out the friction's steady pull;
- **orientation**: ``F_w = K_R log(R_d R^T) + D_R (w_d - w)`` (``"free"``: ``K_R = 0``);
- **null space** (redundant arms): ``tau_0 = K_N (q_p - q) - D_N qd``, projected by the dynamically
  consistent ``N = I - M^-1 J^T (J M^-1 J^T)^-1 J``, for which ``J M^-1 N^T = 0``: it moves no part of the
  contact frame, so it never disturbs the force.

In steady state every term but the force error vanishes (``F`` has no component along ``n``, and
``range(N^T)`` meets ``range(J^T)`` only at 0), so the normal force settles at ``f_des`` exactly; the
tangent spring and the orientation spring bring the tool to the path and to ``R_d``, the dampers bring every
joint to rest.

Gains are set as natural frequencies and damping ratios (:class:`MotionGains`), turned into stiffness and
damping matrices with the nominal model's apparent inertia at the start, ``K = w^2 Lambda``,
``D = 2 zeta w Lambda`` (``Lambda`` the translational block projected on the tangent plane, or the rotational
block: :func:`apparent_inertias`), so that every axis gets the same natural frequency whatever its inertia and
one setting serves a 1 kg and a 30 kg arm. An arm whose contact-frame Jacobian has rank below 6 cannot
hold every orientation while it presses: its orientation is then damped only (``K_R = 0``), so the
force still settles exactly.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from defic_arm.errors import ConfigError
from defic_arm.robot import Robot
from defic_arm.targets.task import Task, TaskReference
from defic_arm.validation import positive

#: Largest ``b dt / m`` accepted for a damper run at the control period (explicit damping is stable below 2).
MAX_DAMPING_STEP = 1.0

#: Largest ``w dt`` accepted for a spring run at the control period (well inside the sampled loop's stability).
MAX_FREQUENCY_STEP = 0.3


@dataclass(frozen=True)
class MotionGains:
    """The motion subspace's target dynamics as natural frequencies [rad/s] and damping ratios.

    Attributes:
        translation_frequency: Of the tangent spring, ``K_t = w^2 P Lambda_v P`` (tangent apparent inertia).
        translation_damping: Its damping ratio, ``D_t = 2 zeta w P Lambda_v P``.
        translation_integral: Integral time ``T_i`` [s] of the path error, ``K_i = K_t / T_i``; 0 for none.
        rotation_frequency: Of the orientation spring, ``K_R = w^2 Lambda_w`` (rotational apparent inertia).
        rotation_damping: Its damping ratio.
        posture_frequency: Of the null-space posture spring, per joint ``K_N = M_jj w^2``.
        posture_damping: Its damping ratio.
    """

    translation_frequency: float = 80.0
    translation_damping: float = 1.0
    translation_integral: float = 0.1
    rotation_frequency: float = 40.0
    rotation_damping: float = 1.0
    posture_frequency: float = 10.0
    posture_damping: float = 1.0

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            object.__setattr__(self, name, positive(f"motion {name}", value, allow_zero=True))

    def describe(self) -> dict[str, float]:
        """Plain data."""
        return asdict(self)


def null_space_projector(M: np.ndarray, J: np.ndarray) -> np.ndarray:
    """Dynamically consistent null-space projector ``N = I - M^-1 J^T (J M^-1 J^T)^+ J`` (nv, nv).

    Torques ``N^T tau0`` cause no acceleration of the contact frame: ``J M^-1 N^T = 0``; and ``N N = N``.
    """
    Minv_JT = np.linalg.solve(M, J.T)  # (nv, 6)
    Lam = np.linalg.pinv(J @ Minv_JT, rcond=1e-8, hermitian=True)
    return np.eye(M.shape[0]) - Minv_JT @ Lam @ J


def apparent_inertias(robot: Robot, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Translational and rotational blocks (3, 3) of the contact frame's apparent inertia ``(J M^-1 J^T)^+``.

    The blocks of the whole 6-D inertia: the inertia along the translations with the rotations held, and
    about the rotations with the translations held, as they are once the tool presses and every direction
    has its spring.
    """
    J = robot.frame_jacobian(q)
    Lam = np.linalg.pinv(J @ np.linalg.solve(robot.mass_matrix(q), J.T), rcond=1e-8, hermitian=True)
    return Lam[:3, :3], Lam[3:, 3:]


class MotionImpedance:
    """The motion subspace's target dynamics for one law: built on the nominal robot, reset at each run.

    See the module docstring for the law. :meth:`reset` lays out the task and sizes the gains at the start;
    per tick, :meth:`wrench` gives ``F`` (6,) and :meth:`null_torque` ``N^T tau_0`` (nv,).

    Attributes:
        reference: The task laid out for this run (after :meth:`reset`).
        K_t, D_t, K_i: Tangent stiffness (3, 3) [N/m], damping [N s/m], integral gain [N/(m s)] (``None``: none).
        K_R, D_R: Orientation stiffness (3, 3) [N m/rad] (``None``: damped only) and damping [N m s/rad].
        b_n: Damping along the normal [N s/m] (0: none).
        path_start: Control tick at which the path starts (``None`` until the touch).
    """

    def __init__(self, robot: Robot, task: Task, gains: MotionGains, dt: float) -> None:
        self.robot = robot
        self.task = task
        self.gains = gains
        self.dt = dt
        self.z_path = np.zeros(3)  # int P (c_d - p) dt [m s]
        self.reference: TaskReference | None = None
        self.path_start: int | None = None
        self.touch: int | None = None
        self._threshold = task.touch_threshold
        self._redundant = robot.nv > 6
        self._use_posture = task.posture and self._redundant

    def reset(self, q: np.ndarray) -> None:
        """Lay the task out from ``q`` and size the gains with the apparent inertias there."""
        task, g, robot = self.task, self.gains, self.robot
        self.reference = ref = task.reference(robot, q, self.dt)
        lin, ang = apparent_inertias(robot, q)
        n = ref.frame.normal
        P = np.eye(3) - np.outer(n, n)
        tangent = P @ lin @ P
        m_n = float(n @ lin @ n)
        self.mass_tangent, self.mass_normal = float(np.trace(tangent)) / 2.0, m_n
        self.inertia_rotation = float(np.trace(ang)) / 3.0
        w, zeta = g.translation_frequency, g.translation_damping
        self.K_t, self.D_t = w * w * tangent, 2.0 * zeta * w * tangent
        self.K_i = self.K_t / g.translation_integral if g.translation_integral > 0 else None
        rank = int(np.linalg.matrix_rank(robot.frame_jacobian(q), tol=1e-6))
        hold_orientation = task.orientation != "free" and rank == 6
        w, zeta = g.rotation_frequency, g.rotation_damping
        self.K_R = w * w * ang if hold_orientation else None
        self.D_R = 2.0 * zeta * w * ang
        for name, w, zeta in (
            ("translation", g.translation_frequency, g.translation_damping),
            ("rotation", g.rotation_frequency, g.rotation_damping),
            ("posture", g.posture_frequency, g.posture_damping),
        ):
            if 2.0 * zeta * w * self.dt > MAX_DAMPING_STEP or w * self.dt > MAX_FREQUENCY_STEP:
                raise ConfigError(
                    f"motion.{name}_frequency={w:g} rad/s (damping ratio {zeta:g}) is too high for a {self.dt:g} s "
                    f"control period: w dt must be <= {MAX_FREQUENCY_STEP:g} and 2 zeta w dt <= {MAX_DAMPING_STEP:g}"
                )
        self.b_n = 0.0
        if task.approach_speed is not None:
            self.b_n = task.nominal_force() / task.approach_speed
            if self.b_n * self.dt > MAX_DAMPING_STEP * m_n:
                raise ConfigError(
                    f"approach_speed={task.approach_speed:g} m/s asks for a normal damping of {self.b_n:.4g} N s/m, "
                    f"too much for the apparent mass {m_n:.3g} kg at a {self.dt:g} s control period (b dt / m must be "
                    f"<= {MAX_DAMPING_STEP:g}): approach_speed must be >= {task.nominal_force() * self.dt / m_n:.3g} m/s"
                )
        if self._use_posture:
            inertia = np.diag(robot.mass_matrix(q))
            self.K_N = inertia * g.posture_frequency**2
            self.D_N = 2.0 * g.posture_damping * inertia * g.posture_frequency
        self._limit = max(task.nominal_force(), 1.0)  # |K_i z| never exceeds the normal force: friction cannot
        self.z_path[:] = 0.0
        self.touch = None
        self.path_start = None

    def row(self, k: int) -> int:
        """The reference row for control tick ``k``: 0 before the path starts, then the path's rows, held at the end."""
        if self.path_start is None or k < self.path_start:
            return 0
        assert self.reference is not None
        return min(1 + k - self.path_start, self.reference.rows - 1)

    def update_clock(self, k: int, f_normal_measured: float, f_normal_desired: float) -> None:
        """Start the path's clock at the first tick whose measured normal force reaches the threshold."""
        if self.touch is None and f_normal_measured >= self._threshold * f_normal_desired > 0.0:
            assert self.reference is not None
            self.touch = k
            self.path_start = k + self.reference.dwell_ticks

    def wrench(self, k: int, p: np.ndarray, R: np.ndarray, twist: np.ndarray, n: np.ndarray) -> np.ndarray:
        """``F`` (6,) [N, N m] at tick ``k`` for the tool at ``(p, R)`` with twist (6,) and surface normal ``n``."""
        ref = self.reference
        assert ref is not None
        i = self.row(k)
        v = twist[:3]
        e = ref.position[i] - p
        e -= (e @ n) * n
        ev = ref.velocity[i] - v
        ev -= (ev @ n) * n
        force = self.K_t @ e + self.D_t @ ev
        if self.K_i is not None:
            z = self.z_path
            z += self.dt * e
            pull = self.K_i @ z
            size = math.sqrt(pull @ pull)
            if size > self._limit:  # anti-windup: the integral's pull is bounded by the normal force
                z *= self._limit / size
                pull *= self._limit / size
            force += pull
        force -= (force @ n) * n  # the spring acts in today's tangent plane, whatever the anchor's was
        if self.b_n:
            force -= self.b_n * (v @ n) * n
        out = np.empty(6)
        out[:3] = force
        out[3:] = self.D_R @ (ref.angular_velocity[i] - twist[3:])
        if self.K_R is not None:
            out[3:] += self.K_R @ pin.log3(ref.rotation[i] @ R.T)
        return out

    def null_torque(self, q: np.ndarray, v: np.ndarray, M: np.ndarray, J: np.ndarray) -> np.ndarray | None:
        """``N^T tau_0`` (nv,) [N m] for the posture, or ``None`` when there is no null space to hold."""
        if not self._use_posture:
            return None
        ref = self.reference
        assert ref is not None
        tau0 = self.K_N * pin.difference(self.robot.model, q, ref.q_posture) - self.D_N * v
        X = np.linalg.solve(M, J.T)  # M^-1 J^T (nv, 6)
        try:
            y = np.linalg.solve(J @ X, X.T @ tau0)
        except np.linalg.LinAlgError:
            y = np.linalg.lstsq(J @ X, X.T @ tau0, rcond=1e-8)[0]
        return tau0 - J.T @ y

    def describe(self) -> dict[str, Any]:
        """The gains as set for this run (plain data)."""
        out: dict[str, Any] = self.gains.describe()
        if self.reference is not None:
            out |= {
                "b_n": self.b_n,
                "mass_tangent": self.mass_tangent,
                "mass_normal": self.mass_normal,
                "inertia_rotation": self.inertia_rotation,
            }
        return out


__all__ = ["MAX_DAMPING_STEP", "MotionGains", "MotionImpedance", "apparent_inertias", "null_space_projector"]
