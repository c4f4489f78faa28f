"""Scenarios: a TOML file that says everything a run needs, ``--set section.key=value`` overrides, and building.

A scenario has these sections (every key but ``robot.name``/``robot.urdf`` has a default, listed in
:data:`SCHEMA`; paths are relative to the TOML file)::

    [robot]        name = "panda" | urdf = "rail_1dof.urdf", frame, locked_joints, q0, payload_mass, payload_com
                   (a point payload in the contact frame, carried by the plant and unknown to the controller)
    [surface]      enabled, point + normal | gap + direction, stiffness, restitution, friction, radius
    [task]         force (magnitude [N] pressing on the surface) | f_des (3, 6 or nv values)
    [controller]   name, K_I, and the law's own gains (K_V, momentum, gamma, b_hat, damping, null_damping,
                   inertia = "full" | "diagonal", coriolis)
    [nominal]      mass_scale: the controller's model is the plant's with scaled masses and inertias
    [simulation]   duration, control_dt, physics_dt, torque_limit ("none", "urdf" or nv values), max_speed
    [sensor]       noise_std, bias, cutoff_hz, delay, rate_hz, seed; the tool beyond it: tool_mass, tool_com,
                   gravity, compensate_tool, tool_mass_estimate, tool_com_estimate (defic_arm.sensor)
    [disturbance]  wrench (3 or 6 values at the contact frame), torque (nv values), joint friction viscous and
                   coulomb (scalar or nv values): plant only, unmeasured

The surface can be placed relative to the tool: ``gap`` [m] along the unit ``direction`` from the contact
frame at ``q0``, facing the tool (outward normal ``-direction``). ``task.force`` then gives
``f_des = force * normal`` (:mod:`defic_arm.conventions`).

``"auto"`` values: ``robot.q0`` and ``surface.direction`` follow :mod:`defic_arm.posture` (the reference
posture unless it is near a singularity; a table below the tool unless the arm cannot push down);
``simulation.physics_dt`` is the largest integer fraction of ``control_dt``, at most a fifth of it, that the
contact's stiffness allows (:meth:`CompliantContact.max_physics_dt`).
"""

from __future__ import annotations

import copy
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from defic_arm.errors import ConfigError, suggest

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

_REQUIRED = object()

#: Every section and key with its default (``None``: absent unless given).
SCHEMA: dict[str, dict[str, Any]] = {
    "name": {"": None},
    "description": {"": None},
    "robot": {
        "name": None,
        "urdf": None,
        "frame": None,
        "locked_joints": "auto",
        "q0": "auto",
        "payload_mass": 0.0,
        "payload_com": [0.0, 0.0, 0.0],
    },
    "surface": {
        "enabled": True,
        "point": None,
        "normal": None,
        "gap": 0.05,
        "direction": "auto",
        "stiffness": 1e5,
        "restitution": 0.5,
        "friction": 0.0,
        "radius": 0.0,
    },
    "task": {"force": 10.0, "f_des": None},
    "controller": {
        "name": "defic",
        "K_I": 50.0,
        "K_V": None,
        "momentum": None,
        "gamma": None,
        "b_hat": None,
        "damping": None,
        "null_damping": None,
        "inertia": None,
        "coriolis": None,
    },
    "nominal": {"mass_scale": 1.0},
    "simulation": {
        "duration": 2.0,
        "control_dt": 1e-3,
        "physics_dt": "auto",
        "torque_limit": "none",
        "anti_windup": True,
        "max_speed": 1e3,
    },
    "sensor": {
        "noise_std": 0.0,
        "bias": [0.0] * 6,
        "cutoff_hz": None,
        "delay": 0.0,
        "rate_hz": None,
        "seed": 0,
        "tool_mass": 0.0,
        "tool_com": [0.0, 0.0, 0.0],
        "gravity": [0.0, 0.0, -9.81],
        "compensate_tool": True,
        "tool_mass_estimate": None,
        "tool_com_estimate": None,
    },
    "disturbance": {"wrench": None, "torque": None, "viscous": 0.0, "coulomb": 0.0},
}
_TOP_LEVEL_VALUES = ("name", "description")

