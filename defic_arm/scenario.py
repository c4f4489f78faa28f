"""Scenarios: a TOML file that says everything a run needs, as typed, frozen sections checked once.

A :class:`Scenario` is a set of frozen dataclasses, one per TOML section, each checking its own values when
it is made (``section.key`` is named in every error) and whose defaults are the API's own (the contact's
restitution is :class:`~defic_arm.contact.CompliantContact`'s, the sensor is
:class:`~defic_arm.sensor.SensorSpec` itself, the motion gains are
:class:`~defic_arm.controllers.motion.MotionGains`'). The sections::

    [robot]        name = "panda" | urdf = "rail_1dof.urdf", frame, locked_joints, q0, tip_radius,
                   payload_mass, payload_com (a point payload in the contact frame, carried by the plant only),
                   package_dirs (folders where a URDF's package:// meshes are found)
    [surface]      enabled, kind = "plane" | "sphere" | "cylinder" | "box" | "mesh", its shape (normal, radius,
                   axis, length, size, rpy, file, scale, up) and place (gap + direction from the tool at q0,
                   or point | center | position), stiffness, restitution, friction
    [task]         force [N] (constant) | profile (a table: kind = "steps" | "ramp" | "sine" | "table", ...) |
                   f_des (3, 6 or nv values: a fixed target), approach_speed, touch_threshold, dwell
    [path]         kind = "none" | "line" | "circle" | "raster" | "waypoints", its size, speed, accel_time, heading
    [motion]       enabled, orientation = "fixed" | "normal" | "free", tool_axis, posture, and the gains
                   (natural frequencies and damping ratios: defic_arm.controllers.motion)
    [controller]   name, K_I, and the law's own gains (K_V, momentum, gamma, b_hat, damping, inertia, coriolis)
    [nominal]      mass_scale (the controller's model is the plant's with scaled masses and inertias),
                   surface_offset (the controller's surface model is the true one moved by this [m])
    [simulation]   duration, control_dt, physics_dt, torque_limit ("none", "urdf" or nv values), anti_windup,
                   joint_stops, max_speed, max_steps, max_log_mb
    [sensor]       noise_std, bias, cutoff_hz, delay, rate_hz, seed; the tool beyond it: tool_mass, tool_com,
                   gravity, compensate_tool, tool_mass_estimate, tool_com_estimate (defic_arm.sensor)
    [disturbance]  wrench (3 or 6 values at the contact frame), torque (nv values), joint friction viscous and
                   coulomb (scalar or nv values): plant only, unmeasured

``--set section.key=value`` overrides take the same keys, their values parsed as TOML. Studies vary a
scenario with :meth:`Scenario.replace` (``scenario.replace(controller={"K_I": 80.0})``), which checks the new
values the same way.

Placement. With ``gap`` (the default), the surface is placed from the tool at ``q0``: its shape is made at
the origin, then moved so that the point it would first touch coming along ``direction`` (its support
point) lies ``gap + tip_radius`` from the contact frame along ``direction``. ``direction`` is ``"auto"``
(below the tool unless the arm cannot push down: :mod:`defic_arm.posture`), a vector, or, for a plane with a
given ``normal``, ``-normal``. Giving ``point`` (plane, cylinder), ``center`` (sphere, box) or ``position``
(mesh) places the surface absolutely instead. ``task.force`` then gives ``f_des = f(t) n`` along the local
normal (:mod:`defic_arm.conventions`).

``"auto"`` values: ``robot.q0`` and ``surface.direction`` follow :mod:`defic_arm.posture`;
``simulation.physics_dt`` is the largest integer fraction of ``control_dt``, at most a fifth of it, that the
contact's stiffness allows (:meth:`CompliantContact.max_physics_dt`).
"""

from __future__ import annotations

import copy
import dataclasses
import os
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, ClassVar

from defic_arm.contact import CompliantContact
from defic_arm.controllers.motion import MotionGains
from defic_arm.errors import ConfigError, suggest
from defic_arm.sensor import SensorSpec
from defic_arm.surfaces import SURFACES
from defic_arm.targets.paths import INTERPOLATIONS, PATHS
from defic_arm.targets.profiles import PROFILES
from defic_arm.targets.task import ORIENTATIONS
from defic_arm.validation import choice, finite_vector, flag, integer, positive

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

#: Deepest nesting of tables and arrays accepted in a scenario file (a scenario needs 3).
MAX_DEPTH = 16

#: Largest scenario file accepted [bytes].
MAX_FILE_BYTES = 4 * 1024 * 1024

_CONTACT_DEFAULTS = {f.name: f.default for f in fields(CompliantContact) if f.default is not dataclasses.MISSING}


def _vector(name: str, value: Any, size: int | tuple[int, ...]) -> tuple[float, ...] | None:
    return None if value is None else tuple(finite_vector(name, value, size).tolist())


