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
- **tangent plane and orientation** (the motion subspace): ``F_m = Lambda P_m a* + K_i P int(c_d - p) dt``,
  with the commanded acceleration ``a* = [w_t^2 P (c_d - p) + 2 zeta_t w_t P (v_d - v);
  w_r^2 log(R_d R^T) + 2 zeta_r w_r (w_d - w)]`` (no normal row: ``P_m`` zeroes it), ``Lambda = (J M^-1 J^T)^-1``
  the nominal model's inertia at the contact frame, computed at every tick: the motion subspace then moves
  as ``xdd = a*`` and the normal sees none of it (operational-space decoupling), every direction at its own
  natural frequency whatever the arm's inertia. The integral takes out the friction's steady pull while the
  path moves and acts as a force in the tangent plane (``K_i = P Lambda_v P w_t^2 / T_i`` at the start); while
  the reference holds (before the path, after it) it also leaks with the time constant ``T_i``: at rest there
  is no friction to make up for, and the pull it built while sliding must not push the stopped tool on;
- **null space**: ``tau_0 = K_N (q_p - q) - D_N qd``, projected by the dynamically consistent
  ``N = I - M^-1 J_c^T (J_c M^-1 J_c^T)^-1 J_c``, for which ``J_c M^-1 N^T = 0``: it moves none of the rows
  ``J_c`` that the task controls, so it never disturbs the force. ``J_c`` is the whole Jacobian; with the
  orientation ``"free"``, or on an arm whose Jacobian has rank below 6 (it cannot hold every orientation
  while it presses), it is the translational rows, and the posture holds what remains in joint space.

At rest every motion term vanishes (a point contact exerts no moment and regularised friction none at rest,
so nothing holds the tool off its references; ``range(N^T)`` meets ``range(J^T)`` only at 0), so the normal
force settles at ``f_des`` exactly, the tool at the path and at ``R_d``, and every joint comes to rest.

