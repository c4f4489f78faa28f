"""What a run shows: summary metrics for gain tuning, and the residual of the paper's closed loop (17)."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from defic_arm.errors import ConfigError, DeficArmError
from defic_arm.robot import Robot
from defic_arm.trajectory import Trajectory

#: Band around the desired normal force within which a run counts as settled (2 %).
SETTLING_BAND = 0.02

#: The working phase starts this long after the first contact [s]: the impact and its transient are over.
WORK_DELAY = 1.0

#: A joint is at rest below this speed [rad/s or m/s].
REST_SPEED = 1e-3

#: Units of the summary's values (the keys of :meth:`Summary.to_dict`; ``""``: a count, a name or a ratio).
UNITS: dict[str, str] = {
    "controller": "",
    "robot": "",
    "duration": "s",
    "f_des_normal": "N",
    "final_force": "N",
    "final_force_error": "N",
    "final_force_error_rel": "",
    "impact_time": "s",
    "impact_speed": "m/s",
    "settling_time": "s",
    "contact_losses": "",
    "peak_contact_force": "N",
    "max_penetration": "m",
    "peak_torque": "N m",
    "peak_torque_ratio": "",
    "tangential_drift": "m",
    "final_speed": "m/s",
    "work_start": "s",
    "force_rms_error": "N",
    "force_peak_error": "N",
    "force_rms_error_rel": "",
    "path_rms_error": "m",
    "path_peak_error": "m",
    "orientation_rms_error": "deg",
    "orientation_max_error": "deg",
    "work_contact_losses": "",
    "path_end_time": "s",
    "rest_time": "s",
    "rest_after_path": "s",
    "max_joint_speed": "rad/s",
    "max_joint_speed_after_settling": "rad/s",
    "final_max_joint_speed": "rad/s",
    "kinetic_energy_after_settling": "J",
    "max_velocity_ratio": "",
    "time_over_velocity_limit": "s",
    "time_at_position_limit": "s",
    "joints_at_limit": "",
}


@dataclass(frozen=True)
class Summary:
    """The numbers a user tuning gains looks at first (units in :data:`UNITS`).

    Forces are normal components ``f_ext . n`` along the local normal [N]; ``None`` marks a value that the
    run cannot give (no contact, no path, no settling).

    Attributes:
        controller: Registry name of the law.
        robot: Robot name.
        duration: Simulated time [s].
        f_des_normal: Mean desired normal force [N].
        final_force: Mean normal force over the last 10 % of the run [N].
        final_force_error: ``final_force`` minus the desired force there [N].
        final_force_error_rel: The same relative to the desired force.
        impact_time: First instant of contact [s].
        impact_speed: Approach speed along the normal just before it [m/s].
        settling_time: Time after which the normal force stays within 2 % of the desired one [s].
        contact_losses: How often contact was lost after the first impact.
        peak_contact_force: Largest normal force [N].
        max_penetration: Deepest penetration of the tip into the surface [m].
        peak_torque: Largest commanded joint torque magnitude [N m].
        peak_torque_ratio: Largest ``|tau_i| / limit_i`` over joints with a finite effort limit.
        tangential_drift: Distance slid along the surface from first contact to the end [m].
        final_speed: Speed of the contact frame at the end [m/s].
        work_start: Start of the working phase, :data:`WORK_DELAY` after the first contact [s].
        force_rms_error: RMS of the normal-force error over the working phase [N].
        force_peak_error: Its largest magnitude [N].
        force_rms_error_rel: ``force_rms_error`` over the mean desired force there.
        path_rms_error: RMS over the working phase of the tangential distance from the tip's centre to the
            path's reference point [m].
        path_peak_error: Its largest value [m].
        orientation_rms_error: RMS angle over the working phase between the tool's axis and the inward normal
            (orientation ``"normal"``) or the axis at the start (otherwise) [deg].
        orientation_max_error: Its largest value [deg].
        work_contact_losses: Contact losses during the working phase.
        path_end_time: When the path ended [s].
        rest_time: Time after which every joint stays below :data:`REST_SPEED` [s].
        rest_after_path: ``rest_time - path_end_time`` [s].
        max_joint_speed: Largest ``|qd_i|`` over the run.
        max_joint_speed_after_settling: Largest ``|qd_i|`` after ``settling_time``.
        final_max_joint_speed: Largest ``|qd_i|`` at the last sample.
        kinetic_energy_after_settling: Largest kinetic energy after ``settling_time`` [J] (needs the robot).
        max_velocity_ratio: Largest ``|qd_i| / vmax_i`` over joints with a URDF velocity limit.
        time_over_velocity_limit: Time with some joint above its velocity limit [s].
        time_at_position_limit: Time with some joint beyond its position limit (pressed into its stop) [s].
        joints_at_limit: Names of the joints that went beyond a position limit.
    """

    controller: str
    robot: str
    duration: float
    f_des_normal: float
    final_force: float
    final_force_error: float
    final_force_error_rel: float | None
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
    work_start: float | None = None
    force_rms_error: float | None = None
    force_peak_error: float | None = None
    force_rms_error_rel: float | None = None
    path_rms_error: float | None = None
    path_peak_error: float | None = None
    orientation_rms_error: float | None = None
    orientation_max_error: float | None = None
    work_contact_losses: int | None = None
    path_end_time: float | None = None
    rest_time: float | None = None
    rest_after_path: float | None = None
    max_joint_speed: float = 0.0
    max_joint_speed_after_settling: float | None = None
    final_max_joint_speed: float = 0.0
    kinetic_energy_after_settling: float | None = None
    max_velocity_ratio: float | None = None
    time_over_velocity_limit: float = 0.0
    time_at_position_limit: float = 0.0
    joints_at_limit: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """Plain data for ``summary.json``."""
        out = asdict(self)
        out["joints_at_limit"] = list(self.joints_at_limit)
        return out


def _rms(x: np.ndarray) -> float | None:
    return float(np.sqrt(np.mean(x**2))) if x.size else None


def summarize(traj: Trajectory, robot: Robot | None = None) -> Summary:
    """Compute the :class:`Summary` of a run (``robot``: the plant, for the kinetic energy)."""
    n = len(traj)
    if n == 0:
        raise ConfigError("the trajectory is empty: there is nothing to summarise")
    fn, fd = traj.f_normal, traj.f_des_normal
    dt = traj.dt if n > 1 else 0.0
    tail = slice(max(0, n - max(n // 10, 1)), n)
    final = float(fn[tail].mean())
    final_des = float(fd[tail].mean())
    touching = fn > 0.0
    first = int(np.argmax(touching)) if touching.any() else None
    impact_time = impact_speed = None
    losses = 0
    drift = penetration = 0.0
    radius = float(traj.meta.get("contact", {}).get("radius", 0.0))
    if first is not None and traj.has_surface:
        impact_time = float(traj.t[first])
        impact_speed = float(-traj.ee_vel[max(first - 1, 0)] @ traj.normal[first])
        losses = int(np.sum(touching[first:-1] & ~touching[first + 1 :]))
        slide = traj.ee_pos[-1] - traj.ee_pos[first]
        normal = traj.normal[-1]
        drift = float(np.linalg.norm(slide - (slide @ normal) * normal))
        depth = np.where(touching, radius - _distance(traj), 0.0)
        penetration = float(max(depth.max(), 0.0))
    settling = None
    if final_des > 0.0:
        outside = np.abs(fn - fd) > SETTLING_BAND * np.maximum(fd, 1e-12)
        if not outside[-1]:
            last_out = np.nonzero(outside)[0]
            settling = float(traj.t[last_out[-1] + 1]) if last_out.size else 0.0
    limits = np.asarray(traj.meta.get("effort_limit", []), dtype=float)
    peak = np.abs(traj.tau).max(axis=0)
    ratio = None
    if limits.size == peak.size and np.isfinite(limits).any():
        finite = np.isfinite(limits) & (limits > 0)
        ratio = float((peak[finite] / limits[finite]).max())
    work = _working_phase(traj, first)
    speed = np.abs(traj.v).max(axis=1)  # (N,) largest joint speed
    rest = _rest_time(traj.t, speed)
    path_end = traj.meta.get("path_end_time")
    after = traj.t >= settling if settling is not None else None
    energy = None
    if robot is not None and after is not None and after.any():
        energy = float(max(robot.kinetic_energy(q, v) for q, v in zip(traj.q[after], traj.v[after], strict=True)))
    vel_ratio, over_time, limit_time, at_limit = _limit_measures(traj)
    return Summary(
        controller=str(traj.meta.get("controller", "")),
        robot=str(traj.meta.get("robot", "")),
        duration=float(traj.t[-1]),
        f_des_normal=float(fd.mean()),
        final_force=final,
        final_force_error=final - final_des,
        final_force_error_rel=(final - final_des) / abs(final_des) if final_des else None,
        impact_time=impact_time,
        impact_speed=impact_speed,
        settling_time=settling,
        contact_losses=losses,
        peak_contact_force=float(fn.max()),
        max_penetration=penetration,
        peak_torque=float(peak.max()),
        peak_torque_ratio=ratio,
        tangential_drift=drift,
        final_speed=float(np.linalg.norm(traj.ee_vel[-1])),
        **work,
        path_end_time=None if path_end is None else float(path_end),
        rest_time=rest,
        rest_after_path=None if rest is None or path_end is None else rest - float(path_end),
        max_joint_speed=float(speed.max()),
        max_joint_speed_after_settling=float(speed[after].max()) if after is not None and after.any() else None,
        final_max_joint_speed=float(speed[-1]),
        kinetic_energy_after_settling=energy,
        max_velocity_ratio=vel_ratio,
        time_over_velocity_limit=over_time * dt,
        time_at_position_limit=limit_time * dt,
        joints_at_limit=at_limit,
    )


def _distance(traj: Trajectory) -> np.ndarray:
    """Signed distance (N,) [m] of the tip's centre to the surface, from the logged contact wrench where pressing.

    Where the tool presses, the normal force is ``k delta - c s'``; without the damper's share it is not
    recoverable from the force alone, so the distance comes from the surface itself when its description is
    in the meta, else from the force and stiffness (an estimate).
    """
    description = traj.meta.get("surface")
    if description is not None:
        from defic_arm.surfaces import surface_from_description

        try:
            surface = surface_from_description(description)
            return np.array([surface.signed_distance(p) for p in traj.ee_pos])
        except DeficArmError:
            pass
    k = float(traj.meta.get("contact", {}).get("stiffness", np.inf))
    radius = float(traj.meta.get("contact", {}).get("radius", 0.0))
    return radius - np.maximum(traj.f_normal, 0.0) / k


def _working_phase(traj: Trajectory, first: int | None) -> dict[str, Any]:
    """Force, path and orientation errors from :data:`WORK_DELAY` after the first contact to the end."""
    if first is None or not traj.has_surface:
        return {}
    start = float(traj.t[first]) + WORK_DELAY
    window = traj.t >= start
    if not window.any():
        return {"work_start": start}
    fn, fd = traj.f_normal[window], traj.f_des_normal[window]
    err = fn - fd
    out: dict[str, Any] = {
        "work_start": start,
        "force_rms_error": _rms(err),
        "force_peak_error": float(np.abs(err).max()),
        "force_rms_error_rel": _rms(err) / float(np.mean(fd)) if np.mean(fd) > 0 else None,  # type: ignore[operator]
    }
    touching = fn > 0.0
    out["work_contact_losses"] = int(np.sum(touching[:-1] & ~touching[1:])) + int(not touching[0])
    ref = traj.ref_pos[window]
    if np.all(np.isfinite(ref)):
        normal = traj.normal[window]
        gap = traj.ee_pos[window] - ref
        tangential = gap - np.einsum("ij,ij->i", gap, normal)[:, None] * normal
        dist = np.linalg.norm(tangential, axis=1)
        out["path_rms_error"], out["path_peak_error"] = _rms(dist), float(dist.max())
    axis = traj.ee_axis[window]
    orientation = traj.meta.get("task", {}).get("orientation")
    goal = -traj.normal[window] if orientation == "normal" else np.tile(traj.ee_axis[0], (int(window.sum()), 1))
    cos = np.clip(np.einsum("ij,ij->i", axis, goal), -1.0, 1.0)
    angle = np.degrees(np.arccos(cos))
    out["orientation_rms_error"], out["orientation_max_error"] = _rms(angle), float(angle.max())
    return out


def _rest_time(t: np.ndarray, speed: np.ndarray) -> float | None:
    """The time after which ``speed`` (N,) stays below :data:`REST_SPEED` (``None`` if it is not at rest at the end)."""
    moving = speed >= REST_SPEED
    if moving[-1]:
        return None
    last = np.nonzero(moving)[0]
    return float(t[last[-1] + 1]) if last.size else float(t[0])


def _limit_measures(traj: Trajectory) -> tuple[float | None, int, int, tuple[str, ...]]:
    """Largest velocity ratio, samples over a velocity limit, samples beyond a position limit, and those joints."""
    vmax = np.asarray(traj.meta.get("velocity_limit", []), dtype=float)
    ratio, over = None, 0
    if vmax.size == traj.v.shape[1] and np.isfinite(vmax).any():
        finite = np.isfinite(vmax) & (vmax > 0)
        r = np.abs(traj.v[:, finite]) / vmax[finite]
        ratio, over = float(r.max()), int(np.sum(r.max(axis=1) > 1.0))
    pos = traj.meta.get("position_limits") or {}
    if not pos.get("q_index"):
        return ratio, over, 0, ()
    x = traj.q[:, np.asarray(pos["q_index"], dtype=int)]
    beyond = (x < np.asarray(pos["lower"]) - POSITION_TOLERANCE) | (x > np.asarray(pos["upper"]) + POSITION_TOLERANCE)
    hits = np.asarray(beyond.any(axis=0)).tolist()
    names = tuple(name for name, hit in zip(pos["names"], hits, strict=True) if hit)
    return ratio, over, int(np.sum(beyond.any(axis=1))), names


#: How far beyond a URDF position limit [rad or m] a joint must go to count as at its limit.
POSITION_TOLERANCE = 1e-4


def closed_loop_residual(robot: Robot, traj: Trajectory, *, compiled: bool | None = None) -> np.ndarray:
    """Residual (N-1, nv) [N m] of the paper's closed loop (17) along a run, on ``robot``'s dynamics.

    .. math::  r_k = M(q_k)\\,\\frac{\\dot q_{k+1} - \\dot q_k}{\\Delta t} + C(q_k, \\dot q_k)\\dot q_k
               - J(q_k)^T (f_{ext,k} - f_{des})

    With DEFIC's ``momentum="exact"`` it stays at the level of the discretisation (the control period's
    zero-order hold and this finite difference); with ``momentum="paper"`` it also carries the workless
    torque ``1/2 (C^T - C) qd`` (:func:`workless_torque`). Meaningful for a ``force`` or ``wrench`` target.

    The loop below is the reference; where the compiled module is built (``compiled=None``, or ``True`` to
    insist) the same loop runs in C++ (``defic_arm.native``, the same Pinocchio calls, to 1e-12), which makes
    a run's summary as fast as its compiled simulation.
    """
    if compiled is not False and len(traj) > 1:
        from defic_arm.native import _loader, handover

        core = _loader.core()
        if core is None and compiled:
            raise ConfigError(f"the compiled residual needs the compiled module: python: {_loader.reason()}")
        if core is not None:
            rows = [np.ascontiguousarray(a, dtype=float) for a in (traj.q, traj.v, traj.f_ext, traj.f_des)]
            dyn = core.Dynamics(handover.model_archive(robot.model))
            return np.asarray(dyn.closed_loop_residual(*rows, robot.frame_id, traj.dt))
    model, data = robot.model, robot.data
    dt = traj.dt
    out = np.zeros((len(traj) - 1, robot.nv))
    for k in range(len(traj) - 1):
        q, v = traj.q[k], traj.v[k]
        M = robot.mass_matrix(q)
        C = pin.computeCoriolisMatrix(model, data, q, v)
        J = robot.frame_jacobian(q)
        out[k] = M @ ((traj.v[k + 1] - v) / dt) + C @ v - J.T @ (traj.f_ext[k] - traj.f_des[k])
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