def _optional(name: str, value: Any, *, allow_zero: bool = False) -> float | None:
    return None if value is None else positive(name, value, allow_zero=allow_zero)


def _string(name: str, value: Any) -> str | None:
    if value is None:
        return None
    if not isinstance(value, str) or not value:
        raise ConfigError(f"{name} must be a non-empty string, got {value!r}")
    return value


@dataclass(frozen=True)
class RobotSection:
    """``[robot]``: which robot, its contact frame, start and tool."""

    name: str | None = None
    urdf: str | None = None
    frame: str | None = None
    locked_joints: Any = "auto"
    q0: Any = "auto"
    tip_radius: float = 0.0
    payload_mass: float = 0.0
    payload_com: tuple[float, ...] = (0.0, 0.0, 0.0)
    package_dirs: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "name", _string("robot.name", self.name))
        object.__setattr__(self, "urdf", _string("robot.urdf", self.urdf))
        if (self.name is None) == (self.urdf is None):
            raise ConfigError("[robot] needs exactly one of 'name' (example-robot-data) or 'urdf' (a path)")
        object.__setattr__(self, "frame", _string("robot.frame", self.frame))
        lj = self.locked_joints
        if isinstance(lj, str):
            if lj != "auto":
                raise ConfigError(f'robot.locked_joints must be "auto" or a list of joint names, got {lj!r}')
        elif isinstance(lj, (list, tuple)) and all(isinstance(n, str) for n in lj):
            object.__setattr__(self, "locked_joints", tuple(lj))
        else:
            raise ConfigError(f'robot.locked_joints must be "auto" or a list of joint names, got {lj!r}')
        if not (isinstance(self.q0, str) and self.q0 == "auto"):
            if isinstance(self.q0, str):
                raise ConfigError(f'robot.q0 must be "auto" or a list of numbers, got {self.q0!r}')
            object.__setattr__(self, "q0", tuple(finite_vector("robot.q0", self.q0, len(self.q0)).tolist()))
        object.__setattr__(self, "tip_radius", positive("robot.tip_radius", self.tip_radius, allow_zero=True))
        object.__setattr__(self, "payload_mass", positive("robot.payload_mass", self.payload_mass, allow_zero=True))
        object.__setattr__(self, "payload_com", _vector("robot.payload_com", self.payload_com, 3))
        if self.payload_mass == 0.0 and any(self.payload_com):
            raise ConfigError(
                f"robot.payload_com={list(self.payload_com)} is given but robot.payload_mass is 0: "
                "a payload's centre needs a mass"
            )
        dirs = self.package_dirs
        if isinstance(dirs, str) or not all(isinstance(d, str) for d in dirs):
            raise ConfigError(f"robot.package_dirs must be a list of folder paths, got {dirs!r}")
        object.__setattr__(self, "package_dirs", tuple(dirs))


SURFACE_KINDS = tuple(SURFACES)


