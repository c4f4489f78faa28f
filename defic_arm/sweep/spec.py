"""What a sweep runs: parameters on grids, random or Latin-hypercube samples, explicit points, seeds; the run list.

A sweep is a base scenario (a shipped one or a file, with fixed ``section.key=value`` overrides) and the
parameters that vary, each a scenario key ``section.key`` (:data:`defic_arm.scenario.SCHEMA`):

- **grids** (:class:`Axis`): the values of one key, from ``"start:stop:num"`` (``num`` values from ``start``
  to ``stop``, both included, evenly spaced; ``"start:stop:num:log"`` spaces them geometrically), from
  ``"v1,v2,..."`` (each value parsed as TOML, a bare word as a string) or from a list;
- **samples** (:class:`Sample`): ``n`` points drawn in the box of some keys' ranges (:class:`Range`, uniform or
  log-uniform), independently (``"random"``) or stratified (``"lhs"``, a Latin hypercube: each range cut into
  ``n`` equal strata, one point in each), from a seeded generator: the same seed draws the same points;
- **points**: explicit parameter sets (a key a point does not give takes the base scenario's value);
- **seeds**: the sensor's noise seeds (``sensor.seed``, the scenario's only randomness), its own column.

The run list (:meth:`SweepSpec.runs`) is the product of the grids (the last one varying fastest), the sample
points, the explicit points and the seeds (fastest), in that order. Each run has an index, the parameter
values it sets, its seed and a **run id**: a hash of those values and the seed, by which a resumed sweep
knows what it has already run. Grid values are rounded to :data:`SIGNIFICANT_DIGITS` significant digits
(``0:0.01:11`` gives ``0.003``, not ``0.0030000000000000005``); an axis that mixes integers and floats is
all floats.

The sweep file (:meth:`SweepSpec.from_file`), a TOML file::

    scenario = "rail_1dof"           # a shipped scenario, or a path relative to this file
    controller = "defic"             # optional: the law, instead of the scenario's
    seeds = 1                        # a count (seeds base, base + 1, ...; base = the scenario's sensor.seed) or a list
    trajectories = false             # also save each run's trajectory (runs/RUN_ID.npz)

    [set]                            # fixed overrides of every run
    "simulation.duration" = 1.0

    [grid]                           # one axis per key: "start:stop:num[:log]", a list, or "v1,v2"
    "controller.K_I" = "10:400:40"
    "nominal.mass_scale" = [0.5, 1.0, 1.6]

    [sample]                         # optional: random or Latin-hypercube points
    kind = "lhs"                     # or "random"
    n = 64
    seed = 0
    [sample.ranges]
    "surface.stiffness" = { low = 1e4, high = 1e7, log = true }

    [[points]]                       # optional: explicit parameter sets
    "sensor.delay" = 0.005

Keys may also be written as tables (``[grid.controller]`` then ``K_I = "10:400:40"``). Every key and every
value is checked before anything runs (:func:`defic_arm.sweep.driver.run_sweep`).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from defic_arm.errors import ConfigError, suggest
from defic_arm.scenario import SCHEMA, SECTIONS, Scenario, load_scenario

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

#: Grid values are rounded to this many significant digits.
SIGNIFICANT_DIGITS = 12

#: Sample kinds: independent uniform draws, or a Latin hypercube.
SAMPLE_KINDS = ("random", "lhs")

#: Keys of a sweep file's top level.
FILE_KEYS = (
    "scenario",
    "controller",
    "seeds",
    "trajectories",
    "set",
    "grid",
    "sample",
    "points",
    "name",
    "description",
)

#: The sensor's seed is the ``seed`` column, not a parameter.
SEED_KEY = "sensor.seed"

_RANGE = re.compile(
    r"^\s*(?P<start>[-+0-9.eE]+)\s*:\s*(?P<stop>[-+0-9.eE]+)\s*:\s*(?P<num>[0-9]+)\s*(?::\s*(?P<log>log)\s*)?$"
)


def check_key(key: str, what: str = "parameter") -> tuple[str, str]:
    """``"section.key"`` as ``(section, key)``, both known to the scenario schema.

    Raises:
        ConfigError: Not of the form ``section.key``, or an unknown section or key (the close ones named).
    """
    if not isinstance(key, str) or key.count(".") != 1:
        raise ConfigError(f"a sweep {what} is a scenario key section.key (e.g. controller.K_I), got {key!r}")
    section, name = (s.strip() for s in key.split("."))
    if section not in SCHEMA:
        raise ConfigError(
            f"sweep {what} {key!r}: unknown section {section!r}{suggest(section, SCHEMA)}; valid: {', '.join(SECTIONS)}"
        )
    if name not in SCHEMA[section]:
        raise ConfigError(
            f"sweep {what} {key!r}: unknown key {name!r}{suggest(name, SCHEMA[section])}; valid keys of "
            f"[{section}]: {', '.join(SCHEMA[section])}"
        )
    return section, name


def plain(value: Any) -> Any:
    """``value`` as plain Python data: numpy scalars and arrays to numbers and lists, tuples to lists."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return [plain(v) for v in value.tolist()]
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, Mapping):
        return {str(k): plain(v) for k, v in value.items()}
    return value


