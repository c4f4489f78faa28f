"""Force profiles: the desired normal force as a function of time, ``f(t)`` [N].

A profile gives the magnitude of the force the surface should exert on the robot along its outward normal
(:mod:`defic_arm.conventions`): ``f_des(t) = f(t) n``. Every profile is a pure function of time, evaluated by
the law at each control instant ``t_k = k dt`` (:meth:`ForceProfile.value`) or over a whole grid at once
(:meth:`ForceProfile.sample`). The kinds:

===================  ==========================================================================================
:class:`Constant`    ``f(t) = f0``
:class:`Steps`       ``f0`` until ``times[0]``, then ``values[i]`` from ``times[i]`` on
:class:`Ramp`        ``start`` until ``t0``, linear to ``end`` at ``t1``, ``end`` after
:class:`Sine`        ``offset + amplitude sin(2 pi frequency (t - start) + phase)`` from ``start`` on, ``offset``
                     before (optionally faded in over ``fade`` seconds, so that the force has no jump)
:class:`Table`       piecewise linear through ``(times[i], values[i])``, held constant outside; from a scenario
                     table or a CSV file (:meth:`Table.from_csv`)
:class:`Function`    any Python callable ``t -> f``, checked on a grid before the run
===================  ==========================================================================================

A profile is checked once, before any run, on the grid of control instants it will be read at
(:meth:`ForceProfile.check`): every value must be finite and ``>= 0`` (a surface can only push).
"""

from __future__ import annotations

import math
import os
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from defic_arm.errors import ConfigError
from defic_arm.files import read_number_rows
from defic_arm.validation import finite_vector, positive


class ForceProfile(ABC):
    """The desired normal force ``f(t)`` [N] (module docstring)."""

    kind: ClassVar[str] = ""

    @abstractmethod
    def value(self, t: float) -> float:
        """``f(t)`` [N] at time ``t`` [s]; the inner loop's call."""

    def sample(self, t: np.ndarray) -> np.ndarray:
        """``f`` at every time of ``t`` (N,) [s], as an array (N,) [N]."""
        return np.array([self.value(float(x)) for x in np.asarray(t, dtype=float)])

    @abstractmethod
    def describe(self) -> dict[str, Any]:
        """Plain data (stored in a trajectory's meta)."""

    def check(self, duration: float, dt: float) -> None:
        """Refuse a profile that is not finite or negative at a control instant of ``[0, duration]``.

        Raises:
            ConfigError: naming the first bad instant and value.
        """
        t = np.arange(round(duration / dt) + 1) * dt
        try:
            f = np.asarray(self.sample(t), dtype=float)
        except (TypeError, ValueError, ArithmeticError) as err:
            raise ConfigError(f"force profile {self.describe()} cannot be evaluated: {err}") from err
        if f.shape != t.shape:
            raise ConfigError(f"force profile returned {f.shape} values for {t.shape} instants")
        bad = np.nonzero(~np.isfinite(f) | (f < 0))[0]
        if bad.size:
            i = int(bad[0])
            raise ConfigError(
                f"force profile {self.describe()} is {float(f[i]):.6g} N at t={t[i]:.6g} s: a normal force must be "
                "finite and >= 0 (a surface can only push)"
            )

    def mean(self, duration: float, dt: float) -> float:
        """Mean of ``f`` over the control instants of ``[0, duration]`` [N]."""
        return float(np.mean(self.sample(np.arange(round(duration / dt) + 1) * dt)))


@dataclass(frozen=True)
class Constant(ForceProfile):
    """``f(t) = force``."""

    force: float
    kind: ClassVar[str] = "constant"

    def __post_init__(self) -> None:
        object.__setattr__(self, "force", positive("force", self.force, allow_zero=True))

    def value(self, t: float) -> float:
        """``force``."""
        return self.force

    def sample(self, t: np.ndarray) -> np.ndarray:
        """``force`` everywhere."""
        return np.full(np.shape(t), self.force)

    def describe(self) -> dict[str, Any]:
        """``{"kind": "constant", "force": f}``."""
        return {"kind": self.kind, "force": self.force}


def _increasing(name: str, times: Any) -> np.ndarray:
    arr = finite_vector(name, times, np.size(times))
    if arr.size == 0:
        raise ConfigError(f"{name} must hold at least one time")
    if np.any(np.diff(arr) <= 0):
        raise ConfigError(f"{name} must be strictly increasing, got {arr.tolist()!r}")
    if arr[0] < 0:
        raise ConfigError(f"{name} must be >= 0 s, got {arr.tolist()!r}")
    return arr