@dataclass(frozen=True)
class SurfaceSection:
    """``[surface]``: the surface's kind, shape, place and contact (module docstring: placement)."""

    enabled: bool = True
    kind: str = "plane"
    gap: float = 0.05
    direction: Any = "auto"
    point: tuple[float, ...] | None = None
    normal: tuple[float, ...] | None = None
    center: tuple[float, ...] | None = None
    position: tuple[float, ...] | None = None
    radius: float | None = None
    axis: tuple[float, ...] | None = None
    length: float = 1.0
    size: tuple[float, ...] | None = None
    rpy: tuple[float, ...] = (0.0, 0.0, 0.0)
    file: str | None = None
    scale: float = 1.0
    up: tuple[float, ...] | None = None
    stiffness: float = _CONTACT_DEFAULTS["stiffness"]
    restitution: float = _CONTACT_DEFAULTS["restitution"]
    friction: float = _CONTACT_DEFAULTS["friction"]

    #: The shape keys each kind takes (placement keys aside).
    SHAPE_KEYS: ClassVar[dict[str, tuple[str, ...]]] = {
        "plane": ("normal", "point"),
        "sphere": ("radius", "center"),
        "cylinder": ("radius", "axis", "length", "point"),
        "box": ("size", "rpy", "center"),
        "mesh": ("file", "scale", "rpy", "up", "position"),
    }

    def __post_init__(self) -> None:
        object.__setattr__(self, "enabled", flag("surface.enabled", self.enabled))
        object.__setattr__(self, "kind", choice("surface.kind", self.kind, SURFACE_KINDS))
        object.__setattr__(self, "gap", positive("surface.gap", self.gap, allow_zero=True))
        if not (isinstance(self.direction, str) and self.direction == "auto"):
            if isinstance(self.direction, str):
                raise ConfigError(f'surface.direction must be "auto" or 3 numbers, got {self.direction!r}')
            object.__setattr__(self, "direction", _vector("surface.direction", self.direction, 3))
        for key in ("point", "normal", "center", "position", "axis", "size", "up"):
            object.__setattr__(self, key, _vector(f"surface.{key}", getattr(self, key), 3))
        object.__setattr__(self, "rpy", _vector("surface.rpy", self.rpy, 3))
        object.__setattr__(self, "radius", _optional("surface.radius", self.radius))
        object.__setattr__(self, "length", positive("surface.length", self.length))
        object.__setattr__(self, "scale", positive("surface.scale", self.scale))
        object.__setattr__(self, "file", _string("surface.file", self.file))
        object.__setattr__(self, "stiffness", positive("surface.stiffness", self.stiffness))
        object.__setattr__(self, "restitution", positive("surface.restitution", self.restitution))
        object.__setattr__(self, "friction", positive("surface.friction", self.friction, allow_zero=True))
        defaults = {f.name: f.default for f in fields(self)}
        own = set(self.SHAPE_KEYS[self.kind])
        foreign = [
            k for keys in self.SHAPE_KEYS.values() for k in keys if k not in own and getattr(self, k) != defaults[k]
        ]
        if foreign:
            raise ConfigError(
                f"surface.{foreign[0]} does not apply to a {self.kind}; a {self.kind} takes "
                f"{', '.join(self.SHAPE_KEYS[self.kind])} (and gap, direction, stiffness, restitution, friction)"
            )
        if self.kind in ("sphere", "cylinder") and self.radius is None:
            raise ConfigError(f"a {self.kind} surface needs surface.radius [m]")
        if self.kind == "cylinder" and self.axis is None:
            raise ConfigError("a cylinder surface needs surface.axis (3 numbers)")
        if self.kind == "box" and self.size is None:
            raise ConfigError("a box surface needs surface.size (3 edge lengths [m])")
        if self.kind == "mesh" and self.file is None:
            raise ConfigError("a mesh surface needs surface.file (an STL, OBJ, ... path)")
        if self.kind == "plane" and (self.point is None) != (self.normal is None) and self.point is not None:
            raise ConfigError("a plane placed by surface.point also needs surface.normal")

    @property
    def absolute(self) -> bool:
        """Whether the surface is placed absolutely (point, center or position given) rather than by ``gap``."""
        return any(getattr(self, k) is not None for k in ("point", "center", "position"))


@dataclass(frozen=True)
class TaskSection:
    """``[task]``: the desired force (constant, profile or fixed vector), the approach and the touch."""

    force: float | None = 10.0
    profile: Mapping[str, Any] | None = None
    f_des: tuple[float, ...] | None = None
    approach_speed: Any = None
    touch_threshold: float = 0.5
    dwell: float = 0.5

    def __post_init__(self) -> None:
        if self.f_des is not None:
            object.__setattr__(self, "f_des", tuple(finite_vector("task.f_des", self.f_des, len(self.f_des)).tolist()))
        if self.profile is not None:
            if not isinstance(self.profile, Mapping) or "kind" not in self.profile:
                raise ConfigError(
                    f"task.profile must be a table with a kind ({', '.join(k for k in PROFILES if k != 'function')}),"
                    f" got {self.profile!r}"
                )
            kind = self.profile["kind"]
            valid = tuple(k for k in PROFILES if k != "function")
            choice("task.profile.kind", kind, valid)
            object.__setattr__(self, "profile", dict(self.profile))
        if self.force is not None:
            object.__setattr__(self, "force", positive("task.force", self.force))
        if isinstance(self.approach_speed, str) and self.approach_speed == "none":
            object.__setattr__(self, "approach_speed", None)  # TOML has no null: "none" is the paper's free approach
        elif not (isinstance(self.approach_speed, str) and self.approach_speed == "auto"):
            object.__setattr__(self, "approach_speed", _optional("task.approach_speed", self.approach_speed))
        object.__setattr__(self, "touch_threshold", positive("task.touch_threshold", self.touch_threshold))
        object.__setattr__(self, "dwell", positive("task.dwell", self.dwell, allow_zero=True))


PATH_KINDS = ("none", *PATHS)


