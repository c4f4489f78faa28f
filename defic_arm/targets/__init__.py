"""What the law aims at: the desired force (fixed or a profile in time), paths on a surface, and the task.

====================================  ====================================================================
:mod:`~defic_arm.targets.force`       :class:`ForceTarget`: a constant world force, wrench or joint torques
:mod:`~defic_arm.targets.profiles`    the desired normal force in time: constant, steps, ramp, sine, table
:mod:`~defic_arm.targets.paths`       paths in the tangent plane: line, circle, raster, waypoints
:mod:`~defic_arm.targets.task`        :class:`Task`: force along the normal, path, orientation, posture
====================================  ====================================================================
"""

from defic_arm.targets.force import ForceTarget
from defic_arm.targets.paths import Circle, Line, PathSpec, Raster, SpeedProfile, Waypoints
from defic_arm.targets.profiles import Constant, ForceProfile, Function, Ramp, Sine, Steps, Table
from defic_arm.targets.task import Task

__all__ = [
    "Circle",
    "Constant",
    "ForceProfile",
    "ForceTarget",
    "Function",
    "Line",
    "PathSpec",
    "Ramp",
    "Raster",
    "Sine",
    "SpeedProfile",
    "Steps",
    "Table",
    "Task",
    "Waypoints",
]