def _round(x: float) -> float:
    return float(f"{x:.{SIGNIFICANT_DIGITS}g}")


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _toml_value(text: str) -> Any:
    """One value written as TOML (``1.5``, ``"a"``, ``[1, 0, 0]``, ``true``), or a bare word as a string."""
    try:
        return tomllib.loads(f"v = {text.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        return text.strip()


def parse_values(text: str, key: str = "") -> list[Any]:
    """The values of a grid written as text: ``"start:stop:num[:log]"``, ``"v1,v2,..."`` or one value.

    Raises:
        ConfigError: A range with a bad number, fewer than one value, or a log range that is not positive.
    """
    where = f"--grid {key}={text}" if key else f"grid {text!r}"
    if not isinstance(text, str) or not text.strip():
        raise ConfigError(f"{where}: give values, e.g. 10:400:40 (start:stop:num) or 0.5,1,1.6")
    match = _RANGE.match(text)
    if match:
        try:
            start, stop = float(match["start"]), float(match["stop"])
        except ValueError as err:
            raise ConfigError(f"{where}: start and stop must be numbers") from err
        return _range(start, stop, int(match["num"]), bool(match["log"]), where, match["start"], match["stop"])
    if ":" in text and not text.strip().startswith(("[", '"', "'")):
        raise ConfigError(f"{where}: a range is start:stop:num or start:stop:num:log (num a whole number >= 1)")
    try:
        values = tomllib.loads(f"v = [{text}]")["v"]
    except tomllib.TOMLDecodeError:
        values = [_toml_value(part) for part in text.split(",")]
    if not values:
        raise ConfigError(f"{where}: no values")
    return list(values)


def _range(start: float, stop: float, num: int, log: bool, where: str, a: str = "", b: str = "") -> list[Any]:
    if num < 1:
        raise ConfigError(f"{where}: num must be >= 1, got {num}")
    if not (math.isfinite(start) and math.isfinite(stop)):
        raise ConfigError(f"{where}: start and stop must be finite")
    if log:
        if start <= 0 or stop <= 0:
            raise ConfigError(f"{where}: a log range needs start and stop > 0")
        values = np.geomspace(start, stop, num)
    else:
        values = np.linspace(start, stop, num)
    out = [_round(float(v)) for v in values]
    integral = not log and all(re.fullmatch(r"[-+]?[0-9]+", s or "x") for s in (a, b))
    if integral and all(float(v).is_integer() for v in out):
        return [int(v) for v in out]
    return out


def _axis_values(key: str, spec: Any) -> list[Any]:
    """Grid values from a file or the Python API: text, a list, or a table {start, stop, num, log} / {values}."""
    if isinstance(spec, str):
        return parse_values(spec, key)
    if isinstance(spec, Mapping):
        unknown = set(spec) - {"start", "stop", "num", "log", "values"}
        if unknown:
            raise ConfigError(
                f"grid {key}: unknown entry {sorted(unknown)[0]!r}; a grid table takes start, stop, num, log"
            )
        if "values" in spec:
            return _axis_values(key, list(spec["values"]))
        try:
            start, stop, num = float(spec["start"]), float(spec["stop"]), int(spec["num"])
        except (KeyError, TypeError, ValueError) as err:
            raise ConfigError(f"grid {key}: a grid table needs start, stop (numbers) and num (a whole number)") from err
        ends = [str(spec[k]) if isinstance(spec[k], int) else "" for k in ("start", "stop")]
        return _range(start, stop, num, bool(spec.get("log", False)), f"grid {key}", *ends)
    if isinstance(spec, (list, tuple, np.ndarray)):
        values = plain(list(spec))
        if not values:
            raise ConfigError(f"grid {key}: no values")
        return values
    return [plain(spec)]


@dataclass(frozen=True)
class Axis:
    """One grid parameter: a scenario key and its values.

    Attributes:
        key: ``section.key``.
        values: The values, in order.
    """

    key: str
    values: tuple[Any, ...]

    def __post_init__(self) -> None:
        check_key(self.key)
        values = [plain(v) for v in self.values]
        if not values:
            raise ConfigError(f"grid {self.key} has no values")
        if all(_is_number(v) for v in values) and any(isinstance(v, float) for v in values):
            values = [float(v) for v in values]
        if len({_canonical(v) for v in values}) != len(values):
            raise ConfigError(f"grid {self.key} repeats a value: {values!r}")
        object.__setattr__(self, "values", tuple(values))

    @classmethod
    def of(cls, key: str, spec: Any) -> Axis:
        """An axis from text (``"10:400:40"``, ``"0.5,1,1.6"``), a list, or a table."""
        return cls(key, tuple(_axis_values(key, spec)))


@dataclass(frozen=True)
class Range:
    """The range of one sampled parameter.

    Attributes:
        key: ``section.key``.
        low: Lower bound.
        high: Upper bound (> low).
        log: Sample ``log(value)`` uniformly (both bounds > 0).
    """

    key: str
    low: float
    high: float
    log: bool = False

    def __post_init__(self) -> None:
        check_key(self.key)
        for name in ("low", "high"):
            value = getattr(self, name)
            if not _is_number(value) or not math.isfinite(float(value)):
                raise ConfigError(f"sample range {self.key}: {name} must be a finite number, got {value!r}")
            object.__setattr__(self, name, float(value))
        if not self.low < self.high:
            raise ConfigError(f"sample range {self.key}: low={self.low:g} must be below high={self.high:g}")
        if self.log and self.low <= 0:
            raise ConfigError(f"sample range {self.key}: a log range needs low > 0, got {self.low:g}")

    def scale(self, u: np.ndarray) -> np.ndarray:
        """Map ``u`` in [0, 1) onto the range."""
        if self.log:
            return np.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low)))
        return self.low + u * (self.high - self.low)