@dataclass(frozen=True)
class PathSection:
    """``[path]``: the path in the tangent plane at the touch point, and its speed profile."""

    kind: str = "none"
    length: float | None = None
    radius: float | None = None
    turns: float = 1.0
    width: float | None = None
    spacing: float | None = None
    lines: int | None = None
    points: Any = None
    file: str | None = None
    interpolation: str = "linear"
    speed: float = 0.05
    accel_time: float = 0.5
    heading: tuple[float, ...] | None = None

    KEYS: ClassVar[dict[str, tuple[str, ...]]] = {
        "line": ("length",),
        "circle": ("radius", "turns"),
        "raster": ("width", "spacing", "lines"),
        "waypoints": ("points", "file", "interpolation"),
    }

    def __post_init__(self) -> None:
        object.__setattr__(self, "kind", choice("path.kind", self.kind, PATH_KINDS))
        for key in ("length", "radius", "width", "spacing"):
            object.__setattr__(self, key, _optional(f"path.{key}", getattr(self, key)))
        object.__setattr__(self, "turns", positive("path.turns", self.turns))
        if self.lines is not None:
            object.__setattr__(self, "lines", integer("path.lines", self.lines))
        object.__setattr__(self, "file", _string("path.file", self.file))
        object.__setattr__(self, "interpolation", choice("path.interpolation", self.interpolation, INTERPOLATIONS))
        object.__setattr__(self, "speed", positive("path.speed", self.speed))
        object.__setattr__(self, "accel_time", positive("path.accel_time", self.accel_time))
        object.__setattr__(self, "heading", _vector("path.heading", self.heading, 3))
        if self.points is not None:
            if not isinstance(self.points, (list, tuple)) or not all(isinstance(p, (list, tuple)) for p in self.points):
                raise ConfigError(f"path.points must be a list of [u, v] or [x, y, z] rows [m], got {self.points!r}")
            object.__setattr__(self, "points", tuple(tuple(p) for p in self.points))
        if self.kind == "none":
            return
        defaults = {f.name: f.default for f in fields(self)}
        own = set(self.KEYS[self.kind])
        foreign = [k for keys in self.KEYS.values() for k in keys if k not in own and getattr(self, k) != defaults[k]]
        if foreign:
            raise ConfigError(
                f"path.{foreign[0]} does not apply to a {self.kind}; it takes {', '.join(self.KEYS[self.kind])}"
            )
        required = {"line": ("length",), "circle": ("radius",), "raster": ("width", "spacing", "lines")}
        for key in required.get(self.kind, ()):
            if getattr(self, key) is None:
                raise ConfigError(f"a {self.kind} path needs path.{key}")
        if self.kind == "waypoints" and (self.points is None) == (self.file is None):
            raise ConfigError("a waypoints path needs exactly one of path.points (a table) or path.file (a CSV)")


_GAIN_DEFAULTS: dict[str, float] = {f.name: float(f.default) for f in fields(MotionGains)}  # type: ignore[arg-type]


@dataclass(frozen=True)
class MotionSection:
    """``[motion]``: whether and how the motion subspace is held, and its target dynamics' gains."""

    enabled: bool = True
    orientation: str = "fixed"
    tool_axis: tuple[float, ...] | None = None
    posture: bool = True
    align_time: float = 1.0
    translation_frequency: float = _GAIN_DEFAULTS["translation_frequency"]
    translation_damping: float = _GAIN_DEFAULTS["translation_damping"]
    translation_integral: float = _GAIN_DEFAULTS["translation_integral"]
    rotation_frequency: float = _GAIN_DEFAULTS["rotation_frequency"]
    rotation_damping: float = _GAIN_DEFAULTS["rotation_damping"]
    posture_frequency: float = _GAIN_DEFAULTS["posture_frequency"]
    posture_damping: float = _GAIN_DEFAULTS["posture_damping"]
    max_acceleration: float = _GAIN_DEFAULTS["max_acceleration"]
    max_angular_acceleration: float = _GAIN_DEFAULTS["max_angular_acceleration"]

    def __post_init__(self) -> None:
        object.__setattr__(self, "enabled", flag("motion.enabled", self.enabled))
        object.__setattr__(self, "orientation", choice("motion.orientation", self.orientation, ORIENTATIONS))
        object.__setattr__(self, "tool_axis", _vector("motion.tool_axis", self.tool_axis, 3))
        object.__setattr__(self, "posture", flag("motion.posture", self.posture))
        object.__setattr__(self, "align_time", positive("motion.align_time", self.align_time))
        for name in _GAIN_DEFAULTS:
            object.__setattr__(self, name, positive(f"motion.{name}", getattr(self, name), allow_zero=True))

    @property
    def gains(self) -> MotionGains:
        """The gains as :class:`~defic_arm.controllers.motion.MotionGains`."""
        return MotionGains(**{name: getattr(self, name) for name in _GAIN_DEFAULTS})


