"""The package's exception tree.

Every error that the package raises on purpose derives from :class:`DeficArmError`, so a caller can catch
them all in one ``except``. Messages name the bad value and, where there is a finite set of valid ones, list
them.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from typing import Any


class DeficArmError(Exception):
    """Base class of every error raised by defic_arm."""


class ConfigError(DeficArmError, ValueError):
    """A parameter, gain, step or scenario entry is invalid; raised before any simulation work."""


class RobotLoadError(DeficArmError):
    """A robot could not be loaded: unknown name, missing or malformed URDF, unsupported structure."""


class UnknownRobotError(RobotLoadError, KeyError):
    """A robot name that example-robot-data does not know."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])


class UnknownFrameError(DeficArmError, KeyError):
    """A frame or joint name that the model does not have."""

    def __str__(self) -> str:
        return str(self.args[0])


class TrajectoryFormatError(DeficArmError):
    """A file is not a defic_arm trajectory, or was written by an incompatible version."""


class SimulationDivergedError(DeficArmError):
    """The simulation produced non-finite or runaway values.

    Attributes:
        time: Simulated time [s] at which the divergence was detected.
        step: Control step index at which it was detected.
        trajectory: The trajectory logged up to (not including) the bad step.
    """

    def __init__(self, message: str, time: float, step: int, trajectory: Any) -> None:
        super().__init__(message)
        self.time = time
        self.step = step
        self.trajectory = trajectory


class SimulationInterruptedError(DeficArmError):
    """The run was interrupted (Ctrl-C); it keeps what it computed.

    Attributes:
        time: Simulated time [s] reached.
        step: Control step index reached.
        trajectory: The trajectory logged up to that step, marked ``meta["interrupted_at"]``.
    """

    def __init__(self, message: str, time: float, step: int, trajectory: Any) -> None:
        super().__init__(message)
        self.time = time
        self.step = step
        self.trajectory = trajectory


def suggest(name: str, valid: Iterable[str], n: int = 3) -> str:
    """Return ``" (did you mean 'a', 'b'?)"`` for the closest valid names, or ``""`` if none is close."""
    close = difflib.get_close_matches(name, list(valid), n=n, cutoff=0.5)
    if not close:
        return ""
    return " (did you mean " + ", ".join(repr(c) for c in close) + "?)"
