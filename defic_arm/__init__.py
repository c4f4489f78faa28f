"""defic_arm: DEFIC force control (the D'Alembertian-force-Error based Force Integral Control) on Pinocchio robots.

The pieces, one concept per module: :mod:`~defic_arm.robot` (models), :mod:`~defic_arm.surfaces`,
:mod:`~defic_arm.contact`, :mod:`~defic_arm.targets` (force profiles, paths, the task),
:mod:`~defic_arm.controllers` (the laws and the motion's target dynamics), :mod:`~defic_arm.sensor`,
:mod:`~defic_arm.limits`, :mod:`~defic_arm.simulator`, :mod:`~defic_arm.trajectory` (the log),
:mod:`~defic_arm.scenario` and :mod:`~defic_arm.experiment` (TOML to a runnable closed loop),
:mod:`~defic_arm.analysis` and :mod:`~defic_arm.outcome` (metrics), :mod:`~defic_arm.paper` (the paper's
experiments), :mod:`~defic_arm.viz`. Sign conventions: :mod:`defic_arm.conventions`.
"""

from importlib.metadata import PackageNotFoundError, version

from defic_arm.analysis import Summary, closed_loop_residual, summarize, workless_torque
from defic_arm.contact import CompliantContact
from defic_arm.controllers import CONTROLLERS, Controller, MotionGains, make_controller
from defic_arm.errors import (
    ConfigError,
    DeficArmError,
    RobotLoadError,
    SimulationDivergedError,
    SimulationInterruptedError,
    TrajectoryFormatError,
    UnknownFrameError,
    UnknownRobotError,
)
from defic_arm.experiment import Experiment, build
from defic_arm.outcome import classify
from defic_arm.robot import Robot
from defic_arm.scenario import Scenario, load_scenario, shipped_scenario
from defic_arm.sensor import SensorSpec
from defic_arm.simulator import Disturbance, Simulator
from defic_arm.surfaces import Box, Cylinder, Mesh, Plane, Sphere, Surface
from defic_arm.targets import Circle, ForceTarget, Line, Raster, Sine, SpeedProfile, Steps, Table, Task, Waypoints
from defic_arm.trajectory import Trajectory

try:
    __version__ = version("defic_arm")
except PackageNotFoundError:  # pragma: no cover - run from a source tree that was never installed
    __version__ = "0+unknown"

__all__ = [
    "CONTROLLERS",
    "Box",
    "Circle",
    "CompliantContact",
    "ConfigError",
    "Controller",
    "Cylinder",
    "DeficArmError",
    "Disturbance",
    "Experiment",
    "ForceTarget",
    "Line",
    "Mesh",
    "MotionGains",
    "Plane",
    "Raster",
    "Robot",
    "RobotLoadError",
    "Scenario",
    "SensorSpec",
    "SimulationDivergedError",
    "SimulationInterruptedError",
    "Simulator",
    "Sine",
    "SpeedProfile",
    "Sphere",
    "Steps",
    "Summary",
    "Surface",
    "Table",
    "Task",
    "Trajectory",
    "TrajectoryFormatError",
    "UnknownFrameError",
    "UnknownRobotError",
    "Waypoints",
    "build",
    "classify",
    "closed_loop_residual",
    "load_scenario",
    "make_controller",
    "shipped_scenario",
    "summarize",
    "workless_torque",
]