@dataclass(frozen=True)
class Steps(ForceProfile):
    """``initial`` until ``times[0]``, then ``values[i]`` from ``times[i]`` on [s, N]."""

    initial: float
    times: np.ndarray
    values: np.ndarray
    kind: ClassVar[str] = "steps"

    def __post_init__(self) -> None:
        object.__setattr__(self, "initial", positive("steps initial", self.initial, allow_zero=True))
        object.__setattr__(self, "times", _increasing("steps times", self.times))
        object.__setattr__(self, "values", finite_vector("steps values", self.values, self.times.size))
        if np.any(self.values < 0):
            i = int(np.argmax(self.values < 0))
            raise ConfigError(
                f"steps value {float(self.values[i])!r} N from t={float(self.times[i])!r} s is negative "
                "(a surface can only push)"
            )

    def value(self, t: float) -> float:
        """The value of the last step at or before ``t``."""
        i = int(np.searchsorted(self.times, t + 1e-12, side="right"))
        return self.initial if i == 0 else float(self.values[i - 1])

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`value`."""
        i = np.searchsorted(self.times, np.asarray(t, dtype=float) + 1e-12, side="right")
        return np.where(i == 0, self.initial, self.values[np.maximum(i - 1, 0)])

    def describe(self) -> dict[str, Any]:
        """Kind, initial value, times and values."""
        return {
            "kind": self.kind,
            "initial": self.initial,
            "times": self.times.tolist(),
            "values": self.values.tolist(),
        }


@dataclass(frozen=True)
class Ramp(ForceProfile):
    """``start`` until ``t0``, linear to ``end`` at ``t1``, then ``end`` [N, s]."""

    start: float
    end: float
    t0: float
    t1: float
    kind: ClassVar[str] = "ramp"

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", positive("ramp start", self.start, allow_zero=True))
        object.__setattr__(self, "end", positive("ramp end", self.end, allow_zero=True))
        object.__setattr__(self, "t0", positive("ramp t0", self.t0, allow_zero=True))
        object.__setattr__(self, "t1", positive("ramp t1", self.t1))
        if self.t1 <= self.t0:
            raise ConfigError(f"ramp t1={self.t1!r} s must come after t0={self.t0!r} s")

    def value(self, t: float) -> float:
        """The ramp at ``t``."""
        if t <= self.t0:
            return self.start
        if t >= self.t1:
            return self.end
        return self.start + (self.end - self.start) * (t - self.t0) / (self.t1 - self.t0)

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`value`."""
        return np.interp(np.asarray(t, dtype=float), [self.t0, self.t1], [self.start, self.end])

    def describe(self) -> dict[str, Any]:
        """Kind, levels and times."""
        return {"kind": self.kind, "start": self.start, "end": self.end, "t0": self.t0, "t1": self.t1}