@dataclass(frozen=True)
class Sample:
    """``n`` random or Latin-hypercube points in the box of some parameters' ranges.

    Attributes:
        ranges: One range per parameter.
        n: Number of points.
        kind: ``"random"`` (independent uniform draws) or ``"lhs"`` (one point in each of ``n`` strata of every
            range, the strata paired at random).
        seed: Seed of the generator (numpy's PCG64): the same seed draws the same points.
    """

    ranges: tuple[Range, ...]
    n: int
    kind: str = "lhs"
    seed: int = 0

    def __post_init__(self) -> None:
        if self.kind not in SAMPLE_KINDS:
            raise ConfigError(f"sample kind {self.kind!r}{suggest(self.kind, SAMPLE_KINDS)}: one of {SAMPLE_KINDS}")
        if not isinstance(self.n, int) or isinstance(self.n, bool) or self.n < 1:
            raise ConfigError(f"sample n must be a whole number >= 1, got {self.n!r}")
        if not isinstance(self.seed, int) or isinstance(self.seed, bool) or self.seed < 0:
            raise ConfigError(f"sample seed must be a whole number >= 0, got {self.seed!r}")
        if not self.ranges:
            raise ConfigError("a sample needs at least one range (sample.ranges)")
        keys = [r.key for r in self.ranges]
        if len(set(keys)) != len(keys):
            raise ConfigError(f"a sample gives one key twice: {keys}")
        object.__setattr__(self, "ranges", tuple(self.ranges))

    def points(self) -> list[dict[str, float]]:
        """The points, each ``{key: value}``."""
        rng = np.random.default_rng(self.seed)
        d = len(self.ranges)
        if self.kind == "random":
            u = rng.random((self.n, d))
        else:
            u = np.empty((self.n, d))
            for j in range(d):
                u[:, j] = (rng.permutation(self.n) + rng.random(self.n)) / self.n
        cols = [r.scale(u[:, j]) for j, r in enumerate(self.ranges)]
        return [{r.key: float(cols[j][i]) for j, r in enumerate(self.ranges)} for i in range(self.n)]