@dataclass(frozen=True)
class ControllerSection:
    """``[controller]``: the law and the gains of every law it may be switched to (``None``: the law's default)."""

    name: str = "defic"
    K_I: float = 50.0
    K_V: Any = None
    momentum: str | None = None
    gamma: float | None = None
    b_hat: Any = None
    damping: str | None = None
    inertia: str | None = None
    coriolis: bool | None = None

    def __post_init__(self) -> None:
        from defic_arm.controllers import CONTROLLERS, DAMPING_SPACES, INERTIA_MODELS, MOMENTUM_FORMS

        object.__setattr__(self, "name", choice("controller.name", self.name, tuple(CONTROLLERS)))
        object.__setattr__(self, "K_I", positive("controller.K_I", self.K_I, allow_zero=True))
        if self.K_V is not None:
            _gain("controller.K_V", self.K_V)
        if self.momentum is not None:
            choice("controller.momentum", self.momentum, MOMENTUM_FORMS)
        object.__setattr__(self, "gamma", _optional("controller.gamma", self.gamma))
        if self.b_hat is not None and not (isinstance(self.b_hat, str) and self.b_hat == "auto"):
            _gain("controller.b_hat", self.b_hat)
        if self.damping is not None:
            choice("controller.damping", self.damping, DAMPING_SPACES)
        if self.inertia is not None:
            choice("controller.inertia", self.inertia, INERTIA_MODELS)
        if self.coriolis is not None:
            flag("controller.coriolis", self.coriolis)

    def gains_for(self, law: str) -> dict[str, Any]:
        """The gains of this section that law ``law`` takes (those left at ``None`` are dropped)."""
        from defic_arm.controllers import controller_parameters

        accepted = controller_parameters(law)
        values = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "name"}
        return {k: v for k, v in values.items() if v is not None and k in accepted}


def _gain(name: str, value: Any) -> None:
    """A gain: a number >= 0, or a flat or nested list of numbers (its size is checked when the law is built)."""
    if isinstance(value, (list, tuple)):
        flat = [x for row in value for x in (row if isinstance(row, (list, tuple)) else [row])]
        finite_vector(name, flat, len(flat))
    else:
        positive(name, value, allow_zero=True)


@dataclass(frozen=True)
class NominalSection:
    """``[nominal]``: how the controller's model differs from the plant."""

    mass_scale: float = 1.0
    surface_offset: tuple[float, ...] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "mass_scale", positive("nominal.mass_scale", self.mass_scale))
        object.__setattr__(self, "surface_offset", _vector("nominal.surface_offset", self.surface_offset, 3))


@dataclass(frozen=True)
class SimulationSection:
    """``[simulation]``: time, steps, limits, and the bounds on a run's cost."""

    duration: float = 2.0
    control_dt: float = 1e-3
    physics_dt: Any = "auto"
    torque_limit: Any = "urdf"
    anti_windup: bool = True
    joint_stops: bool = True
    max_speed: float = 1e3
    max_steps: float = 2e7
    max_log_mb: float = 2048.0
    engine: str = "auto"  # "auto" | "python" | "compiled": the loop's implementation (defic_arm.native)

    def __post_init__(self) -> None:
        object.__setattr__(self, "engine", choice("simulation.engine", self.engine, ("auto", "python", "compiled")))
        object.__setattr__(self, "duration", positive("simulation.duration", self.duration))
        object.__setattr__(self, "control_dt", positive("simulation.control_dt", self.control_dt))
        if not (isinstance(self.physics_dt, str) and self.physics_dt == "auto"):
            if isinstance(self.physics_dt, str):
                raise ConfigError(f'simulation.physics_dt must be "auto" or a step [s], got {self.physics_dt!r}')
            object.__setattr__(self, "physics_dt", positive("simulation.physics_dt", self.physics_dt))
        tl = self.torque_limit
        if isinstance(tl, str):
            choice("simulation.torque_limit", tl, ("none", "urdf"))
        elif isinstance(tl, (list, tuple)):
            arr = finite_vector("simulation.torque_limit", tl, len(tl))
            if not (arr > 0).all():
                raise ConfigError(f"simulation.torque_limit must hold values > 0 [N m], got {arr.tolist()!r}")
            object.__setattr__(self, "torque_limit", tuple(arr.tolist()))
        else:  # one limit for every joint
            object.__setattr__(self, "torque_limit", positive("simulation.torque_limit", tl))
        object.__setattr__(self, "anti_windup", flag("simulation.anti_windup", self.anti_windup))
        object.__setattr__(self, "joint_stops", flag("simulation.joint_stops", self.joint_stops))
        object.__setattr__(self, "max_speed", positive("simulation.max_speed", self.max_speed))
        object.__setattr__(self, "max_steps", positive("simulation.max_steps", self.max_steps))
        object.__setattr__(self, "max_log_mb", positive("simulation.max_log_mb", self.max_log_mb))


@dataclass(frozen=True)
class DisturbanceSection:
    """``[disturbance]``: unmeasured plant inputs (sizes against nv are checked when the scenario is built)."""

    wrench: tuple[float, ...] | None = None
    torque: tuple[float, ...] | None = None
    viscous: Any = 0.0
    coulomb: Any = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "wrench", _vector("disturbance.wrench", self.wrench, (3, 6)))
        if self.torque is not None:
            object.__setattr__(self, "torque", _vector("disturbance.torque", self.torque, len(self.torque)))
        for key in ("viscous", "coulomb"):
            value = getattr(self, key)
            if isinstance(value, (list, tuple)):
                arr = finite_vector(f"disturbance.{key}", value, len(value))
                if (arr < 0).any():
                    raise ConfigError(f"disturbance.{key} must be >= 0, got {arr.tolist()!r}")
                object.__setattr__(self, key, tuple(arr.tolist()))
            else:
                object.__setattr__(self, key, positive(f"disturbance.{key}", value, allow_zero=True))