#: The law of :meth:`Scenario.for_robot`: DEFIC with active damping in joint space, ``B = diag(M_hat(q0)) / 50 ms``.
FOR_ROBOT_CONTROLLER: dict[str, Any] = {"name": "defic_ad", "K_I": 50.0, "damping": "joint", "b_hat": "auto"}


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: the merged settings and the folder its relative paths start from.

    Attributes:
        settings: Section -> key -> value, defaults filled in.
        base_dir: Folder of the TOML file (or the working folder).
    """

    settings: dict[str, Any]
    base_dir: Path

    @classmethod
    def from_file(cls, path: str | os.PathLike[str], overrides: list[str] | None = None) -> Scenario:
        """Read a TOML scenario and apply ``--set`` style overrides (``"controller.K_I=100"``)."""
        path = Path(path)
        if not path.is_file():
            raise ConfigError(f"scenario file not found: {str(path)!r}")
        try:
            raw = tomllib.loads(path.read_text())
        except tomllib.TOMLDecodeError as err:
            raise ConfigError(f"scenario {str(path)!r} is not valid TOML: {err}") from err
        return cls.from_dict(raw, base_dir=path.resolve().parent, overrides=overrides)

    @classmethod
    def from_dict(
        cls, raw: dict[str, Any], *, base_dir: str | os.PathLike[str] = ".", overrides: list[str] | None = None
    ) -> Scenario:
        """Validate a scenario given as nested dicts; unknown sections and keys are refused by name."""
        raw = copy.deepcopy(raw)
        for item in overrides or []:
            _apply_override(raw, item)
        settings: dict[str, Any] = {}
        for section, value in raw.items():
            if section not in SCHEMA:
                raise ConfigError(
                    f"unknown scenario section [{section}]{suggest(section, SCHEMA)}; valid: {', '.join(SCHEMA)}"
                )
            if section in _TOP_LEVEL_VALUES:
                continue
            if not isinstance(value, dict):
                raise ConfigError(f"scenario section [{section}] must be a table, got {value!r}")
            valid = SCHEMA[section]
            for key in value:
                if key not in valid:
                    raise ConfigError(
                        f"unknown key {section}.{key}{suggest(key, valid)}; "
                        f"valid keys of [{section}]: {', '.join(valid)}"
                    )
        for section, keys in SCHEMA.items():
            if section in _TOP_LEVEL_VALUES:
                settings[section] = raw.get(section)
                continue
            given = raw.get(section, {})
            settings[section] = {k: given.get(k, default) for k, default in keys.items()}
        robot = settings["robot"]
        if (robot["name"] is None) == (robot["urdf"] is None):
            raise ConfigError("[robot] needs exactly one of 'name' (example-robot-data) or 'urdf' (a path)")
        return cls(settings=settings, base_dir=Path(base_dir))

    @classmethod
    def for_robot(
        cls,
        robot: str,
        *,
        frame: str | None = None,
        force: float = 10.0,
        direction: list[float] | None = None,
        overrides: list[str] | None = None,
    ) -> Scenario:
        """A scenario for any arm with no file: push with ``force`` [N] on a surface 5 cm from the tool.

        The surface has Coulomb friction 0.3 and the law is :data:`FOR_ROBOT_CONTROLLER`, DEFIC with
        mass-proportional joint damping (12), which damps the approach, the tangent directions and the null
        space of redundant arms alike. Every other setting keeps its :data:`SCHEMA` default ("auto" posture,
        direction and physics step). ``robot`` is an example-robot-data name or a URDF path.
        """
        key = "urdf" if robot.lower().endswith(".urdf") or os.sep in robot else "name"
        raw: dict[str, Any] = {
            "name": Path(robot).stem,
            "robot": {key: robot},
            "task": {"force": force},
            "surface": {"friction": 0.3},
            "controller": dict(FOR_ROBOT_CONTROLLER),
        }
        if frame is not None:
            raw["robot"]["frame"] = frame
        if direction is not None:
            raw["surface"]["direction"] = list(direction)
        return cls.from_dict(raw, base_dir=Path.cwd(), overrides=overrides)

    def with_overrides(self, overrides: list[str]) -> Scenario:
        """A copy with ``section.key=value`` overrides applied (and validated)."""
        raw = {k: v for k, v in copy.deepcopy(self.settings).items() if v is not None}
        return Scenario.from_dict(raw, base_dir=self.base_dir, overrides=overrides)

    def section(self, name: str) -> dict[str, Any]:
        """The settings of one section."""
        return self.settings[name]

    @property
    def robot_spec(self) -> str:
        """The robot name, or the URDF path resolved against :attr:`base_dir`."""
        robot = self.settings["robot"]
        if robot["name"] is not None:
            return str(robot["name"])
        return str((self.base_dir / str(robot["urdf"])).resolve())

    def to_dict(self) -> dict[str, Any]:
        """The settings as plain data (what a trajectory's ``meta`` stores)."""
        return copy.deepcopy(self.settings)


def scenario_dir() -> Path:
    """The ``robots/`` folder of the source tree, which holds the shipped URDFs and scenarios."""
    here = Path(__file__).resolve().parent.parent / "robots"
    if not here.is_dir():
        raise ConfigError(
            f"the shipped scenarios are not found at {str(here)!r}: install defic_arm from its source tree "
            "(pip install -e .), or give a scenario file path"
        )
    return here


def shipped_scenario(name: str) -> Path:
    """Path of a scenario shipped in ``robots/`` (``"rail_1dof"``, ``"panda_wall"``), or ``name`` if it is a file."""
    if Path(name).is_file():
        return Path(name)
    folder = scenario_dir()
    names = sorted(p.stem for p in folder.glob("*.toml"))
    path = folder / f"{Path(name).stem}.toml"
    if not path.is_file():
        raise ConfigError(f"no scenario {name!r}{suggest(name, names)}: not a file, nor one of {', '.join(names)}")
    return path


def _apply_override(raw: dict[str, Any], item: str) -> None:
    """Apply one ``section.key=value``; the value is parsed as TOML (``1e-3``, ``[0, 0, 1]``, ``"paper"``)."""
    if "=" not in item or "." not in item.split("=", 1)[0]:
        raise ConfigError(f"--set takes section.key=value, got {item!r}")
    dotted, text = item.split("=", 1)
    section, key = (s.strip() for s in dotted.split(".", 1))
    if section not in SCHEMA or section in _TOP_LEVEL_VALUES:
        raise ConfigError(
            f"--set {item!r}: unknown section {section!r}{suggest(section, SCHEMA)}; valid: {', '.join(SCHEMA)}"
        )
    if key not in SCHEMA[section]:
        raise ConfigError(
            f"--set {item!r}: unknown key {key!r}{suggest(key, SCHEMA[section])}; valid keys of [{section}]: "
            f"{', '.join(SCHEMA[section])}"
        )
    try:
        value = tomllib.loads(f"v = {text.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = text.strip()  # a bare word: a string
    raw.setdefault(section, {})[key] = value


def controller_gains(scenario: Scenario) -> tuple[str, dict[str, Any]]:
    """The law's registry name and the gains the scenario gives it (keys left at ``None`` are dropped)."""
    ctrl = dict(scenario.section("controller"))
    name = str(ctrl.pop("name"))
    return name, {k: v for k, v in ctrl.items() if v is not None}


def as_array(name: str, value: Any) -> np.ndarray:
    """A scenario value as a float array, with the key named in the error."""
    try:
        return np.array(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{name} must be numbers, got {value!r}") from err


__all__ = ["SCHEMA", "Scenario", "as_array", "controller_gains", "scenario_dir", "shipped_scenario"]