def _canonical(value: Any) -> str:
    return json.dumps(plain(value), sort_keys=True, allow_nan=True)


def _hashable(value: Any) -> Any:
    """``value`` with every integral float as an int: ``50`` and ``50.0`` are the same run."""
    if isinstance(value, float) and value.is_integer() and abs(value) < 2**53:
        return int(value)
    if isinstance(value, list):
        return [_hashable(v) for v in value]
    if isinstance(value, dict):
        return {k: _hashable(v) for k, v in value.items()}
    return value


def run_id(params: Mapping[str, Any], seed: int) -> str:
    """The id of a run: a hash of its parameter values (``50`` and ``50.0`` alike) and its seed (16 hex digits)."""
    values = _hashable(plain(dict(params)))
    text = json.dumps({"params": values, "seed": int(seed)}, sort_keys=True, allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep.

    Attributes:
        index: Its place in the run list (the table's ``run`` column).
        params: The parameter values it sets, ``(key, value)`` in the sweep's parameter order.
        seed: The sensor's noise seed.
        run_id: :func:`run_id` of ``params`` and ``seed``.
    """

    index: int
    params: tuple[tuple[str, Any], ...]
    seed: int
    run_id: str

    def describe(self) -> str:
        """``"controller.K_I=10, nominal.mass_scale=0.5, seed 0"``."""
        text = ", ".join(f"{k}={v!r}" for k, v in self.params)
        return f"{text}, seed {self.seed}" if text else f"seed {self.seed}"


def apply_run(base: Scenario, params: Iterable[tuple[str, Any]], seed: int) -> Scenario:
    """The scenario of one run: ``base`` with its parameter values and seed (checked, :meth:`Scenario.replace`)."""
    changes: dict[str, dict[str, Any]] = {}
    for key, value in params:
        section, name = key.split(".")
        changes.setdefault(section, {})[name] = value
    changes.setdefault("sensor", {})["seed"] = seed
    return base.replace(**changes)


def _seeds(seeds: int | Sequence[int] | None, base_seed: int) -> tuple[int, ...]:
    if seeds is None:
        return (base_seed,)
    if isinstance(seeds, bool):
        raise ConfigError(f"seeds must be a count >= 1 or a list of seeds >= 0, got {seeds!r}")
    if isinstance(seeds, (int, np.integer)):
        if seeds < 1:
            raise ConfigError(f"seeds must be a count >= 1 or a list of seeds >= 0, got {seeds!r}")
        return tuple(range(base_seed, base_seed + int(seeds)))
    out = tuple(plain(list(seeds)))
    if not out or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in out):
        raise ConfigError(f"seeds must be a count >= 1 or a list of whole numbers >= 0, got {list(out)!r}")
    if len(set(out)) != len(out):
        raise ConfigError(f"seeds repeat a value: {list(out)!r}")
    return out


def _callable_id(fn: Any) -> str | None:
    """A stable description of a measure function: its qualified name, and its owner's repr for a bound method."""
    if fn is None:
        return None
    owner = getattr(fn, "__self__", None)
    name = f"{getattr(fn, '__module__', '?')}.{getattr(fn, '__qualname__', type(fn).__qualname__)}"
    if owner is not None:
        return f"{name} of {owner!r}"
    if not hasattr(fn, "__qualname__"):  # a callable object
        return f"{type(fn).__module__}.{type(fn).__qualname__}: {fn!r}"
    return name


@dataclass(frozen=True)
class SweepSpec:
    """A sweep: the base scenario and what varies (module docstring). Build it with :meth:`make` or :meth:`from_file`.

    Attributes:
        scenario: The base scenario, its fixed overrides applied.
        axes: The grids.
        sample: Random or Latin-hypercube points, or ``None``.
        points: Explicit parameter sets.
        seeds: The sensor seeds of every parameter set.
        controller: The law to run instead of the scenario's, or ``None``.
        overrides: The fixed overrides as given (for the record; already in ``scenario``).
        trajectories: Whether each run's trajectory is saved.
        measure: ``measure(experiment, trajectory) -> {column: value}``, more columns computed in the worker
            from the run itself (a picklable module-level function or a method of a picklable object), or
            ``None``.
    """

    scenario: Scenario
    axes: tuple[Axis, ...] = ()
    sample: Sample | None = None
    points: tuple[Mapping[str, Any], ...] = ()
    seeds: tuple[int, ...] = (0,)
    controller: str | None = None
    overrides: tuple[str, ...] = ()
    trajectories: bool = False
    measure: Any = field(default=None, compare=False)

    def __post_init__(self) -> None:
        if self.controller is not None:
            from defic_arm.controllers import CONTROLLERS

            if self.controller not in CONTROLLERS:
                valid = ", ".join(CONTROLLERS)
                raise ConfigError(
                    f"controller {self.controller!r}{suggest(self.controller, CONTROLLERS)}; one of {valid}"
                )
        points = []
        for i, point in enumerate(self.points):
            if not isinstance(point, Mapping) or not point:
                raise ConfigError(f"sweep point {i} must be a non-empty table of section.key = value, got {point!r}")
            for key in point:
                check_key(key, "point key")
            points.append({k: plain(v) for k, v in point.items()})
        object.__setattr__(self, "points", tuple(points))
        keys = [a.key for a in self.axes]
        if self.sample is not None:
            keys += [r.key for r in self.sample.ranges]
        seen: set[str] = set()
        for key in keys:
            if key in seen:
                raise ConfigError(f"sweep parameter {key} is given twice (a key is a grid, a sample range or a point)")
            seen.add(key)
        overlap = seen & {k for p in points for k in p}
        if overlap:
            raise ConfigError(f"sweep parameter {sorted(overlap)[0]} is both a grid or sample range and a point key")
        if SEED_KEY in self.parameters:
            raise ConfigError("sensor.seed is the sweep's seed column: give seeds (a count or a list), not a parameter")
        if self.controller is not None and "controller.name" in self.parameters:
            raise ConfigError("controller.name is swept: do not also give a controller")
        if self.measure is not None and not callable(self.measure):
            raise ConfigError(f"measure must be callable as measure(experiment, trajectory), got {self.measure!r}")
        object.__setattr__(self, "seeds", _seeds(self.seeds, self.scenario.sensor.seed))

    # ------------------------------------------------------------------------------------------ building
    @classmethod
    def make(
        cls,
        scenario: str | os.PathLike[str] | Scenario,
        grid: Mapping[str, Any] | None = None,
        *,
        sample: Sample | None = None,
        points: Sequence[Mapping[str, Any]] = (),
        overrides: Sequence[str] | Mapping[str, Any] | None = None,
        seeds: int | Sequence[int] | None = None,
        controller: str | None = None,
        trajectories: bool = False,
        measure: Any = None,
    ) -> SweepSpec:
        """A sweep of ``scenario`` (a name, a file or a :class:`Scenario`) over ``grid`` (``{key: values}``).

        ``overrides`` are fixed for every run: ``"section.key=value"`` strings (as ``--set``) or a mapping
        ``{"section.key": value}``.
        """
        base = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
        texts: tuple[str, ...] = ()
        if isinstance(overrides, Mapping):
            base = _apply_table(base, overrides)
            texts = tuple(f"{k}={_canonical(v)}" for k, v in overrides.items())
        elif overrides:
            if isinstance(overrides, str):
                raise ConfigError(
                    f"overrides must be a list of section.key=value strings, got the string {overrides!r}"
                )
            base = base.with_overrides(list(overrides))
            texts = tuple(overrides)
        axes = tuple(Axis.of(k, v) for k, v in (grid or {}).items())
        return cls(
            scenario=base,
            axes=axes,
            sample=sample,
            points=tuple(points),
            seeds=seeds,  # type: ignore[arg-type]  # normalised in __post_init__
            controller=controller,
            overrides=texts,
            trajectories=trajectories,
            measure=measure,
        )

    @classmethod
    def from_file(
        cls,
        path: str | os.PathLike[str],
        *,
        grids: Sequence[str] = (),
        overrides: Sequence[str] = (),
        seeds: int | None = None,
        controller: str | None = None,
        trajectories: bool = False,
    ) -> SweepSpec:
        """A sweep file (module docstring), with the command line's additions.

        ``--grid`` axes replace the file's axis of the same key, ``--set`` overrides come after the file's
        ``[set]``, ``--seeds`` and ``--controller`` replace the file's.

        Raises:
            ConfigError: A missing or malformed file, an unknown entry, or any bad value, named.
        """
        path = Path(path)
        raw = read_sweep_file(path)
        unknown = sorted(set(raw) - set(FILE_KEYS))
        if unknown:
            raise ConfigError(
                f"sweep file {str(path)!r}: unknown entry {unknown[0]!r}{suggest(unknown[0], FILE_KEYS)}; "
                f"valid: {', '.join(FILE_KEYS)}"
            )
        name = raw.get("scenario")
        if not isinstance(name, str) or not name:
            raise ConfigError(f'sweep file {str(path)!r} needs scenario = "NAME" (shipped) or "path/to/scenario.toml"')
        candidate = (path.resolve().parent / name) if not Path(name).is_absolute() else Path(name)
        base = load_scenario(candidate if candidate.is_file() else name)
        fixed = raw.get("set", {})
        texts: list[str] = []
        if isinstance(fixed, list):
            base = base.with_overrides([str(x) for x in fixed])
            texts += [str(x) for x in fixed]
        elif isinstance(fixed, Mapping):
            table = _two_level(fixed, "set")
            base = _apply_table(base, table)
            texts += [f"{k}={_canonical(v)}" for k, v in table.items()]
        else:
            raise ConfigError(f"sweep file {str(path)!r}: [set] must be a table of section.key = value")
        if overrides:
            base = base.with_overrides(list(overrides))
            texts += list(overrides)
        grid = dict(_two_level(raw.get("grid", {}), "grid"))
        for item in grids:
            key, values = split_grid_option(item)
            grid[key] = values
        sample = None
        if "sample" in raw:
            sample = _sample(raw["sample"])
        points = raw.get("points", [])
        if not isinstance(points, list):
            raise ConfigError(f"sweep file {str(path)!r}: points must be an array of tables ([[points]])")
        points = [_two_level(p, "points") if isinstance(p, Mapping) else p for p in points]
        trajectories = trajectories or bool(raw.get("trajectories", False))
        return cls(
            scenario=base,
            axes=tuple(Axis.of(k, v) for k, v in grid.items()),
            sample=sample,
            points=tuple(points),
            seeds=raw.get("seeds") if seeds is None else seeds,  # type: ignore[arg-type]
            controller=controller or raw.get("controller"),
            overrides=tuple(texts),
            trajectories=trajectories,
        )

    # ------------------------------------------------------------------------------------------ the run list
    @property
    def parameters(self) -> tuple[str, ...]:
        """The parameter keys, in the order of the table's columns: grids, sample ranges, point keys."""
        keys = [a.key for a in self.axes]
        if self.sample is not None:
            keys += [r.key for r in self.sample.ranges]
        for point in self.points:
            keys += [k for k in point if k not in keys]
        return tuple(keys)

    def runs(self) -> list[RunSpec]:
        """The run list (module docstring): every run with its index, parameter values, seed and run id.

        A key that an explicit point does not give takes the base scenario's value, so that every run states
        every parameter.

        Raises:
            ConfigError: Two runs with the same parameters and seed.
        """
        grids = itertools.product(*(a.values for a in self.axes)) if self.axes else [()]
        samples = self.sample.points() if self.sample is not None else [{}]
        point_keys = [k for k in self.parameters if any(k in p for p in self.points)]
        defaults = {k: _scenario_value(self.scenario, k) for k in point_keys}
        points = [{k: p.get(k, defaults[k]) for k in point_keys} for p in self.points] or [{}]
        axis_keys = [a.key for a in self.axes]
        runs: list[RunSpec] = []
        seen: dict[str, int] = {}
        for values in grids:
            for drawn in samples:
                for point in points:
                    params = tuple(zip(axis_keys, values, strict=True)) + tuple(drawn.items()) + tuple(point.items())
                    for seed in self.seeds:
                        rid = run_id(dict(params), seed)
                        if rid in seen:
                            raise ConfigError(
                                f"runs {seen[rid]} and {len(runs)} of the sweep are the same run "
                                f"({RunSpec(0, params, seed, rid).describe()}): give each point once"
                            )
                        seen[rid] = len(runs)
                        runs.append(RunSpec(len(runs), params, seed, rid))
        return runs

    def fingerprint(self) -> str:
        """A hash of what makes two sweeps' rows comparable.

        That is the base scenario, the law, the parameter keys, the measure, whether trajectories are saved, and
        the package's version; not the values swept: a sweep extended with more values resumes, running only the
        new ones.
        """
        return hashlib.sha256(json.dumps(self.identity(), sort_keys=True, default=str).encode()).hexdigest()[:16]

    def identity(self) -> dict[str, Any]:
        """What :meth:`fingerprint` hashes, as plain data."""
        from defic_arm import __version__

        return {
            "version": __version__,
            "scenario": self.scenario.to_dict(),
            "robot": self.scenario.robot_spec,
            "base_dir": str(self.scenario.base_dir.resolve()),
            "controller": self.controller,
            "parameters": list(self.parameters),
            "measure": _callable_id(self.measure),
            "trajectories": self.trajectories,
        }

    def record(self) -> dict[str, Any]:
        """The sweep as plain data (``sweep.json``)."""
        return {
            "scenario_name": self.scenario.name,
            "controller": self.controller,
            "overrides": list(self.overrides),
            "parameters": list(self.parameters),
            "grid": {a.key: list(a.values) for a in self.axes},
            "sample": None
            if self.sample is None
            else {
                "kind": self.sample.kind,
                "n": self.sample.n,
                "seed": self.sample.seed,
                "ranges": {r.key: {"low": r.low, "high": r.high, "log": r.log} for r in self.sample.ranges},
            },
            "points": [dict(p) for p in self.points],
            "seeds": list(self.seeds),
            "trajectories": self.trajectories,
            "measure": _callable_id(self.measure),
            "identity": self.identity(),
        }


def spec_from_command_line(
    target: str,
    *,
    grids: Sequence[str] = (),
    overrides: Sequence[str] = (),
    seeds: int | None = None,
    controller: str | None = None,
    trajectories: bool = False,
) -> SweepSpec:
    """The sweep of ``defic-arm sweep TARGET --grid ... --set ...``: ``TARGET`` a sweep file or a scenario.

    Raises:
        ConfigError: A bad option, key or value, named.
    """
    if is_sweep_file(target):
        return SweepSpec.from_file(
            target, grids=grids, overrides=overrides, seeds=seeds, controller=controller, trajectories=trajectories
        )
    grid: dict[str, str] = {}
    for item in grids:
        key, values = split_grid_option(item)
        if key in grid:
            raise ConfigError(f"--grid {key} is given twice: give its values once (v1,v2,... or start:stop:num)")
        grid[key] = values
    return SweepSpec.make(
        target, grid, overrides=list(overrides), seeds=seeds, controller=controller, trajectories=trajectories
    )


def split_grid_option(item: str) -> tuple[str, str]:
    """``"controller.K_I=10:400:40"`` as ``("controller.K_I", "10:400:40")``, the key checked."""
    if not isinstance(item, str) or "=" not in item:
        raise ConfigError(f"--grid takes section.key=VALUES (start:stop:num or v1,v2,...), got {item!r}")
    key, values = item.split("=", 1)
    key = key.strip()
    check_key(key)
    return key, values


def _scenario_value(scenario: Scenario, key: str) -> Any:
    section, name = key.split(".")
    return plain(getattr(getattr(scenario, section), name))


def _apply_table(base: Scenario, table: Mapping[str, Any]) -> Scenario:
    changes: dict[str, dict[str, Any]] = {}
    for key, value in table.items():
        section, name = check_key(key, "fixed override")
        changes.setdefault(section, {})[name] = plain(value)
    return base.replace(**changes)


def _two_level(table: Any, what: str) -> dict[str, Any]:
    """``{"section.key": v}`` or ``{"section": {"key": v}}`` as ``{"section.key": v}``."""
    if not isinstance(table, Mapping):
        raise ConfigError(f"[{what}] must be a table of section.key = value, got {table!r}")
    out: dict[str, Any] = {}
    for key, value in table.items():
        if "." in key:
            out[key] = value
        elif key in SCHEMA and isinstance(value, Mapping):
            for name, inner in value.items():
                out[f"{key}.{name}"] = inner
        else:
            raise ConfigError(f'[{what}]: {key!r} is not section.key{suggest(key, SCHEMA)}; write "section.key" = ...')
    for key in out:
        check_key(key, f"[{what}] key")
    return out


def _sample(raw: Any) -> Sample:
    if not isinstance(raw, Mapping):
        raise ConfigError(f"[sample] must be a table (kind, n, seed, ranges), got {raw!r}")
    unknown = sorted(set(raw) - {"kind", "n", "seed", "ranges"})
    if unknown:
        raise ConfigError(f"[sample]: unknown entry {unknown[0]!r}; it takes kind, n, seed and [sample.ranges]")
    ranges = []
    for key, spec in _two_level(raw.get("ranges", {}), "sample.ranges").items():
        if not isinstance(spec, Mapping) or not {"low", "high"} <= set(spec) or set(spec) - {"low", "high", "log"}:
            raise ConfigError(f"sample range {key} must be {{ low = ..., high = ..., log = false }}, got {spec!r}")
        ranges.append(Range(key, spec["low"], spec["high"], bool(spec.get("log", False))))
    return Sample(tuple(ranges), raw.get("n", 0), raw.get("kind", "lhs"), raw.get("seed", 0))


def read_sweep_file(path: Path) -> dict[str, Any]:
    """A sweep file's TOML as a table.

    Raises:
        ConfigError: Missing, unreadable or not TOML.
    """
    if not path.is_file():
        raise ConfigError(f"sweep file not found: {str(path)!r}")
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as err:
        raise ConfigError(f"cannot read the sweep file {str(path)!r}: {err}") from err
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"sweep file {str(path)!r} is not valid TOML: {err}") from err


def is_sweep_file(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is a sweep file (a TOML file with ``scenario = ...`` at the top and no [robot] section)."""
    p = Path(path)
    if p.suffix.lower() != ".toml" or not p.is_file():
        return False
    try:
        raw = read_sweep_file(p)
    except ConfigError:
        return False
    return "scenario" in raw and "robot" not in raw


__all__ = [
    "SAMPLE_KINDS",
    "SIGNIFICANT_DIGITS",
    "Axis",
    "Range",
    "RunSpec",
    "Sample",
    "SweepSpec",
    "apply_run",
    "check_key",
    "is_sweep_file",
    "parse_values",
    "run_id",
    "spec_from_command_line",
    "split_grid_option",
]