#: Every section: its TOML name and its type.
SECTIONS: dict[str, type] = {
    "robot": RobotSection,
    "surface": SurfaceSection,
    "task": TaskSection,
    "path": PathSection,
    "motion": MotionSection,
    "controller": ControllerSection,
    "nominal": NominalSection,
    "simulation": SimulationSection,
    "sensor": SensorSpec,
    "disturbance": DisturbanceSection,
}
_TOP_LEVEL_VALUES = ("name", "description")

#: Every section and key with its default (``None``: absent unless given); the schema the CLI and docs list.
SCHEMA: dict[str, dict[str, Any]] = {
    name: {f.name: f.default if f.default is not dataclasses.MISSING else None for f in fields(cls)}
    for name, cls in SECTIONS.items()
}

#: The law of :meth:`Scenario.for_robot`: DEFIC (16), its motion subspace held (the touch point, the tool's
#: orientation, a redundant arm's posture) and its approach damped to an ``"auto"`` speed.
FOR_ROBOT_CONTROLLER: dict[str, Any] = {"name": "defic", "K_I": 50.0}

#: How :meth:`Scenario.for_robot` starts pressing: the force rises over this time [s] (no torque jump at the start).
FOR_ROBOT_RAMP = 0.3

#: How long :meth:`Scenario.for_robot` runs [s]: the approach, the touch and the arm at rest.
FOR_ROBOT_DURATION = 3.0


