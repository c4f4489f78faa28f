"""defic_arm: DEFIC force control (the D'Alembertian-force-Error based Force Integral Control) on Pinocchio robots.

The pieces, one module each: :mod:`~defic_arm.robot` (models), :mod:`~defic_arm.controllers` (the laws),
:mod:`~defic_arm.contact`, :mod:`~defic_arm.sensor`, :mod:`~defic_arm.simulator`, :mod:`~defic_arm.trajectory`
(the log), :mod:`~defic_arm.scenario` and :mod:`~defic_arm.experiment` (TOML to a runnable closed loop),
:mod:`~defic_arm.analysis` (metrics), :mod:`~defic_arm.paper` (the paper's experiments), :mod:`~defic_arm.viz`.
Sign conventions: :mod:`defic_arm.conventions`.
"""

from defic_arm.analysis import Summary, closed_loop_residual, summarize, workless_torque
from defic_arm.contact import CompliantContact
from defic_arm.surfaces import Plane
from defic_arm.controllers import CONTROLLERS, Controller, make_controller
from defic_arm.errors import (
    ConfigError,
    DeficArmError,
    RobotLoadError,
    SimulationDivergedError,
    TrajectoryFormatError,
    UnknownFrameError,
    UnknownRobotError,
)
from defic_arm.experiment import Experiment, build
from defic_arm.robot import Robot
from defic_arm.scenario import Scenario, shipped_scenario
from defic_arm.sensor import SensorSpec
from defic_arm.simulator import Disturbance, Simulator
from defic_arm.targets.force import ForceTarget
from defic_arm.trajectory import Trajectory

__version__ = "0.1.0"

__all__ = [
    "CONTROLLERS",
    "CompliantContact",
    "ConfigError",
    "Controller",
    "DeficArmError",
    "Disturbance",
    "Experiment",
    "ForceTarget",
    "Plane",
    "Robot",
    "RobotLoadError",
    "Scenario",
    "SensorSpec",
    "SimulationDivergedError",
    "Simulator",
    "Summary",
    "Trajectory",
    "TrajectoryFormatError",
    "UnknownFrameError",
    "UnknownRobotError",
    "build",
    "closed_loop_residual",
    "make_controller",
    "shipped_scenario",
    "summarize",
    "workless_torque",
]
