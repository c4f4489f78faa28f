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
from defic_arm.controllers.defic import DEFIC, DEFICAuxiliary
from defic_arm.controllers.defic_ad import DEFICActiveDamping
from defic_arm.controllers.fic import FIC, FICActiveDamping
from defic_arm.controllers.none import NoControl
from defic_arm.errors import ConfigError, suggest
from defic_arm.robot import Robot
from defic_arm.target import ForceTarget

#: Every law by registry name.
CONTROLLERS: dict[str, type[Controller]] = {
    cls.name: cls for cls in (FIC, FICActiveDamping, DEFIC, DEFICAuxiliary, DEFICActiveDamping, NoControl)
}


def controller_parameters(name: str) -> dict[str, bool]:
    """The gain names that law ``name`` takes, each mapped to whether it is required."""
    cls = _lookup(name)
    params = inspect.signature(cls.__init__).parameters
    skip = {"self", "robot", "target", "dt"}
    return {p: v.default is inspect.Parameter.empty for p, v in params.items() if p not in skip}


def make_controller(name: str, robot: Robot, target: ForceTarget, dt: float, **gains: Any) -> Controller:
    """Build law ``name`` on the nominal ``robot``; unknown or missing gains are reported with the valid ones.

    ``K_I`` is required by every law but ``none`` (which ignores it and all other gains).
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
    return cls(robot, target, dt=dt, **gains)


def _lookup(name: str) -> type[Controller]:
    if name not in CONTROLLERS:
        raise ConfigError(f"unknown controller {name!r}{suggest(name, CONTROLLERS)}; valid: {', '.join(CONTROLLERS)}")
    return CONTROLLERS[name]


__all__ = [
    "CONTROLLERS",
    "DEFIC",
    "FIC",
    "Controller",
    "DEFICActiveDamping",
    "DEFICAuxiliary",
    "FICActiveDamping",
    "NoControl",
    "controller_parameters",
    "make_controller",
]