@dataclass(frozen=True)
class Scenario:
    """A checked scenario: one frozen section per TOML table, and the folder its relative paths start from."""

    robot: RobotSection
    surface: SurfaceSection = field(default_factory=SurfaceSection)
    task: TaskSection = field(default_factory=TaskSection)
    path: PathSection = field(default_factory=PathSection)
    motion: MotionSection = field(default_factory=MotionSection)
    controller: ControllerSection = field(default_factory=ControllerSection)
    nominal: NominalSection = field(default_factory=NominalSection)
    simulation: SimulationSection = field(default_factory=SimulationSection)
    sensor: SensorSpec = field(default_factory=SensorSpec)
    disturbance: DisturbanceSection = field(default_factory=DisturbanceSection)
    name: str = ""
    description: str = ""
    base_dir: Path = field(default_factory=Path.cwd)

    @classmethod
    def from_file(cls, path: str | os.PathLike[str], overrides: list[str] | None = None) -> Scenario:
        """Read a TOML scenario and apply ``--set`` style overrides (``"controller.K_I=100"``).

        Raises:
            ConfigError: A missing, unreadable (binary, not UTF-8), malformed or too deeply nested file, or any
                bad value, named.
        """
        path = Path(path)
        if not path.is_file():
            raise ConfigError(f"scenario file not found: {str(path)!r}")
        try:
            data = path.read_bytes()
        except OSError as err:
            raise ConfigError(f"cannot read the scenario {str(path)!r}: {err.strerror or err}") from err
        if len(data) > MAX_FILE_BYTES:
            raise ConfigError(f"scenario {str(path)!r} is {len(data)} bytes: not a scenario (at most {MAX_FILE_BYTES})")
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError as err:
            raise ConfigError(
                f"scenario {str(path)!r} is not UTF-8 text (TOML files are): byte {err.start} is {data[err.start]:#04x}"
            ) from err
        if "\x00" in text:
            raise ConfigError(f"scenario {str(path)!r} holds NUL bytes: it is not a TOML text file")
        raw = _parse_toml(text, repr(str(path)))
        return cls.from_dict(raw, base_dir=path.resolve().parent, overrides=overrides)

    @classmethod
    def from_dict(
        cls, raw: Mapping[str, Any], *, base_dir: str | os.PathLike[str] = ".", overrides: list[str] | None = None
    ) -> Scenario:
        """Check a scenario given as nested dicts; unknown sections and keys are refused by name."""
        if not isinstance(raw, Mapping):
            raise ConfigError(f"a scenario is a table of sections, got {type(raw).__name__}")
        table: dict[str, Any] = copy.deepcopy(dict(raw))
        for item in overrides or []:
            _apply_override(table, item)
        raw = table
        for key in _TOP_LEVEL_VALUES:
            if key in raw and not isinstance(raw[key], str):
                raise ConfigError(f'the scenario\'s {key} must be a string (name = "..." at the top), got {raw[key]!r}')
        sections: dict[str, Any] = {}
        for section, value in raw.items():
            if section in _TOP_LEVEL_VALUES:
                continue
            if section not in SECTIONS:
                raise ConfigError(
                    f"unknown scenario section [{section}]{suggest(section, SECTIONS)}; valid: {', '.join(SECTIONS)}"
                )
            if not isinstance(value, Mapping):
                raise ConfigError(f"scenario section [{section}] must be a table, got {value!r}")
            sections[section] = _make_section(section, value)
        if "robot" not in sections:
            raise ConfigError("the scenario has no [robot] section: give robot.name or robot.urdf")
        return cls(
            **sections,
            name=str(raw.get("name") or ""),
            description=str(raw.get("description") or ""),
            base_dir=Path(base_dir),
        )

    @classmethod
    def for_robot(
        cls,
        robot: str,
        *,
        frame: str | None = None,
        force: float = 10.0,
        direction: list[float] | None = None,
        package_dirs: list[str] | None = None,
        overrides: list[str] | None = None,
    ) -> Scenario:
        """A scenario for any arm with no file: push with ``force`` [N] on a table 5 cm from the tool.

        The table has Coulomb friction 0.3 and the law is :data:`FOR_ROBOT_CONTROLLER`: DEFIC whose motion
        subspace holds the touch point, the tool's orientation and a redundant arm's posture
        (:mod:`defic_arm.controllers.motion`), approaching at an ``"auto"`` speed within the joints' velocity
        limits; the force rises over :data:`FOR_ROBOT_RAMP`. Every other setting keeps its default ("auto"
        posture, direction and physics step). ``robot`` is an example-robot-data name or a URDF path, whose
        ``package://`` meshes are looked up in ``package_dirs`` (then ``ROS_PACKAGE_PATH``).
        """
        force = positive("for_robot's force", force)
        key = "urdf" if robot.lower().endswith(".urdf") or os.sep in robot else "name"
        ramp = {"kind": "ramp", "start": 0.0, "end": force, "t0": 0.0, "t1": FOR_ROBOT_RAMP}
        raw: dict[str, Any] = {
            "name": Path(robot).stem,
            "robot": {key: robot},
            "task": {"force": None, "profile": ramp, "approach_speed": "auto"},
            "surface": {"friction": 0.3},
            "controller": dict(FOR_ROBOT_CONTROLLER),
            "simulation": {"duration": FOR_ROBOT_DURATION},
        }
        if frame is not None:
            raw["robot"]["frame"] = frame
        if direction is not None:
            raw["surface"]["direction"] = list(direction)
        if package_dirs:
            raw["robot"]["package_dirs"] = [str(Path(d).resolve()) for d in package_dirs]
        return cls.from_dict(raw, base_dir=Path.cwd(), overrides=overrides)

    def replace(self, **changes: Mapping[str, Any]) -> Scenario:
        """A copy with some values changed, by section: ``replace(controller={"K_I": 80.0})``; checked as given."""
        updated: dict[str, Any] = {}
        for section, values in changes.items():
            if section not in SECTIONS:
                raise ConfigError(f"unknown scenario section {section!r}{suggest(section, SECTIONS)}")
            current = getattr(self, section)
            valid = {f.name for f in fields(current)}
            for key in values:
                if key not in valid:
                    raise ConfigError(
                        f"unknown key {section}.{key}{suggest(key, valid)}; valid keys of [{section}]: "
                        f"{', '.join(sorted(valid))}"
                    )
            updated[section] = dataclasses.replace(current, **_lists_to_tuples(dict(values)))
        return dataclasses.replace(self, **updated)

    def with_overrides(self, overrides: list[str]) -> Scenario:
        """A copy with ``section.key=value`` overrides applied (and checked)."""
        changes: dict[str, dict[str, Any]] = {}
        for item in overrides:
            section, key, value = _parse_override(item)
            changes.setdefault(section, {})[key] = value
        return self.replace(**changes)

    @property
    def robot_spec(self) -> str:
        """The robot name, or the URDF path resolved against :attr:`base_dir`."""
        if self.robot.name is not None:
            return self.robot.name
        return str((self.base_dir / str(self.robot.urdf)).resolve())

    def resolve(self, relative: str) -> Path:
        """A path of the scenario (a mesh, a CSV) resolved against :attr:`base_dir`."""
        return (self.base_dir / relative).resolve()

    def to_dict(self) -> dict[str, Any]:
        """The settings as plain data (what a trajectory's ``meta`` and ``summary.json`` store)."""
        out: dict[str, Any] = {"name": self.name, "description": self.description}
        for section in SECTIONS:
            out[section] = _plain(dataclasses.asdict(getattr(self, section)))
        return out


def _make_section(section: str, table: Mapping[str, Any]) -> Any:
    cls = SECTIONS[section]
    valid = [f.name for f in fields(cls)]
    for key in table:
        if key not in valid:
            raise ConfigError(
                f"unknown key {section}.{key}{suggest(key, valid)}; valid keys of [{section}]: {', '.join(valid)}"
            )
    try:
        return cls(**_lists_to_tuples(dict(table)))
    except TypeError as err:  # a value of a type no check foresaw
        raise ConfigError(f"[{section}]: {err}") from err


