"""Checks of user input, shared by the public constructors. Each raises :class:`ConfigError` naming the value."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from defic_arm.errors import ConfigError


def _has_bool(value: Any) -> bool:
    """Whether ``value`` is a boolean or a (nested) sequence holding one: ``true`` is not a number here."""
    if isinstance(value, (bool, np.bool_)):
        return True
    if isinstance(value, (list, tuple)):
        return any(_has_bool(v) for v in value)
    return isinstance(value, np.ndarray) and value.dtype == bool


def number(name: str, value: Any) -> float:
    """Return ``value`` as a finite float; booleans and strings are refused."""
    if _has_bool(value) or isinstance(value, str):
        raise ConfigError(f"{name} must be a number, got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError, OverflowError) as err:
        raise ConfigError(f"{name} must be a number, got {value!r}") from err
    if not math.isfinite(x):
        raise ConfigError(f"{name} must be finite, got {x!r}")
    return x


def positive(name: str, value: Any, *, allow_zero: bool = False) -> float:
    """Return ``value`` as a float after checking that it is finite and positive (or zero if allowed)."""
    if _has_bool(value) or isinstance(value, str):
        raise ConfigError(f"{name} must be a number, got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError, OverflowError) as err:
        raise ConfigError(f"{name} must be a number, got {value!r}") from err
    if not math.isfinite(x):
        raise ConfigError(f"{name} must be finite, got {x!r}")
    if x < 0.0 or (x == 0.0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ConfigError(f"{name} must be {bound}, got {x!r}")
    return x


def finite_vector(name: str, value: Any, size: int | tuple[int, ...]) -> np.ndarray:
    """Return ``value`` as a float array of the given size (or one of the given sizes), all finite."""
    if _has_bool(value) or isinstance(value, str):
        raise ConfigError(f"{name} must be a vector of numbers, got {value!r}")
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{name} must be a vector of numbers, got {value!r}") from err
    if arr.ndim > 1:
        raise ConfigError(f"{name} must be a flat vector, got an array of shape {arr.shape}: {value!r}")
    arr = arr.reshape(-1)
    sizes = (size,) if isinstance(size, int) else size
    if arr.size not in sizes:
        valid = " or ".join(str(s) for s in sizes)
        raise ConfigError(f"{name} must have {valid} entries, got {arr.size}: {value!r}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} must be finite, got {arr.tolist()!r}")
    return arr


def broadcast_vector(name: str, value: Any, size: int) -> np.ndarray:
    """A scalar or a vector of ``size`` numbers as a float array (size,), all finite."""
    if _has_bool(value) or isinstance(value, str):
        raise ConfigError(f"{name} must be a number or {size} numbers, got {value!r}")
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{name} must be a number or {size} numbers, got {value!r}") from err
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    return finite_vector(name, arr, size)


def unit_vector(name: str, value: Any) -> np.ndarray:
    """Return ``value`` (3,) normalised to unit length; a zero vector is refused."""
    arr = finite_vector(name, value, 3)
    norm = float(np.linalg.norm(arr))
    if norm < 1e-12:
        raise ConfigError(f"{name} must be a non-zero 3-vector, got {arr.tolist()!r}")
    return arr / norm


def flag(name: str, value: Any) -> bool:
    """Return ``value`` if it is a boolean (``true``/``false`` in TOML); a string like ``"no"`` is refused."""
    if not isinstance(value, (bool, np.bool_)):
        raise ConfigError(f"{name} must be true or false, got {value!r}")
    return bool(value)


def integer(name: str, value: Any) -> int:
    """Return ``value`` if it is a whole number."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ConfigError(f"{name} must be a whole number, got {value!r}")
    return int(value)


def choice(name: str, value: Any, valid: tuple[str, ...]) -> str:
    """Return ``value`` if it is one of ``valid``; otherwise raise naming the valid choices."""
    if not isinstance(value, str) or value not in valid:
        raise ConfigError(f"{name} must be one of {', '.join(map(repr, valid))}; got {value!r}")
    return str(value)