Gains are natural frequencies and damping ratios (:class:`MotionGains`): with the decoupling they are the
closed loop's own, on every arm, and one setting serves a 1 kg and a 30 kg arm.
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
        max_acceleration: Bound [m/s^2] on the commanded tangent acceleration's norm (0: none): after a hard
            impact the springs ask for no more than this, so a torque-limited arm is not driven into its limits.
        max_angular_acceleration: Bound [rad/s^2] on the commanded angular acceleration's norm (0: none).
    """

    translation_frequency: float = 120.0
    translation_damping: float = 1.0
    translation_integral: float = 0.1
    rotation_frequency: float = 80.0
    rotation_damping: float = 1.0
    posture_frequency: float = 10.0
    posture_damping: float = 1.0
    max_acceleration: float = 20.0
    max_angular_acceleration: float = 200.0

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


class MotionImpedance:
    """The motion subspace's target dynamics for one law: built on the nominal robot, reset at each run.

    See the module docstring for the law. :meth:`reset` lays out the task and sizes the gains at the start;
    per tick, :meth:`wrench` gives ``F`` (6,) and :meth:`null_torque` ``N^T tau_0`` (nv,).

    Attributes:
        reference: The task laid out for this run (after :meth:`reset`).
        K_i: Integral gain (3, 3) [N/(m s)] on the tangent error (``None``: none).
        b_n: Damping along the normal [N s/m] (0: none).
        hold_orientation: Whether the orientation is held in task space (else by the posture, in joint space).
        rows: The contact frame's rows the motion controls: 6, or 3 (translations) without the orientation.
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
        """Lay the task out from ``q`` and set the gains (the integral's with the tangent inertia there)."""
        task, g, robot = self.task, self.gains, self.robot
        self.reference = ref = task.reference(robot, q, self.dt)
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
        J = robot.frame_jacobian(q)
        full = task.motion  # False: only the approach's damper along the normal (no motion task)
        self.hold_orientation = full and task.orientation != "free" and int(np.linalg.matrix_rank(J, tol=1e-6)) == 6
        self.rows = 6 if self.hold_orientation else 3  # the contact frame's rows the motion task controls
        rank = int(np.linalg.matrix_rank(J[: self.rows], tol=1e-6))
        w_t, w_r = (g.translation_frequency, g.rotation_frequency) if full else (0.0, 0.0)
        self._kp = np.array([w_t * w_t] * 3 + [w_r * w_r] * 3)[: self.rows]
        self._kd = np.array([2.0 * g.translation_damping * w_t] * 3 + [2.0 * g.rotation_damping * w_r] * 3)[: self.rows]
        self.full = full
        n = ref.frame.normal
        self.K_i = None
        if full and g.translation_integral > 0:
            Jc = J[: self.rows]
            Lam = np.linalg.pinv(Jc @ np.linalg.solve(robot.mass_matrix(q), Jc.T), rcond=1e-8, hermitian=True)
            P = np.eye(3) - np.outer(n, n)
            self.K_i = P @ Lam[:3, :3] @ P * (w_t * w_t / g.translation_integral)
        self.mass_normal = m_n = robot.apparent_mass(q, n)
        self.b_n = 0.0
        speed = task.approach_speed
        if speed is not None:
            if speed == "auto":
                speed = auto_approach_speed(robot, q, n, task.nominal_force(), self.dt)
            self.approach_speed = float(speed)
            self.b_n = task.nominal_force() / self.approach_speed
            if self.b_n * self.dt > MAX_DAMPING_STEP * m_n:
                raise ConfigError(
                    f"approach_speed={self.approach_speed:g} m/s asks for a normal damping of {self.b_n:.4g} N s/m, "
                    f"too much for the apparent mass {m_n:.3g} kg at a {self.dt:g} s control period (b dt / m must "
                    f"be <= {MAX_DAMPING_STEP:g}): approach_speed must be >= "
                    f"{task.nominal_force() * self.dt / m_n:.3g} m/s"
                )
        self._use_posture = full and task.posture and robot.nv > rank
        if self._use_posture:
            inertia = np.diag(robot.mass_matrix(q))
            self.K_N = inertia * g.posture_frequency**2
            self.D_N = 2.0 * g.posture_damping * inertia * g.posture_frequency
        self._limit = max(task.nominal_force(), 1.0)  # |K_i z| never exceeds the normal force: friction cannot
        self._leak = math.exp(-self.dt / g.translation_integral) if g.translation_integral > 0 else 1.0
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

    def wrench(
        self, k: int, p: np.ndarray, R: np.ndarray, twist: np.ndarray, n: np.ndarray, Lam: np.ndarray
    ) -> np.ndarray:
        """``F`` [N, N m] at tick ``k`` for the tool at ``(p, R)``, twist (6,), surface normal ``n``.

        ``F`` has :attr:`rows` entries: a wrench (6,) when the orientation is held, a force (3,) otherwise.
        ``Lam`` (rows, rows) is the nominal model's inertia at the contact frame along those rows at this tick,
        ``(J_c M^-1 J_c^T)^-1``.
        """
        ref = self.reference
        assert ref is not None
        i = self.row(k)
        v = twist[:3]
        error = np.empty(self.rows)
        rate = np.empty(self.rows)
        e = ref.position[i] - p
        error[:3] = e - (e @ n) * n
        ev = ref.velocity[i] - v
        rate[:3] = ev - (ev @ n) * n
        if self.hold_orientation:
            if k < len(ref.alignment):  # the run's first ticks: turning from the start's orientation to the task's
                error[3:] = pin.log3(ref.alignment[k] @ R.T)
                rate[3:] = ref.alignment_angular_velocity[k] - twist[3:]
            else:
                error[3:] = pin.log3(ref.rotation[i] @ R.T)
                rate[3:] = ref.angular_velocity[i] - twist[3:]
        if not self.full:  # no motion task: only the approach's damper along the normal
            out = np.zeros(self.rows)
            out[:3] = -self.b_n * (v @ n) * n
            return out
        accel = self._kp * error
        accel += self._kd * rate  # a*: no normal row (error and rate have none)
        _saturate(accel, 0, self.gains.max_acceleration)
        if self.rows == 6:
            _saturate(accel, 3, self.gains.max_angular_acceleration)
        out = Lam @ accel
        force = out[:3]
        if self.K_i is not None:
            z = self.z_path
            z += self.dt * error[:3]
            if i == 0 or i == ref.rows - 1:  # the reference holds: no friction to make up for, let the integral leak
                z *= self._leak
            pull = self.K_i @ z
            size = math.sqrt(pull @ pull)
            if size > self._limit:  # anti-windup: the integral's pull is bounded by the normal force
                z *= self._limit / size
                pull *= self._limit / size
            pull -= (pull @ n) * n
            force += pull
        if self.b_n:
            force -= self.b_n * (v @ n) * n
        return out

    def null_torque(self, q: np.ndarray, v: np.ndarray, X: np.ndarray, Lam: np.ndarray, J: np.ndarray) -> np.ndarray:
        """``N^T tau_0`` (nv,) [N m] for the posture.

        From the controlled rows ``J`` (rows, nv), ``X = M^-1 J^T`` and ``Lam = (J X)^-1``.
        """
        ref = self.reference
        assert ref is not None
        tau0 = self.K_N * pin.difference(self.robot.model, q, ref.q_posture) - self.D_N * v
        return tau0 - J.T @ (Lam @ (X.T @ tau0))

    def describe(self) -> dict[str, Any]:
        """The gains as set for this run (plain data)."""
        out: dict[str, Any] = self.gains.describe()
        if self.reference is not None:
            out |= {"b_n": self.b_n, "mass_normal": self.mass_normal, "hold_orientation": self.hold_orientation}
        return out