def _lists_to_tuples(values: dict[str, Any]) -> dict[str, Any]:
    """TOML arrays as tuples (the sections are frozen); nested tables are kept as they are."""
    return {k: tuple(v) if isinstance(v, list) else v for k, v in values.items()}


def _plain(obj: Any) -> Any:
    if isinstance(obj, tuple):
        return [_plain(v) for v in obj]
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, Path):
        return str(obj)
    return obj


def _depth(obj: Any, limit: int) -> int:
    """Nesting depth of tables and arrays, stopping at ``limit``."""
    stack = [(obj, 1)]
    deepest = 0
    while stack:
        value, d = stack.pop()
        if d > limit:
            return d
        deepest = max(deepest, d)
        if isinstance(value, dict):
            stack.extend((v, d + 1) for v in value.values())
        elif isinstance(value, list):
            stack.extend((v, d + 1) for v in value)
    return deepest


def _parse_toml(text: str, where: str) -> dict[str, Any]:
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"scenario {where} is not valid TOML: {err}") from err
    except RecursionError as err:  # the parser recurses on nested arrays and inline tables
        raise ConfigError(f"scenario {where} nests arrays or tables too deeply (a scenario needs 3 levels)") from err
    if _depth(raw, MAX_DEPTH) > MAX_DEPTH:
        raise ConfigError(f"scenario {where} nests arrays or tables more than {MAX_DEPTH} deep")
    return raw


def _parse_override(item: str) -> tuple[str, str, Any]:
    """``section.key=value`` as ``(section, key, value)``; the value parsed as TOML (a bare word is a string)."""
    if not isinstance(item, str) or "=" not in item or "." not in item.split("=", 1)[0]:
        raise ConfigError(f"--set takes section.key=value, got {item!r}")
    dotted, text = item.split("=", 1)
    section, key = (s.strip() for s in dotted.split(".", 1))
    if section not in SECTIONS:
        hint = " (name and description are top-level values, not sections)" if section in _TOP_LEVEL_VALUES else ""
        raise ConfigError(
            f"--set {item!r}: unknown section {section!r}{suggest(section, SECTIONS)}{hint}; "
            f"valid: {', '.join(SECTIONS)}"
        )
    if key not in SCHEMA[section]:
        raise ConfigError(
            f"--set {item!r}: unknown key {key!r}{suggest(key, SCHEMA[section])}; valid keys of [{section}]: "
            f"{', '.join(SCHEMA[section])}"
        )
    try:
        value = _parse_toml(f"v = {text.strip()}", f"--set {item!r}")["v"]
    except ConfigError:
        value = text.strip()  # a bare word: a string
    return section, key, value


def _apply_override(raw: dict[str, Any], item: str) -> None:
    section, key, value = _parse_override(item)
    table = raw.setdefault(section, {})
    if not isinstance(table, dict):
        raise ConfigError(f"scenario section [{section}] must be a table, got {table!r}")
    table[key] = value


def scenario_dir() -> Path:
    """The folder of the shipped URDFs and scenarios: ``defic_arm/robots`` in a wheel, ``robots/`` in a checkout."""
    here = Path(__file__).resolve().parent
    for folder in (here / "robots", here.parent / "robots"):
        if folder.is_dir() and any(folder.glob("*.toml")):
            return folder
    raise ConfigError(
        f"the shipped scenarios are not found beside {str(here)!r}: this installation of defic_arm is incomplete "
        "(reinstall it), or give a scenario file path"
    )


def shipped_scenarios() -> list[str]:
    """The names of the shipped scenarios."""
    return sorted(p.stem for p in scenario_dir().glob("*.toml"))


def shipped_scenario(name: str) -> Path:
    """Path of a scenario shipped in ``robots/`` (``"rail_1dof"``, ``"panda_wall"``), or ``name`` if it is a file."""
    if Path(name).is_file():
        return Path(name)
    folder = scenario_dir()
    names = shipped_scenarios()
    path = folder / f"{Path(name).stem}.toml"
    if not path.is_file():
        raise ConfigError(f"no scenario {name!r}{suggest(name, names)}: not a file, nor one of {', '.join(names)}")
    return path


def load_scenario(name_or_path: str | os.PathLike[str], overrides: list[str] | None = None) -> Scenario:
    """A shipped scenario by name, or a scenario file, with ``--set`` style overrides."""
    return Scenario.from_file(shipped_scenario(os.fspath(name_or_path)), overrides)


__all__ = [
    "SCHEMA",
    "SECTIONS",
    "ControllerSection",
    "DisturbanceSection",
    "MotionSection",
    "NominalSection",
    "PathSection",
    "RobotSection",
    "Scenario",
    "SimulationSection",
    "SurfaceSection",
    "TaskSection",
    "load_scenario",
    "scenario_dir",
    "shipped_scenario",
    "shipped_scenarios",
]
