"""An experiment: a :class:`~defic_arm.scenario.Scenario` built into a runnable closed loop.

Plant, nominal model, surface, task, controller, contact and simulator are built and checked whole before
anything runs, and the run's cost (steps, log memory) is estimated and bounded
(``simulation.max_steps``, ``simulation.max_log_mb``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from defic_arm.contact import CompliantContact
from defic_arm.controllers import Controller, controls_motion, make_controller
from defic_arm.errors import ConfigError
from defic_arm.limits import JointLimits
from defic_arm.posture import choose_posture
from defic_arm.robot import Robot
from defic_arm.scenario import PathSection, Scenario, TaskSection
from defic_arm.simulator import Disturbance, Simulator
from defic_arm.surfaces import Box, Cylinder, Mesh, Plane, Sphere, Surface
from defic_arm.targets.force import ForceTarget
from defic_arm.targets.paths import Circle, Line, PathSpec, Raster, SpeedProfile, Waypoints
from defic_arm.targets.profiles import Constant, ForceProfile, Ramp, Sine, Steps, Table
from defic_arm.targets.task import Task
from defic_arm.trajectory import Trajectory
from defic_arm.validation import broadcast_vector, unit_vector

#: A plant step's cost on the Python path [s] (the Panda with contact), for the estimate a refusal states.
SECONDS_PER_STEP = 2e-5


@dataclass(frozen=True)
class Cost:
    """What a run will cost, estimated before it starts.

    Attributes:
        control_steps: Control ticks.
        physics_steps: Plant steps (ticks times substeps).
        log_bytes: Memory of the preallocated log [bytes].
    """

    control_steps: int
    physics_steps: int
    log_bytes: int


@dataclass(frozen=True)
class Experiment:
    """Everything a run needs, built and checked.

    Attributes:
        scenario: The settings it was built from.
        plant: The simulated robot.
        controller: The law, on its own nominal model (``controller.robot``).
        simulator: The closed loop.
        q0: Initial configuration (nq,).
        duration: Simulated time [s].
        cost: The run's estimated cost.
        start: Where ``q0`` came from: ``"reference"`` (the SRDF's), ``"search"`` (:mod:`defic_arm.posture`:
            the reference is near a singularity or cannot hold the push) or ``"given"``.
    """

    scenario: Scenario
    plant: Robot
    controller: Controller
    simulator: Simulator
    q0: np.ndarray
    duration: float
    cost: Cost
    start: str = "given"

    def run(self, *, progress: bool = False, meta: dict[str, Any] | None = None) -> Trajectory:
        """Simulate; the trajectory's ``meta["scenario"]`` holds the settings."""
        info = {"scenario": self.scenario.to_dict(), "scenario_name": self.scenario.name, "start_posture": self.start}
        info |= meta or {}
        return self.simulator.run(self.duration, self.q0, progress=progress, meta=info)


