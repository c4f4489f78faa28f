"""Closed-loop simulation: forward dynamics (ABA) of the plant, compliant contact, control at a fixed rate.

Two rates: the controller runs every ``control_dt`` (its torque held constant in between, zero-order hold),
the plant advances every ``physics_dt`` (an integer fraction of it) by semi-implicit Euler on the
configuration manifold,

.. math::  \\dot q_{k+1} = \\dot q_k + h\\,\\mathrm{ABA}(q_k, \\dot q_k, \\tau + J^T (f_{ext} + f_w) + \\tau_w),
           \\qquad q_{k+1} = q_k \\oplus h\\,\\dot q_{k+1},

where :math:`\\oplus` is ``pin.integrate`` (``q + h v`` when the configuration space is a vector space,
``nq == nv``), and the plant's torque also carries the joint friction of :class:`Disturbance`.
``f_ext`` is the contact wrench (:mod:`defic_arm.contact`, signs in :mod:`defic_arm.conventions`);
the disturbances ``f_w`` (a wrench at the contact frame) and ``tau_w`` (joint torques) act on the plant only
and are never measured. The plant's gravity is Pinocchio's ``model.gravity``. The plant also carries stiff,
damped stops at the URDF position limits (:mod:`defic_arm.limits`), which the controller does not know.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from defic_arm.contact import CompliantContact
from defic_arm.controllers.base import Controller
from defic_arm.errors import ConfigError, SimulationDivergedError, SimulationInterruptedError
from defic_arm.limits import JointLimits, JointStops
from defic_arm.native import engine as native_engine
from defic_arm.robot import WORLD_ALIGNED, Robot
from defic_arm.sensor import ForceSensor, SensorSpec
from defic_arm.trajectory import ARRAY_NAMES, Trajectory
from defic_arm.validation import broadcast_vector, choice, finite_vector, positive

TimeFunction = Callable[[float], np.ndarray]


@dataclass(frozen=True)
class Disturbance:
    """Unmeasured inputs to the plant: constant or functions of time ``t`` [s], and joint friction.

    Joint friction acts against each joint's velocity, ``tau_f = -b qd - c qd / sqrt(qd^2 + v_eps^2)``
    (viscous ``b`` and regularised Coulomb ``c``, scalars or (nv,)). Its regularisation is a viscous slope
    ``c / v_eps`` near rest, which the physics step must resolve (checked up front).

    Attributes:
        wrench: Wrench (3,) or (6,) at the contact frame, world-aligned [N, N m], like ``f_ext``.
        torque: Joint torque (nv,) [N m].
        viscous: Viscous joint friction [N m s/rad].
        coulomb: Coulomb joint friction [N m].
        slip_velocity: ``v_eps`` [rad/s] of the Coulomb term.
    """

    wrench: np.ndarray | TimeFunction | None = None
    torque: np.ndarray | TimeFunction | None = None
    viscous: float | np.ndarray = 0.0
    coulomb: float | np.ndarray = 0.0
    slip_velocity: float = 0.05


def _constant_or_function(name: str, value: Any, sizes: tuple[int, ...], out_size: int) -> TimeFunction | None:
    """Turn a constant or a callable into a function of time returning (out_size,)."""
    if value is None:
        return None
    if callable(value):
        probe = finite_vector(f"{name}(0)", value(0.0), sizes)
        if probe.size == out_size:
            return lambda t: np.asarray(value(t), dtype=float)
        return lambda t: np.concatenate([np.asarray(value(t), dtype=float), np.zeros(out_size - probe.size)])
    arr = finite_vector(name, value, sizes)
    full = np.zeros(out_size)
    full[: arr.size] = arr
    return lambda t: full


class Simulator:
    """Runs a controller on a plant with a compliant contact.

    Args:
        plant: The simulated (true) robot. The controller must have been built on another :class:`Robot`
            object (its nominal model), even if identical.
        controller: The force law; its ``dt`` is the control period.
        contact: The contact surface, or ``None`` for free motion.
        physics_dt: Plant step [s]; ``controller.dt`` must be an integer multiple of it, and with a contact it
            must not exceed :meth:`CompliantContact.max_physics_dt` for the robot's apparent mass.
        sensor: Imperfections of the force/torque sensor; ideal by default.
        disturbance: Unmeasured plant inputs.
        joint_stops: Whether the plant has stops at the URDF position limits (:mod:`defic_arm.limits`).
        max_speed: A bound on the joint velocity's norm ``|qd|`` [rad/s or m/s]; above it the run counts as
            diverged.
        engine: ``"auto"`` (the compiled loop of :mod:`defic_arm.native` when it is built and the run is made of
            shipped pieces, else this module's), ``"python"`` or ``"compiled"``; both give the same trajectory.

    The torque limit is the controller's own (:class:`~defic_arm.controllers.base.Controller`'s
    ``torque_limit``), fixed when it was built.

    Raises:
        ConfigError: Any invalid setting, before any work is done.
    """

    def __init__(
        self,
        plant: Robot,
        controller: Controller,
        contact: CompliantContact | None = None,
        *,
        physics_dt: float = 1e-4,
        sensor: SensorSpec | None = None,
        disturbance: Disturbance | None = None,
        joint_stops: bool = True,
        max_speed: float = 1e3,
        engine: str = "auto",
    ) -> None:
        if controller.robot is plant:
            raise ConfigError("the controller must use its own nominal model: pass plant.copy() to the controller")
        if controller.robot.nv != plant.nv:
            raise ConfigError(f"controller model has nv={controller.robot.nv}, plant has nv={plant.nv}")
        self.plant = plant
        self.controller = controller
        self.contact = contact
        self.control_dt = controller.dt
        self.physics_dt = positive("physics_dt", physics_dt)
        ratio = self.control_dt / self.physics_dt
        self.substeps = round(ratio)
        if self.substeps < 1 or abs(ratio - self.substeps) > 1e-6 * ratio:
            raise ConfigError(
                f"control_dt={self.control_dt} must be an integer multiple of physics_dt={self.physics_dt}"
            )
        self.sensor = ForceSensor(sensor or SensorSpec(), self.control_dt)
        disturbance = disturbance or Disturbance()
        self._dist_wrench = _constant_or_function("disturbance wrench", disturbance.wrench, (3, 6), 6)
        self._dist_torque = _constant_or_function("disturbance torque", disturbance.torque, (plant.nv,), plant.nv)
        self._viscous, self._coulomb = self._friction(disturbance)
        self._slip = positive("friction slip_velocity", disturbance.slip_velocity)
        self.limits = JointLimits.of(plant)
        self.joint_stops = bool(joint_stops)
        self._stops: JointStops | None = None
        self.max_speed = positive("max_speed", max_speed)
        self.engine = choice("simulation.engine", engine, native_engine.ENGINES)
        self.contact_damping = 0.0
        self.apparent_mass = float("nan")

    def _friction(self, disturbance: Disturbance) -> tuple[np.ndarray | None, np.ndarray | None]:
        out = []
        for name in ("viscous", "coulomb"):
            value = broadcast_vector(f"joint friction {name}", getattr(disturbance, name), self.plant.nv)
            if np.any(value < 0):
                raise ConfigError(f"joint friction {name} must be >= 0, got {value.tolist()!r}")
            out.append(value if np.any(value > 0) else None)
        return out[0], out[1]

    def prepare(self, q0: np.ndarray) -> None:
        """Derive the contact damping from the apparent mass at ``q0`` and check the physics step against it.

        Raises:
            ConfigError: The step is too large for the contact stiffness (the bound is stated).
        """
        if self._viscous is not None or self._coulomb is not None:
            slope = np.zeros(self.plant.nv)
            slope += 0.0 if self._viscous is None else self._viscous
            slope += 0.0 if self._coulomb is None else self._coulomb / self._slip
            inertia = np.diag(self.plant.mass_matrix(q0))
            h_max = float(np.min(inertia / np.maximum(slope, 1e-300)))
            if self.physics_dt > h_max:
                raise ConfigError(
                    f"physics_dt={self.physics_dt:g} s is too large for the joint friction: its slope near rest "
                    f"(viscous + coulomb / slip_velocity, up to {slope.max():.3g} N m s/rad) on joint inertias down to "
                    f"{inertia.min():.3g} kg m^2 needs physics_dt <= min(M_jj / slope_j) = {h_max:.3g} s"
                )
        self._stops = self.limits.stops(self.plant, q0, self.physics_dt) if self.joint_stops else None
        if self.contact is None:
            return
        n = self.contact.surface.normal_at(self.plant.frame_position(q0))
        target = self.controller.task.target
        if target is not None and target.kind != "torque":
            pressing = float(target.wrench[:3] @ n)
            if pressing <= 0.0:
                raise ConfigError(
                    f"the desired force {target.wrench[:3].tolist()} N does not press on the surface: its component "
                    f"along the surface's outward normal {n.round(6).tolist()} is {pressing:.4g} N, it must be > 0 "
                    "(f_des = force * normal, see defic_arm.conventions); a surface can only push"
                )
        self.apparent_mass = self.plant.apparent_mass(q0, n)
        self.contact_damping = self.contact.damping(self.apparent_mass)
        h_max = self.contact.max_physics_dt(self.apparent_mass)
        if self.physics_dt > h_max:
            raise ConfigError(
                f"physics_dt={self.physics_dt:g} s is too large for contact stiffness {self.contact.stiffness:g} N/m "
                f"with apparent mass {self.apparent_mass:.3g} kg: it must be <= 0.1*sqrt(m/k) = {h_max:.3g} s"
            )

    def run(
        self,
        duration: float,
        q0: np.ndarray | None = None,
        v0: np.ndarray | None = None,
        *,
        progress: bool = False,
        meta: dict[str, Any] | None = None,
    ) -> Trajectory:
        """Simulate ``duration`` seconds from ``(q0, v0)`` (default: the reference posture at rest).

        Raises:
            ConfigError: Bad duration, state (``q0`` outside the URDF limits) or step, before any work.
            SimulationDivergedError: The state became non-finite or too fast; carries the partial trajectory.
            SimulationInterruptedError: Ctrl-C during the run; carries the partial trajectory.
        """
        plant, ctrl = self.plant, self.controller
        duration = positive("duration", duration)
        q = plant.check_configuration(plant.q_ref if q0 is None else q0, "q0").copy()
        v = plant.check_velocity(np.zeros(plant.nv) if v0 is None else v0, "v0").copy()
        self.limits.check_inside(q, "q0")
        self.prepare(q)
        n_steps = round(duration / self.control_dt) + 1
        ctrl.reset(q, v)
        self.sensor.reset()
        live_states = ctrl.state_views()
        log = _Log(n_steps, plant.nq, plant.nv, tuple(live_states))
        compiled = self.engine != "python" and native_engine.choose(self)
        meta = dict(meta or {}, loop="compiled" if compiled else "python")  # which implementation ran, in the log
        if compiled:  # the same loop, compiled (defic_arm.native)
            return native_engine.run(self, log, q, v, n_steps, meta=meta, progress=progress)
        states = tuple(live_states.values())  # live views: their values before each tick are logged
        rows, taus, split = log.rows, log.tau, log.split
        f_des, reference = ctrl.f_des, ctrl.reference_position  # what the law aimed at, read after its tick
        axis = ctrl.tool_axis()  # the tool's axis in the contact frame, logged in world axes

        model, data, fid = plant.model, plant.data, plant.frame_id
        vector_space = model.nq == model.nv
        h, sub, dt = self.physics_dt, self.substeps, self.control_dt
        contact, damping = self.contact, self.contact_damping
        dist_w, dist_tau = self._dist_wrench, self._dist_torque
        viscous, coulomb, slip2 = self._viscous, self._coulomb, self._slip**2
        stops = self._stops
        measure, ideal = self.sensor.measure, self.sensor.ideal
        max_speed2 = min(self.max_speed, 1e150) ** 2
        bar = _progress(n_steps, progress)
        zero6, no_normal = np.zeros(6), np.full(3, np.nan)
        k = 0
        try:
            for k in range(n_steps):
                t = k * dt
                # kinematics and contact at the sample; the log row holds the state before this tick's torque
                J, p, pdot, w, normal = _contact_state(model, data, fid, q, v, contact, damping)
                wrench = zero6 if w is None else w
                meas = wrench if ideal else measure(wrench, data.oMf[fid].rotation)
                row = rows[k]
                np.concatenate((q, v, wrench, meas, p, pdot, *states), out=row[:split])  # the states before the tick
                tau = ctrl.torque(q, v, meas)  # saturated by the controller itself, at its torque limit
                np.concatenate(
                    (f_des, reference(), no_normal if normal is None else normal, data.oMf[fid].rotation @ axis),
                    out=row[split:],
                )
                taus[k] = tau
                if k == n_steps - 1:
                    break
                for s in range(sub):
                    if s:
                        J, p, pdot, w, _ = _contact_state(model, data, fid, q, v, contact, damping)
                    tau_total = tau if w is None else tau + J.T @ w
                    if dist_w is not None:
                        tau_total = tau_total + J.T @ dist_w(t + s * h)
                    if dist_tau is not None:
                        tau_total = tau_total + dist_tau(t + s * h)
                    if viscous is not None:
                        tau_total = tau_total - viscous * v
                    if coulomb is not None:
                        tau_total = tau_total - coulomb * v / np.sqrt(v * v + slip2)
                    if stops is not None:
                        stop = stops.torque(q, v)
                        if stop is not None:
                            tau_total = tau_total + stop
                    a = pin.aba(model, data, q, v, tau_total)
                    a *= h  # a is Data's buffer, rewritten by the next call
                    v += a
                    if vector_space:
                        q += h * v
                    else:
                        q = pin.integrate(model, q, h * v)
                if not v @ v < max_speed2:  # also catches NaN
                    raise diverged_error(self, log, k, v, meta)
                if bar is not None and k % 100 == 99:
                    bar.update(100)
        except KeyboardInterrupt as err:
            raise interrupted_error(self, log, k, meta) from err
        finally:
            if bar is not None:
                bar.close()
        return log.trajectory(n_steps, self, meta)


def diverged_error(
    sim: Simulator, log: _Log, k: int, v: np.ndarray, meta: dict[str, Any] | None
) -> SimulationDivergedError:
    """The error of a run whose joint speed ``v`` became non-finite or too fast in control step ``k``.

    It keeps the ``k + 1`` samples before; the Python loop and the compiled one raise the same.
    """
    t, dt = k * sim.control_dt, sim.control_dt
    speed = float(np.sqrt(v @ v))
    what = "non-finite" if not np.isfinite(speed) else f"{speed:.3g} (> max_speed {sim.max_speed:g})"
    return SimulationDivergedError(
        f"simulation diverged between t={t:.4f} s and t={t + dt:.4f} s (control step {k}): "
        f"joint speed |qd| {what}; kept the {k + 1} samples before it",
        time=t,
        step=k,
        trajectory=log.trajectory(k + 1, sim, meta),
    )


def interrupted_error(sim: Simulator, log: _Log, k: int, meta: dict[str, Any] | None) -> SimulationInterruptedError:
    """The error of a run stopped by Ctrl-C before control step ``k``; it keeps the ``k`` samples before it."""
    t = k * sim.control_dt
    return SimulationInterruptedError(
        f"interrupted at t={t:.4f} s (control step {k}); kept the {k} samples before it",
        time=t,
        step=k,
        trajectory=log.trajectory(k, sim, (meta or {}) | {"interrupted_at": t}),
    )


def _contact_state(
    model: pin.Model,
    data: pin.Data,
    fid: int,
    q: np.ndarray,
    v: np.ndarray,
    contact: CompliantContact | None,
    damping: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None]:
    """Jacobian (6, nv), position (3,), velocity (3,) of the contact frame, the contact wrench (or None), the normal."""
    pin.computeJointJacobians(model, data, q)
    J = pin.getFrameJacobian(model, data, fid, WORLD_ALIGNED)
    if J.ndim == 1:
        J = J.reshape(6, 1)  # eigenpy returns (6,) when nv == 1
    p = pin.updateFramePlacement(model, data, fid).translation  # data.oMf[fid] holds the frame's pose
    pdot = J[:3] @ v
    if contact is None:
        return J, p, pdot, None, None
    omega = J[3:] @ v if contact.radius > 0.0 and contact.friction > 0.0 else None  # slip at the sphere's rim
    w, normal = contact.wrench(p, pdot, damping, omega)
    return J, p, pdot, w, normal


class _Log:
    """One preallocated row per control tick, and ``tau``.

    A row holds what is known before the law's tick (``q, v, f_ext, f_meas, ee_pos, ee_vel`` and the law's
    states), then, from column :attr:`split` on, what the law aimed at in that tick (``f_des, ref_pos``) and the
    surface's normal under the tool.
    """

    def __init__(self, n: int, nq: int, nv: int, state_names: tuple[str, ...]) -> None:
        sizes = {"q": nq, "v": nv, "f_ext": 6, "f_meas": 6, "ee_pos": 3, "ee_vel": 3}
        sizes |= {f"state_{name}": nv for name in state_names}
        sizes |= {"f_des": 6, "ref_pos": 3, "normal": 3, "ee_axis": 3}
        self.columns: dict[str, slice] = {}
        start = 0
        for name, size in sizes.items():
            self.columns[name] = slice(start, start + size)
            start += size
        self.split = self.columns["f_des"].start
        self.rows = np.zeros((n, start))
        self.tau = np.zeros((n, nv))

    def trajectory(self, n: int, sim: Simulator, meta: dict[str, Any] | None) -> Trajectory:
        ctrl, plant = sim.controller, sim.plant
        info: dict[str, Any] = {
            "robot": plant.model.name,
            "robot_source": plant.source.name or plant.source.urdf if plant.source else "",
            "frame": plant.frame_name,
            "package_dirs": list(plant.source.package_dirs) if plant.source else [],
            "welded_base": plant.welded_base,
            "locked_joints": list(plant.locked_joints),
            "joint_names": plant.joint_names,
            "joints": [
                {"name": plant.model.names[j], "nq": jm.nq, "nv": jm.nv, "idx_q": jm.idx_q, "idx_v": jm.idx_v}
                for j, jm in enumerate(plant.model.joints)
                if j > 0
            ],
            "controller": ctrl.name,
            "gains": ctrl.gains,
            "task": ctrl.task.describe(),
            "control_dt": sim.control_dt,
            "physics_dt": sim.physics_dt,
            "apparent_mass": sim.apparent_mass,
            "contact_damping": sim.contact_damping,
            "effort_limit": plant.effort_limit.tolist(),
            "torque_limit": None if ctrl.limit is None else ctrl.limit.tolist(),
            "velocity_limit": sim.limits.velocity.tolist(),
            "position_limits": {
                "names": list(sim.limits.names),
                "v_index": sim.limits.v_index.tolist(),
                "q_index": sim.limits.q_index.tolist(),
                "lower": sim.limits.lower.tolist(),
                "upper": sim.limits.upper.tolist(),
            },
            "joint_stops": sim.joint_stops,
            "tool_axis": ctrl.tool_axis().tolist(),
            **ctrl.timeline(),
        }
        if sim.contact is not None:
            c = sim.contact
            info["contact"] = {
                "stiffness": c.stiffness,
                "restitution": c.restitution,
                "friction": c.friction,
                "radius": c.radius,
            }
            info["surface"] = c.surface.describe()
        info.update(meta or {})

        def col(name: str) -> np.ndarray:
            return self.rows[:n, self.columns[name]].copy()

        return Trajectory(
            t=np.arange(n) * sim.control_dt,
            tau=self.tau[:n].copy(),
            **{name: col(name) for name in ARRAY_NAMES if name not in ("t", "tau")},
            states={name[len("state_") :]: col(name) for name in self.columns if name.startswith("state_")},
            meta=info,
        )


def _progress(total: int, enabled: bool) -> Any:
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="tick", desc="simulating", leave=False)