def _saturate(a: np.ndarray, start: int, bound: float) -> None:
    """Scale ``a[start:start + 3]`` down in place to a norm of at most ``bound`` (its direction kept)."""
    if bound <= 0.0:
        return
    part = a[start : start + 3]
    size = math.sqrt(float(part @ part))
    if size > bound:
        part *= bound / size


def auto_approach_speed(robot: Robot, q: np.ndarray, normal: np.ndarray, force: float, dt: float) -> float:
    """An approach speed [m/s] that the arm can take and the law can damp: ``"auto"``.

    :data:`AUTO_APPROACH_SPEED`, lowered so that no joint needs more than half its URDF velocity limit to move
    the tool at that speed along the normal (``qd = J^+ n v``), and raised to at least ``1.1 f dt / m_n`` (so that
    the damping ``f / v`` stays inside the sampled loop's stability, ``b dt / m_n <= 0.91``, on a light arm).
    """
    J = robot.frame_jacobian(q)[:3]
    qd = np.linalg.pinv(J, rcond=1e-8) @ normal  # joint speeds per m/s along the normal
    vmax = np.array(robot.model.velocityLimit, dtype=float)
    vmax[(vmax <= 0) | (vmax > 1e300)] = np.inf
    with np.errstate(divide="ignore"):
        bound = float(np.min(np.where(np.abs(qd) > 1e-12, 0.5 * vmax / np.abs(qd), np.inf)))
    speed = min(AUTO_APPROACH_SPEED, bound)
    return max(speed, 1.1 * force * dt / robot.apparent_mass(q, normal))


#: The approach speed [m/s] that ``"auto"`` starts from.
AUTO_APPROACH_SPEED = 0.05


__all__ = [
    "AUTO_APPROACH_SPEED",
    "MAX_DAMPING_STEP",
    "MotionGains",
    "MotionImpedance",
    "auto_approach_speed",
    "null_space_projector",
]