def build(scenario: Scenario, *, controller: str | None = None) -> Experiment:
    """Build a scenario into an :class:`Experiment`; every check runs here, before any simulation.

    Args:
        scenario: The settings.
        controller: Registry name that replaces ``controller.name``. Each law gets the gains of
            ``[controller]`` that it takes.

    Raises:
        ConfigError: Anything that cannot run, named: a bad value, a surface out of reach, a path off the
            surface, a step too large for the contact, a run too costly for the bounds.
    """
    rc = scenario.robot
    plant = Robot.load(
        scenario.robot_spec,
        frame=rc.frame,
        locked_joints=rc.locked_joints,
        package_dirs=[str(scenario.resolve(d)) for d in rc.package_dirs],
    )
    limits = JointLimits.of(plant)
    given_q0 = None
    if rc.q0 != "auto":
        given_q0 = plant.check_configuration(rc.q0, "robot.q0")
        limits.check_inside(given_q0, "robot.q0")
    sc = scenario.surface
    direction = None
    if sc.kind == "plane" and sc.normal is not None:  # the tool pushes against the given normal
        direction = -unit_vector("surface.normal", sc.normal)
    elif sc.direction != "auto":
        direction = unit_vector("surface.direction", sc.direction)
    posture = choose_posture(plant, direction, given_q0, _scenario_force(scenario)) if sc.enabled else None
    q0 = posture.q if posture is not None else (plant.q_ref if given_q0 is None else given_q0)
    limits.check_inside(q0, "the start posture q0")
    sim = scenario.simulation
    ticks = sim.duration / sim.control_dt
    if ticks > sim.max_steps:  # before anything is allocated for the run
        _check_cost(Cost(int(min(ticks, 1e300)), int(min(ticks, 1e300)), 0), sim.max_steps, sim.max_log_mb)
    contact = None
    if sc.enabled:
        assert posture is not None
        surface = _surface(scenario, plant, q0, posture.direction)
        contact = CompliantContact(
            surface, stiffness=sc.stiffness, restitution=sc.restitution, friction=sc.friction, radius=rc.tip_radius
        )
        _check_reach(plant, q0, surface, rc.tip_radius)
    nominal = plant.scaled(scenario.nominal.mass_scale)
    if rc.payload_mass > 0.0:  # carried by the plant only: the nominal model was copied before
        plant = plant.with_payload(rc.payload_mass, np.array(rc.payload_com))
    name = controller or scenario.controller.name
    target = _task(scenario, plant, contact, name)
    if target.surface is not None:
        target.profile.check(sim.duration, sim.control_dt)
    law = make_controller(
        name,
        nominal,
        target,
        sim.control_dt,
        motion=scenario.motion.gains,
        torque_limit=sim.torque_limit,
        anti_windup=sim.anti_windup,
        **scenario.controller.gains_for(name),
    )
    dc = scenario.disturbance
    disturbance = Disturbance(
        wrench=None if dc.wrench is None else np.array(dc.wrench),
        torque=None if dc.torque is None else np.array(dc.torque),
        viscous=dc.viscous,
        coulomb=dc.coulomb,
    )
    physics_dt = sim.physics_dt
    if physics_dt == "auto":
        force = _pressing_force(target)
        physics_dt = _auto_physics_dt(plant, q0, contact, sim.control_dt, (dc.viscous, dc.coulomb), force)
    simulator = Simulator(
        plant,
        law,
        contact,
        physics_dt=physics_dt,
        sensor=scenario.sensor,
        disturbance=disturbance,
        joint_stops=sim.joint_stops,
        max_speed=sim.max_speed,
        engine=sim.engine,
    )
    cost = estimate_cost(simulator, sim.duration, law)
    _check_cost(cost, sim.max_steps, sim.max_log_mb)
    simulator.prepare(q0)  # the physics step against the contact stiffness, before any run
    law.reset(q0, np.zeros(plant.nv))  # lays the task out: a path off the surface or out of reach stops here
    start = posture.source if posture is not None else ("given" if given_q0 is not None else "reference")
    return Experiment(scenario, plant, law, simulator, q0, sim.duration, cost, start)


def estimate_cost(simulator: Simulator, duration: float, law: Controller) -> Cost:
    """Steps and log memory of a run of ``duration`` [s]."""
    ticks = round(duration / simulator.control_dt) + 1
    nq, nv = simulator.plant.nq, simulator.plant.nv
    width = nq + nv + 6 + 6 + 3 + 3 + 6 + 3 + 3 + nv * len(law.state_views()) + nv  # the log's row and tau
    return Cost(control_steps=ticks, physics_steps=ticks * simulator.substeps, log_bytes=ticks * width * 8)


def _check_cost(cost: Cost, max_steps: float, max_log_mb: float) -> None:
    if cost.physics_steps > max_steps:
        raise ConfigError(
            f"the run would take {cost.physics_steps:.3g} physics steps ({cost.control_steps:.3g} control steps, "
            f"about {cost.physics_steps * SECONDS_PER_STEP / 60:.3g} min at {SECONDS_PER_STEP * 1e6:g} us a step), "
            f"above simulation.max_steps={max_steps:.3g}: shorten simulation.duration, enlarge simulation.physics_dt, "
            "or raise simulation.max_steps if you mean it"
        )
    if cost.log_bytes > max_log_mb * 1024 * 1024:
        raise ConfigError(
            f"the run's log would take {cost.log_bytes / 1024**2:.4g} MB, above simulation.max_log_mb={max_log_mb:g}: "
            "shorten simulation.duration or raise simulation.max_log_mb if you mean it"
        )


