"""What a run shows: summary metrics for gain tuning, and the residual of the paper's closed loop (17)."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from defic_arm.robot import Robot
from defic_arm.trajectory import Trajectory

#: Band around the desired normal force within which a run counts as settled (2 %).
SETTLING_BAND = 0.02


@dataclass(frozen=True)
class Summary:
    """The numbers a user tuning gains looks at first. Forces are normal components ``f_ext . n`` [N].

    Attributes:
        controller: Registry name of the law.
        robot: Robot name.
        duration: Simulated time [s].
        f_des_normal: Desired normal force [N].
        final_force: Mean normal force over the last 10 % of the run [N].
        final_force_error: ``final_force - f_des_normal`` [N].
        final_force_error_rel: The same relative to ``|f_des_normal|``.
        impact_time: First instant of contact [s], ``None`` if the surface was never touched.
        impact_speed: Approach speed along the normal just before it [m/s].
        settling_time: Time after which the normal force stays within 2 % of the desired one [s], or ``None``.
        contact_losses: How often contact was lost after the first impact.
        peak_contact_force: Largest normal force [N].
        max_penetration: Deepest penetration of the tip into the surface [m].
        peak_torque: Largest commanded joint torque magnitude [N m].
        peak_torque_ratio: Largest ``|tau_i| / limit_i`` over joints with a finite limit (``None`` if none).
        tangential_drift: Distance slid along the surface from first contact to the end [m].
        final_speed: Speed of the contact frame at the end [m/s].
    """

    controller: str
    robot: str
    duration: float
    f_des_normal: float
    final_force: float
    final_force_error: float
    final_force_error_rel: float
    impact_time: float | None
    impact_speed: float | None
    settling_time: float | None
    contact_losses: int
    peak_contact_force: float
    max_penetration: float
    peak_torque: float
    peak_torque_ratio: float | None
    tangential_drift: float
    final_speed: float

    def to_dict(self) -> dict[str, Any]:
        """Plain data for ``summary.json``."""
        return asdict(self)


def summarize(traj: Trajectory) -> Summary:
    """Compute the :class:`Summary` of a run."""
    n = len(traj)
    fn = traj.f_normal
    fd = traj.f_des_normal
    tail = slice(max(0, n - max(n // 10, 1)), n)
    final = float(fn[tail].mean()) if n else float("nan")
    touching = fn > 0.0
    first = int(np.argmax(touching)) if touching.any() else None
    impact_time = impact_speed = None
    losses = 0
    drift = 0.0
    penetration = 0.0
    if first is not None and traj.has_surface:
        normal = traj.surface_normal
        impact_time = float(traj.t[first])
        impact_speed = float(-traj.ee_vel[max(first - 1, 0)] @ normal)
        losses = int(np.sum(touching[first:-1] & ~touching[first + 1 :]))
        slide = traj.ee_pos[-1] - traj.ee_pos[first]
        drift = float(np.linalg.norm(slide - (slide @ normal) * normal))
        radius = float(traj.meta.get("contact", {}).get("radius", 0.0))
        depth = radius - (traj.ee_pos - traj.surface_point) @ normal
        penetration = float(max(depth.max(), 0.0))
    settling = None
    if fd > 0.0:
        outside = np.abs(fn - fd) > SETTLING_BAND * fd
        if not outside[-1]:
            last_out = np.nonzero(outside)[0]
            settling = float(traj.t[last_out[-1] + 1]) if last_out.size else 0.0
    limits = np.asarray(traj.meta.get("effort_limit", []), dtype=float)
    peak = np.abs(traj.tau).max(axis=0) if n else np.zeros(traj.tau.shape[1])
    ratio = None
    if limits.size == peak.size and np.isfinite(limits).any():
        finite = np.isfinite(limits) & (limits > 0)
        ratio = float((peak[finite] / limits[finite]).max())
    return Summary(
        controller=str(traj.meta.get("controller", "")),
        robot=str(traj.meta.get("robot", "")),
        duration=float(traj.t[-1]) if n else 0.0,
        f_des_normal=fd,
        final_force=final,
        final_force_error=final - fd,
        final_force_error_rel=(final - fd) / abs(fd) if fd else float("nan"),
        impact_time=impact_time,
        impact_speed=impact_speed,
        settling_time=settling,
        contact_losses=losses,
        peak_contact_force=float(fn.max()) if n else 0.0,
        max_penetration=penetration,
        peak_torque=float(peak.max()) if n else 0.0,
        peak_torque_ratio=ratio,
        tangential_drift=drift,
        final_speed=float(np.linalg.norm(traj.ee_vel[-1])) if n else 0.0,
    )


def closed_loop_residual(robot: Robot, traj: Trajectory) -> np.ndarray:
    """Residual (N-1, nv) [N m] of the paper's closed loop (17) along a run, on ``robot``'s dynamics.

    .. math::  r_k = M(q_k)\\,\\frac{\\dot q_{k+1} - \\dot q_k}{\\Delta t} + C(q_k, \\dot q_k)\\dot q_k
               - J(q_k)^T (f_{ext,k} - f_{des})

    With DEFIC's ``momentum="exact"`` it stays at the level of the discretisation (the control period's
    zero-order hold and this finite difference); with ``momentum="paper"`` it also carries the workless
    torque ``1/2 (C^T - C) qd`` (:func:`workless_torque`). Meaningful for a ``force`` or ``wrench`` target.
    """
    model, data = robot.model, robot.data
    dt = traj.dt
    out = np.zeros((len(traj) - 1, robot.nv))
    for k in range(len(traj) - 1):
        q, v = traj.q[k], traj.v[k]
        M = robot.mass_matrix(q)
        C = pin.computeCoriolisMatrix(model, data, q, v)
        J = robot.frame_jacobian(q)
        out[k] = M @ ((traj.v[k + 1] - v) / dt) + C @ v - J.T @ (traj.f_ext[k] - traj.f_des)
    return out


def free_acceleration(traj: Trajectory, t0: float, t1: float, joint: int = 0) -> np.ndarray:
    """Accelerations ``(v[k+1] - v[k]) / dt`` of one joint over the samples with ``t0 <= t < t1`` [m/s^2 or rad/s^2]."""
    k = np.nonzero((traj.t >= t0) & (traj.t < t1))[0]
    k = k[k + 1 < len(traj)]
    return (traj.v[k + 1, joint] - traj.v[k, joint]) / traj.dt


def workless_torques(robot: Robot, traj: Trajectory) -> np.ndarray:
    """:func:`workless_torque` at every sample of a run but the last (N-1, nv).

    The rows align with those of :func:`closed_loop_residual`.
    """
    return np.array([workless_torque(robot, traj.q[k], traj.v[k]) for k in range(len(traj) - 1)])


def null_space_drift(robot: Robot, traj: Trajectory, after: float = 0.0) -> float:
    """Self-motion of a redundant arm from ``after`` [s] to the end: ``int |N(q) qd| dt`` [rad].

    ``N`` is the dynamically consistent null-space projector of the contact frame's Jacobian
    (:func:`defic_arm.controllers.defic_ad.null_space_projector`): the joint motion that moves no part of the
    contact frame. Zero for an arm that is not redundant.
    """
    from defic_arm.controllers.defic_ad import null_space_projector

    total = 0.0
    for k in np.nonzero(traj.t >= after)[0][:-1]:
        N = null_space_projector(robot.mass_matrix(traj.q[k]), robot.frame_jacobian(traj.q[k]))
        total += float(np.linalg.norm(N @ traj.v[k])) * traj.dt
    return total


@dataclass(frozen=True)
class ResidualPhases:
    """RMS of the residual of (17) (norm over joints) [N m] in the phases of a pressing run, and the force error.

    Attributes:
        approach: Over the free motion before the first contact (the last 5 control steps left out).
        contact: Over the contact phase, from 0.1 s after the first contact to the end.
        force_error_contact: RMS of ``f_ext . n - f_des . n`` over that contact phase [N].
    """

    approach: float
    contact: float
    force_error_contact: float

    def to_dict(self) -> dict[str, float]:
        """Plain data."""
        return asdict(self)


def residual_phases(robot: Robot, traj: Trajectory) -> ResidualPhases:
    """The residual of (17) and the force error, approach and contact apart (NaN for a phase with no sample)."""
    r = np.linalg.norm(closed_loop_residual(robot, traj), axis=1)
    t = traj.t[:-1]
    touching = traj.f_normal > 0
    t_hit = float(traj.t[np.argmax(touching)]) if touching.any() else float("inf")
    approach = t < t_hit - 5 * traj.dt
    contact = t >= t_hit + 0.1

    def rms(x: np.ndarray) -> float:
        return float(np.sqrt(np.mean(x**2))) if x.size else float("nan")

    err = (traj.f_normal - traj.f_des_normal)[:-1]
    return ResidualPhases(approach=rms(r[approach]), contact=rms(r[contact]), force_error_contact=rms(err[contact]))


def workless_torque(robot: Robot, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``1/2 (C^T - C) qd`` (nv,) [N m]: how far the paper's ``1/2 Mdot qd`` is from the exact ``C^T qd``.

    It does no work (``qd^T (C^T - C) qd = 0``) but changes the motion.
    """
    C = robot.coriolis_matrix(q, v)
    return 0.5 * (C.T - C) @ v
