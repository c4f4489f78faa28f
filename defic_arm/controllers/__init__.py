"""The force laws, one per module, on the contract of :class:`~defic_arm.controllers.base.Controller`.

=============  =====================================================  ==========
name           law                                                    paper
=============  =====================================================  ==========
``fic``        force integral control                                 (2)
``fic_ad``     FIC with active damping ``K_V qd``                     (11)
``defic``      DEFIC, momentum ``"paper"`` or ``"exact"``              (4), (16)
``defic_aux``  DEFIC with the auxiliary input, gain ``K_I + 1/g^2``    (7)
``defic_ad``   DEFIC with active damping, joint or task space         (12)
``none``       zero torque (passive tests)
=============  =====================================================  ==========
"""

from __future__ import annotations

import inspect
from typing import Any

from defic_arm.controllers.base import Controller
from defic_arm.controllers.defic import DEFIC, INERTIA_MODELS, MOMENTUM_FORMS, DEFICAuxiliary
from defic_arm.controllers.defic_ad import DAMPING_SPACES, DEFICActiveDamping
from defic_arm.controllers.fic import FIC, FICActiveDamping
from defic_arm.controllers.motion import MotionGains
from defic_arm.controllers.none import NoControl
from defic_arm.errors import ConfigError, suggest
from defic_arm.robot import Robot
from defic_arm.targets.force import ForceTarget
from defic_arm.targets.task import Task

#: Constructor arguments that are not gains: the model, the task, the period, and what every law is built with.
_NOT_GAINS = frozenset({"self", "robot", "target", "dt", "motion", "torque_limit", "anti_windup"})

#: Every law by registry name.
CONTROLLERS: dict[str, type[Controller]] = {
    cls.name: cls for cls in (FIC, FICActiveDamping, DEFIC, DEFICAuxiliary, DEFICActiveDamping, NoControl)
}


def controller_parameters(name: str) -> dict[str, bool]:
    """The gain names that law ``name`` takes, each mapped to whether it is required."""
    cls = _lookup(name)
    params = inspect.signature(cls.__init__).parameters
    return {p: v.default is inspect.Parameter.empty for p, v in params.items() if p not in _NOT_GAINS}


def controls_motion(name: str) -> bool:
    """Whether law ``name`` enforces a task's motion subspace (the DEFIC family does; FIC and ``none`` do not)."""
    return "motion" in inspect.signature(_lookup(name).__init__).parameters


def make_controller(
    name: str,
    robot: Robot,
    target: ForceTarget | Task,
    dt: float,
    *,
    motion: MotionGains | None = None,
    torque_limit: Any = None,
    anti_windup: bool = True,
    **gains: Any,
) -> Controller:
    """Build law ``name`` on the nominal ``robot``; unknown or missing gains are reported with the valid ones.

    ``K_I`` is required by every law but ``none`` (which ignores it and all other gains). ``motion`` sets the
    target dynamics of a task's motion subspace for the laws that enforce one (:func:`controls_motion`);
    ``torque_limit`` and ``anti_windup`` are fixed in the law (:class:`~defic_arm.controllers.base.Controller`).
    """
    cls = _lookup(name)
    if cls is NoControl:
        return NoControl(robot, target, dt=dt, K_I=0.0)
    params = controller_parameters(name)
    unknown = sorted(set(gains) - set(params))
    if unknown:
        raise ConfigError(f"controller {name!r} takes no gain {unknown[0]!r}; its gains: {', '.join(params)}")
    missing = [p for p, required in params.items() if required and p not in gains]
    if missing:
        raise ConfigError(f"controller {name!r} needs {', '.join(missing)}; its gains: {', '.join(params)}")
    built = {"torque_limit": torque_limit, "anti_windup": anti_windup}
    if controls_motion(name):
        built["motion"] = motion
    return cls(robot, target, dt=dt, **built, **gains)


def _lookup(name: str) -> type[Controller]:
    if name not in CONTROLLERS:
        raise ConfigError(f"unknown controller {name!r}{suggest(name, CONTROLLERS)}; valid: {', '.join(CONTROLLERS)}")
    return CONTROLLERS[name]


__all__ = [
    "CONTROLLERS",
    "DAMPING_SPACES",
    "DEFIC",
    "FIC",
    "INERTIA_MODELS",
    "MOMENTUM_FORMS",
    "Controller",
    "DEFICActiveDamping",
    "DEFICAuxiliary",
    "FICActiveDamping",
    "MotionGains",
    "NoControl",
    "controller_parameters",
    "controls_motion",
    "make_controller",
]