def _scenario_force(scenario: Scenario) -> float:
    """The normal force [N] a scenario presses with, before anything is built (0 for a fixed target)."""
    tc = scenario.task
    if tc.f_des is not None:
        return 0.0
    if tc.profile is not None:
        return _profile(tc, scenario).sample(np.linspace(0.0, 1.0, 101)).max()
    return float(tc.force or 0.0)


def _pressing_force(task: Task) -> float:
    """The normal force [N] a task presses with (its largest in the first second; a fixed target's size)."""
    if task.target is not None:
        return float(np.linalg.norm(task.target.wrench[:3]))
    return task.nominal_force()


def tangent_mass(plant: Robot, q: np.ndarray, normal: np.ndarray) -> float:
    """The smallest apparent mass [kg] of the contact frame along the tangent plane of ``normal``."""
    other = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    t1 = np.cross(normal, other)
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(normal, t1)
    masses = []
    for t in (t1, t2):
        try:
            masses.append(plant.apparent_mass(q, t))
        except ConfigError:  # the arm cannot move that way: no sliding there
            continue
    return min(masses) if masses else np.inf


def _auto_physics_dt(
    plant: Robot,
    q0: np.ndarray,
    contact: CompliantContact | None,
    control_dt: float,
    friction: tuple[Any, Any],
    force: float = 0.0,
) -> float:
    """The largest ``control_dt / n``, ``n >= 5``, within the contact's, its friction's and the joints' step bounds."""
    h_max = control_dt / 5
    if contact is not None:
        n = contact.surface.normal_at(plant.frame_position(q0))
        h_max = min(h_max, contact.max_physics_dt(plant.apparent_mass(q0, n)))
        h_max = min(h_max, contact.max_physics_dt_friction(tangent_mass(plant, q0, n), 2.0 * force))
    viscous, coulomb = (
        broadcast_vector(f"disturbance.{n}", f, plant.nv) for n, f in zip(("viscous", "coulomb"), friction, strict=True)
    )
    slope = viscous + coulomb / Disturbance.slip_velocity  # the Coulomb term's slope near rest (see Simulator)
    if np.any(slope > 0):
        h_max = min(h_max, float(np.min(np.diag(plant.mass_matrix(q0)) / np.maximum(slope, 1e-300))))
    return control_dt / math.ceil(control_dt / h_max * (1 - 1e-12))


def _surface(scenario: Scenario, plant: Robot, q0: np.ndarray, direction: np.ndarray) -> Surface:
    """The true surface, made from ``[surface]`` and placed (module docstring of :mod:`defic_arm.scenario`)."""
    sc, r = scenario.surface, scenario.robot.tip_radius
    tool = plant.frame_position(q0)
    origin = np.zeros(3)
    if sc.kind == "plane":
        if sc.normal is None:
            return Plane(point=tool + (sc.gap + r) * direction, normal=-direction)
        normal = unit_vector("surface.normal", sc.normal)
        point = np.array(sc.point) if sc.point is not None else tool - (sc.gap + r) * normal
        return Plane(point=point, normal=normal)
    if sc.kind == "sphere":
        assert sc.radius is not None
        surface: Surface = Sphere(np.array(sc.center) if sc.center is not None else origin, sc.radius)
    elif sc.kind == "cylinder":
        assert sc.radius is not None and sc.axis is not None
        surface = Cylinder(
            np.array(sc.point) if sc.point is not None else origin, np.array(sc.axis), sc.radius, sc.length
        )
    elif sc.kind == "box":
        assert sc.size is not None
        surface = Box(np.array(sc.center) if sc.center is not None else origin, np.array(sc.size), np.array(sc.rpy))
    else:
        assert sc.file is not None
        surface = Mesh.from_file(
            scenario.resolve(sc.file),
            scale=sc.scale,
            position=np.array(sc.position) if sc.position is not None else None,
            rpy=np.array(sc.rpy),
            up=None if sc.up is None else np.array(sc.up),
        )
    if sc.absolute:
        return surface
    return surface.translated(tool + (sc.gap + r) * direction - surface.support(direction))


