"""An experiment: a :class:`~defic_arm.scenario.Scenario` built into a runnable closed loop.

Plant, nominal model, controller, contact and simulator are built and checked whole before anything runs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from defic_arm.contact import CompliantContact, Plane
from defic_arm.controllers import Controller, controller_parameters, make_controller
from defic_arm.conventions import push_force
from defic_arm.errors import ConfigError
from defic_arm.posture import choose_posture
from defic_arm.robot import Robot
from defic_arm.scenario import Scenario, as_array, controller_gains
from defic_arm.sensor import SensorSpec
from defic_arm.simulator import Disturbance, Simulator
from defic_arm.target import ForceTarget
from defic_arm.trajectory import Trajectory
from defic_arm.validation import broadcast_vector, flag, integer, positive, unit_vector


@dataclass(frozen=True)
class Experiment:
    """Everything a run needs, built and validated.

    Attributes:
        scenario: The settings it was built from.
        plant: The simulated robot.
        controller: The law, on its own nominal model (``controller.robot``).
        simulator: The closed loop.
        q0: Initial configuration (nq,).
        duration: Simulated time [s].
    """

    scenario: Scenario
    plant: Robot
    controller: Controller
    simulator: Simulator
    q0: np.ndarray
    duration: float

    def run(self, *, progress: bool = False) -> Trajectory:
        """Simulate; the trajectory's ``meta["scenario"]`` holds the settings."""
        meta = {"scenario": self.scenario.to_dict(), "scenario_name": self.scenario.settings.get("name") or ""}
        return self.simulator.run(self.duration, self.q0, progress=progress, meta=meta)


def build(scenario: Scenario, *, controller: str | None = None) -> Experiment:
    """Build a scenario into an :class:`Experiment`; every check runs here, before any simulation.

    Args:
        scenario: The settings.
        controller: Registry name that replaces ``controller.name``. Each law gets the gains of
            ``[controller]`` that it takes; the scenario's schema has already refused unknown gain names.
    """
    robot_cfg = scenario.section("robot")
    plant = Robot.load(scenario.robot_spec, frame=robot_cfg["frame"], locked_joints=robot_cfg["locked_joints"])
    surface = scenario.section("surface")
    if surface["normal"] is not None:  # a plane given by point and normal: the tool must push against it
        direction = -unit_vector("surface.normal", surface["normal"])
    elif surface["direction"] == "auto":
        direction = None
    else:
        direction = unit_vector("surface.direction", surface["direction"])
    given_q0 = None if robot_cfg["q0"] == "auto" else plant.check_configuration(robot_cfg["q0"], "robot.q0")
    enabled = flag("surface.enabled", surface["enabled"])
    posture = choose_posture(plant, direction, given_q0) if enabled else None
    q0 = posture.q if posture is not None else (plant.q_ref if given_q0 is None else given_q0)
    sim_cfg = scenario.section("simulation")
    duration = positive("simulation.duration", sim_cfg["duration"])
    control_dt = positive("simulation.control_dt", sim_cfg["control_dt"])

    contact = _contact(scenario, plant, q0, None if posture is None else posture.direction)
    target = _target(scenario, plant, contact)
    nominal = plant.scaled(positive("nominal.mass_scale", scenario.section("nominal")["mass_scale"]))
    payload = positive("robot.payload_mass", robot_cfg["payload_mass"], allow_zero=True)
    if payload > 0.0:  # carried by the plant only: the nominal model was copied before
        plant = plant.with_payload(payload, as_array("robot.payload_com", robot_cfg["payload_com"]))
    name, gains = controller_gains(scenario)
    name = controller or name
    # [controller] may hold the gains of several laws (so that --controller can switch): pass each its own.
    accepted = controller_parameters(name)
    law = make_controller(name, nominal, target, control_dt, **{k: v for k, v in gains.items() if k in accepted})

    limit = sim_cfg["torque_limit"]
    torque_limit = None if limit == "none" else limit if isinstance(limit, str) else as_array("torque_limit", limit)
    sensor_cfg = scenario.section("sensor")
    sensor = SensorSpec(
        noise_std=sensor_cfg["noise_std"],
        bias=tuple(as_array("sensor.bias", sensor_cfg["bias"]).tolist()),
        cutoff_hz=sensor_cfg["cutoff_hz"],
        delay=sensor_cfg["delay"],
        rate_hz=sensor_cfg["rate_hz"],
        seed=integer("sensor.seed", sensor_cfg["seed"]),
        tool_mass=sensor_cfg["tool_mass"],
        tool_com=tuple(as_array("sensor.tool_com", sensor_cfg["tool_com"]).tolist()),
        gravity=tuple(as_array("sensor.gravity", sensor_cfg["gravity"]).tolist()),
        compensate_tool=flag("sensor.compensate_tool", sensor_cfg["compensate_tool"]),
        tool_mass_estimate=sensor_cfg["tool_mass_estimate"],
        tool_com_estimate=None
        if sensor_cfg["tool_com_estimate"] is None
        else tuple(as_array("sensor.tool_com_estimate", sensor_cfg["tool_com_estimate"]).tolist()),
    )
    dist_cfg = scenario.section("disturbance")
    disturbance = Disturbance(
        wrench=dist_cfg["wrench"], torque=dist_cfg["torque"], viscous=dist_cfg["viscous"], coulomb=dist_cfg["coulomb"]
    )
    physics_dt = sim_cfg["physics_dt"]
    friction = (dist_cfg["viscous"], dist_cfg["coulomb"])
    if physics_dt == "auto":
        physics_dt = _auto_physics_dt(plant, q0, contact, control_dt, friction)
    simulator = Simulator(
        plant,
        law,
        contact,
        physics_dt=physics_dt,
        sensor=sensor,
        disturbance=disturbance,
        torque_limit=torque_limit,
        anti_windup=flag("simulation.anti_windup", sim_cfg["anti_windup"]),
        max_speed=sim_cfg["max_speed"],
    )
    simulator.prepare(q0)  # the physics step against the contact stiffness, before any run
    return Experiment(scenario, plant, law, simulator, q0, duration)