@dataclass(frozen=True)
class Sine(ForceProfile):
    """``offset + amplitude * w(t) * sin(2 pi frequency (t - start) + phase)`` for ``t >= start``, else ``offset``.

    ``w(t)`` fades the sine in over ``fade`` seconds (``(1 - cos(pi (t - start) / fade)) / 2``, 1 after;
    ``fade = 0``: no fade). ``amplitude <= offset`` keeps the force >= 0.
    """

    amplitude: float
    frequency: float
    offset: float
    phase: float = 0.0
    start: float = 0.0
    fade: float = 0.0
    kind: ClassVar[str] = "sine"

    def __post_init__(self) -> None:
        object.__setattr__(self, "amplitude", positive("sine amplitude", self.amplitude, allow_zero=True))
        object.__setattr__(self, "frequency", positive("sine frequency", self.frequency))
        object.__setattr__(self, "offset", positive("sine offset", self.offset, allow_zero=True))
        phase = float(finite_vector("sine phase", [self.phase], 1)[0])
        object.__setattr__(self, "phase", phase)
        object.__setattr__(self, "start", positive("sine start", self.start, allow_zero=True))
        object.__setattr__(self, "fade", positive("sine fade", self.fade, allow_zero=True))
        if self.amplitude > self.offset:
            raise ConfigError(
                f"sine amplitude {self.amplitude!r} N exceeds its offset {self.offset!r} N: the force would pull "
                "(a surface can only push); keep amplitude <= offset"
            )

    def value(self, t: float) -> float:
        """The sine at ``t``."""
        if t < self.start:
            return self.offset
        tau = t - self.start
        w = 1.0 if self.fade == 0.0 or tau >= self.fade else 0.5 * (1.0 - math.cos(math.pi * tau / self.fade))
        return self.offset + self.amplitude * w * math.sin(2.0 * math.pi * self.frequency * tau + self.phase)

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`value`."""
        t = np.asarray(t, dtype=float)
        tau = np.maximum(t - self.start, 0.0)
        w = (
            np.ones_like(t)
            if self.fade == 0.0
            else np.where(tau >= self.fade, 1.0, 0.5 * (1 - np.cos(np.pi * tau / self.fade)))
        )
        out = self.offset + self.amplitude * w * np.sin(2.0 * np.pi * self.frequency * tau + self.phase)
        return np.where(t < self.start, self.offset, out)

    def describe(self) -> dict[str, Any]:
        """Kind and parameters."""
        return {
            "kind": self.kind,
            "amplitude": self.amplitude,
            "frequency": self.frequency,
            "offset": self.offset,
            "phase": self.phase,
            "start": self.start,
            "fade": self.fade,
        }


@dataclass(frozen=True)
class Table(ForceProfile):
    """Piecewise linear through ``(times[i], values[i])`` [s, N], constant before the first and after the last."""

    times: np.ndarray
    values: np.ndarray
    source: str = ""
    kind: ClassVar[str] = "table"

    def __post_init__(self) -> None:
        object.__setattr__(self, "times", _increasing("table times", self.times))
        object.__setattr__(self, "values", finite_vector("table values", self.values, self.times.size))
        if np.any(self.values < 0):
            i = int(np.argmax(self.values < 0))
            raise ConfigError(
                f"table value {float(self.values[i])!r} N at t={float(self.times[i])!r} s is negative (a surface can "
                "only push)"
            )

    @classmethod
    def from_csv(cls, path: str | os.PathLike[str]) -> Table:
        """Read a CSV of two columns, time [s] and force [N], with or without a header line.

        Raises:
            ConfigError: The file is missing or a row does not parse, naming the line.
        """
        arr = read_number_rows(
            path,
            (2,),
            what="the force profile file",
            expected="two numbers 'time [s], force [N]'",
            empty="rows of 'time [s], force [N]'",
        )
        return cls(arr[:, 0], arr[:, 1], source=str(Path(path).resolve()))

    def value(self, t: float) -> float:
        """Linear interpolation at ``t``."""
        return float(np.interp(t, self.times, self.values))

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`value`."""
        return np.interp(np.asarray(t, dtype=float), self.times, self.values)

    def describe(self) -> dict[str, Any]:
        """Kind, the points and the file they came from."""
        out: dict[str, Any] = {"kind": self.kind, "times": self.times.tolist(), "values": self.values.tolist()}
        if self.source:
            out["file"] = self.source
        return out


@dataclass(frozen=True)
class Function(ForceProfile):
    """Any Python callable ``fn(t) -> f`` [s -> N]: it must be a pure function of time (checked on the run's grid)."""

    fn: Callable[[float], float]
    name: str = field(default="")
    kind: ClassVar[str] = "function"

    def __post_init__(self) -> None:
        if not callable(self.fn):
            raise ConfigError(f"a Function force profile takes a callable t -> f, got {self.fn!r}")

    def value(self, t: float) -> float:
        """``fn(t)``."""
        return float(self.fn(t))

    def describe(self) -> dict[str, Any]:
        """Kind and the callable's name (the callable itself is not stored)."""
        return {"kind": self.kind, "name": self.name or getattr(self.fn, "__name__", repr(self.fn))}


#: Every profile kind by name.
PROFILES: dict[str, type[ForceProfile]] = {c.kind: c for c in (Constant, Steps, Ramp, Sine, Table, Function)}


def as_profile(value: ForceProfile | float | Callable[[float], float] | Sequence[Any]) -> ForceProfile:
    """A profile from a profile, a number (constant) or a callable."""
    if isinstance(value, ForceProfile):
        return value
    if callable(value):
        return Function(value)
    if isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool):
        return Constant(float(value))
    raise ConfigError(f"a force profile is a number [N], a ForceProfile or a callable t -> f, got {value!r}")


__all__ = ["PROFILES", "Constant", "ForceProfile", "Function", "Ramp", "Sine", "Steps", "Table", "as_profile"]