def _check_reach(plant: Robot, q0: np.ndarray, surface: Surface, radius: float) -> None:
    base, reach = plant.reach()
    distance = surface.signed_distance(base)
    if distance > reach + radius:
        raise ConfigError(
            f"the surface is out of reach: it lies {distance:.3g} m from the base of {plant.model.name!r}, whose "
            f"contact frame reaches {reach:.3g} m at most"
        )
    start = surface.signed_distance(plant.frame_position(q0))
    if start < radius:
        raise ConfigError(
            f"the contact frame {plant.frame_name!r} starts inside the surface (distance {start:.4g} m < tip radius "
            f"{radius:g} m)"
        )


def _profile(task: TaskSection, scenario: Scenario) -> ForceProfile:
    spec = task.profile
    if spec is None:
        if task.force is None:
            raise ConfigError("[task] needs force [N], a profile, or f_des")
        return Constant(task.force)
    params = {k: v for k, v in spec.items() if k != "kind"}
    kind = spec["kind"]
    expected = {
        "constant": ("force",),
        "steps": ("initial", "times", "values"),
        "ramp": ("start", "end", "t0", "t1"),
        "sine": ("amplitude", "frequency", "offset", "phase", "start", "fade"),
        "table": ("times", "values", "file"),
    }[kind]
    unknown = sorted(set(params) - set(expected))
    if unknown:
        raise ConfigError(
            f"task.profile.{unknown[0]} is not a parameter of a {kind} profile; it takes {', '.join(expected)}"
        )
    try:
        if kind == "table" and "file" in params:
            if set(params) != {"file"}:
                raise ConfigError("a table profile takes either file (a CSV) or times and values")
            return Table.from_csv(scenario.resolve(str(params["file"])))
        cls = {"constant": Constant, "steps": Steps, "ramp": Ramp, "sine": Sine, "table": Table}[kind]
        return cls(**params)
    except TypeError as err:
        raise ConfigError(f"task.profile of kind {kind!r} needs {', '.join(expected)}: {err}") from err


def _path(section: PathSection, scenario: Scenario) -> PathSpec | None:
    if section.kind == "none":
        return None
    if section.kind == "line":
        return Line(section.length)  # type: ignore[arg-type]
    if section.kind == "circle":
        return Circle(section.radius, section.turns)  # type: ignore[arg-type]
    if section.kind == "raster":
        return Raster(section.width, section.spacing, section.lines)  # type: ignore[arg-type]
    if section.file is not None:
        return Waypoints.from_csv(scenario.resolve(section.file), section.interpolation)
    return Waypoints(np.array(section.points, dtype=float), section.interpolation)


def _task(scenario: Scenario, plant: Robot, contact: CompliantContact | None, law: str) -> Task:
    tc = scenario.task
    if tc.f_des is not None:
        if tc.profile is not None or scenario.path.kind != "none":
            raise ConfigError("task.f_des is a fixed target: it takes no profile and no path")
        return Task.fixed(ForceTarget.from_value(np.array(tc.f_des), plant.nv))  # the simulator checks it presses
    if contact is None:
        raise ConfigError("task.force needs a surface to press on; give task.f_des for free motion")
    surface = contact.surface
    offset = np.array(scenario.nominal.surface_offset)
    nominal_surface = surface.translated(offset) if np.any(offset) else surface
    if isinstance(nominal_surface, Mesh):  # the law's model of a faceted mesh is smooth (Phong normals)
        nominal_surface = nominal_surface.smoothed()
    motion = scenario.motion
    if scenario.path.kind != "none" and not (motion.enabled and controls_motion(law)):
        why = "motion.enabled is false" if not motion.enabled else f"the law {law!r} does not control motion"
        raise ConfigError(f"a path needs a law that controls the motion subspace, and {why}")
    return Task(
        surface=nominal_surface,
        force=_profile(tc, scenario),
        tip_radius=scenario.robot.tip_radius,
        approach_speed=tc.approach_speed,
        path=_path(scenario.path, scenario),
        speed=SpeedProfile(scenario.path.speed, scenario.path.accel_time),
        heading=None if scenario.path.heading is None else np.array(scenario.path.heading),
        motion=motion.enabled and controls_motion(law),
        orientation=motion.orientation,
        tool_axis=None if motion.tool_axis is None else np.array(motion.tool_axis),
        posture=motion.posture,
        touch_threshold=tc.touch_threshold,
        dwell=tc.dwell,
        align_time=motion.align_time,
    )