def _auto_physics_dt(
    plant: Robot, q0: np.ndarray, contact: CompliantContact | None, control_dt: float, friction: tuple[Any, Any]
) -> float:
    """The largest ``control_dt / n``, ``n >= 5``, within the contact's and the joint friction's step bounds."""
    h_max = control_dt / 5
    if contact is not None:
        h_max = min(h_max, contact.max_physics_dt(plant.apparent_mass(q0, contact.plane.normal)))
    viscous, coulomb = (
        broadcast_vector(f"disturbance.{n}", f, plant.nv) for n, f in zip(("viscous", "coulomb"), friction, strict=True)
    )
    slope = viscous + coulomb / Disturbance.slip_velocity  # the Coulomb term's slope near rest (see Simulator)
    if np.any(slope > 0):
        h_max = min(h_max, float(np.min(np.diag(plant.mass_matrix(q0)) / np.maximum(slope, 1e-300))))
    return control_dt / math.ceil(control_dt / h_max * (1 - 1e-12))


def _contact(scenario: Scenario, plant: Robot, q0: np.ndarray, direction: np.ndarray | None) -> CompliantContact | None:
    cfg = scenario.section("surface")
    if not flag("surface.enabled", cfg["enabled"]):
        return None
    if cfg["point"] is not None or cfg["normal"] is not None:
        if cfg["point"] is None or cfg["normal"] is None:
            raise ConfigError("[surface] takes both 'point' and 'normal', or 'gap' and 'direction'")
        plane = Plane(point=as_array("surface.point", cfg["point"]), normal=as_array("surface.normal", cfg["normal"]))
    else:
        gap = positive("surface.gap", cfg["gap"], allow_zero=True)
        norm = float(np.linalg.norm(direction)) if direction is not None and direction.shape == (3,) else 0.0
        if norm < 1e-12:
            raise ConfigError(f"surface.direction must be a non-zero 3-vector, got {cfg['direction']!r}")
        direction = direction / norm
        radius = positive("surface.radius", cfg["radius"], allow_zero=True)
        plane = Plane(point=plant.frame_position(q0) + (gap + radius) * direction, normal=-direction)
    contact = CompliantContact(
        plane,
        stiffness=cfg["stiffness"],
        restitution=cfg["restitution"],
        friction=cfg["friction"],
        radius=cfg["radius"],
    )
    base, reach = plant.reach()
    if abs(plane.signed_distance(base)) > reach + contact.radius:
        raise ConfigError(
            f"the surface is out of reach: it lies {abs(plane.signed_distance(base)):.3g} m from the base of "
            f"{plant.model.name!r}, whose contact frame reaches {reach:.3g} m at most"
        )
    if plane.signed_distance(plant.frame_position(q0)) < contact.radius:
        raise ConfigError(
            f"the contact frame {plant.frame_name!r} starts inside the surface (distance "
            f"{plane.signed_distance(plant.frame_position(q0)):.4g} m < radius {contact.radius:g} m)"
        )
    return contact


def _target(scenario: Scenario, plant: Robot, contact: CompliantContact | None) -> ForceTarget:
    cfg = scenario.section("task")
    if cfg["f_des"] is not None:
        target = ForceTarget.from_value(as_array("task.f_des", cfg["f_des"]), plant.nv)
    else:
        if contact is None:
            raise ConfigError("task.force needs a surface to press on; give task.f_des for free motion")
        target = ForceTarget("force", push_force(contact.plane.normal, cfg["force"]))
    if contact is not None and target.kind != "torque":
        pressing = float(target.wrench[:3] @ contact.plane.normal)
        if pressing <= 0.0:
            raise ConfigError(
                f"the desired force {target.wrench[:3].tolist()} does not press on the surface: its component "
                f"along the outward normal {contact.plane.normal.tolist()} is {pressing:.4g} N, it must be > 0 "
                "(f_des = force * normal, see defic_arm.conventions)"
            )
    return target
