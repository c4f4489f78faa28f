"""One run of a sweep, and one row of its table: the function every worker calls.

A row holds, in this order: ``run`` (the run's index in the run list), ``run_id``, one column per parameter
(``section.key``: the value set; a list as JSON text), ``seed``, ``outcome_class``, ``outcome``, every metric
of ``summary.json`` (:func:`defic_arm.run.run_record`: the :class:`~defic_arm.analysis.Summary` fields, the
residual of (17) by phase as ``residual_17_rms.approach`` ...), ``message`` (why the run stopped early), the
columns of the sweep's measure if it has one, ``wall_time`` (the run in its worker: build, simulation,
summary [s]) and, when trajectories are kept, ``trajectory`` (its file, relative to the sweep folder).
Everything but ``wall_time`` depends on the parameters and the seed alone: the same row whatever the worker.

The outcome classes (:data:`OUTCOME_CLASSES`), from the run's outcome (:mod:`defic_arm.outcome`):

=================  ===========================================================================================
class              the run
=================  ===========================================================================================
``settled``        settled: the normal force within 2 % of the desired one from its settling time to the end
``not settled``    in contact at the end, the force outside the 2 % band there
``bouncing``       not settled, and it left the surface and touched it again in the last quarter of the run
``thrown off``     it touched the surface and is off it for the whole last quarter of the run (``lost contact``)
``no contact``     it never touched the surface
``limit reached``  a joint went past a URDF position limit or above its velocity limit
``diverged``       the state became non-finite or faster than ``simulation.max_speed``; the run stopped
``completed``      a free-motion run (no surface)
``error``          the run raised an error (the message says which); a resumed sweep runs it again
=================  ===========================================================================================

A run stopped by Ctrl-C gives no row (:class:`KeyboardInterrupt` goes through): a resumed sweep runs it again.

A run in a thread that is not its process's main thread (a Dask worker's task thread, beside the worker's
event loop) holds the GIL in slices of :data:`THREAD_SWITCH_INTERVAL` rather than Python's 5 ms, so that the
event loop's wake-ups do not cut the simulator's Python loop 200 times a second (measured: 10 to 25 % of a
Panda run's time); the interval is restored when the last such run of the process ends.
"""

from __future__ import annotations

import contextlib
import json
import math
import sys
import threading
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from defic_arm.errors import ConfigError, DeficArmError, SimulationDivergedError, SimulationInterruptedError
from defic_arm.scenario import Scenario
from defic_arm.sweep.spec import RunSpec, apply_run, plain

#: Outcome (:data:`defic_arm.outcome.OUTCOMES`) to outcome class (module docstring).
OUTCOME_CLASSES: dict[str, str] = {
    "settled": "settled",
    "not settled": "not settled",
    "bouncing": "bouncing",
    "lost contact": "thrown off",
    "no contact": "no contact",
    "limit reached": "limit reached",
    "diverged": "diverged",
    "completed": "completed",
    "error": "error",
}

#: The classes from the most benign to the worst: what a map shows when several runs share a cell.
CLASS_ORDER: tuple[str, ...] = (
    "settled",
    "completed",
    "not settled",
    "no contact",
    "bouncing",
    "limit reached",
    "thrown off",
    "diverged",
    "error",
)

#: Columns that come last in a row, in this order.
TRAILING_COLUMNS = ("message", "wall_time", "trajectory")

#: Folder of the saved trajectories, inside the sweep's folder.
TRAJECTORY_DIR = "runs"

#: The GIL's switch interval [s] while a run goes on in a thread that is not the main one (module docstring).
THREAD_SWITCH_INTERVAL = 0.05

_switch_lock = threading.Lock()
_switch_state = {"runs": 0, "interval": 0.0}


@contextlib.contextmanager
def _long_gil_slices() -> Iterator[None]:
    """Widen the GIL's switch interval for the block, in a thread that is not the main one (module docstring)."""
    if threading.current_thread() is threading.main_thread():
        yield
        return
    with _switch_lock:
        if _switch_state["runs"] == 0:
            _switch_state["interval"] = sys.getswitchinterval()
            sys.setswitchinterval(max(THREAD_SWITCH_INTERVAL, _switch_state["interval"]))
        _switch_state["runs"] += 1
    try:
        yield
    finally:
        with _switch_lock:
            _switch_state["runs"] -= 1
            if _switch_state["runs"] == 0:
                sys.setswitchinterval(_switch_state["interval"])


@dataclass(frozen=True)
class RunContext:
    """What every run of a sweep shares (sent once to each worker).

    Attributes:
        scenario: The base scenario.
        controller: The law instead of the scenario's, or ``None``.
        measure: ``measure(experiment, trajectory) -> {column: value}``, or ``None``.
        trajectory_dir: Folder to save each run's trajectory in, or ``None`` (not saved).
    """

    scenario: Scenario
    controller: str | None = None
    measure: Any = None
    trajectory_dir: str | None = None


def outcome_class(outcome: str) -> str:
    """The outcome class of an outcome (module docstring)."""
    return OUTCOME_CLASSES.get(outcome, outcome)


def check_run(context: RunContext, run: RunSpec) -> str | None:
    """Every check of one run, as :func:`defic_arm.experiment.build` makes them; the error's text, or ``None``."""
    from defic_arm.experiment import build

    try:
        build(apply_run(context.scenario, run.params, run.seed), controller=context.controller)
    except DeficArmError as err:
        return str(err)
    return None


def check_runs(context: RunContext, runs: Sequence[RunSpec]) -> list[tuple[int, str]]:
    """:func:`check_run` for each run; ``(index, message)`` of those that fail."""
    out = []
    for run in runs:
        message = check_run(context, run)
        if message is not None:
            out.append((run.index, message))
    return out


def run_row(context: RunContext, run: RunSpec) -> dict[str, Any]:
    """Run one run and return its row (module docstring); an error of the run is a row of class ``error``."""
    with _long_gil_slices():
        return _run_row(context, run)


def _run_row(context: RunContext, run: RunSpec) -> dict[str, Any]:
    from defic_arm.experiment import build
    from defic_arm.run import run_record

    start = time.perf_counter()
    path = None
    try:
        experiment = build(apply_run(context.scenario, run.params, run.seed), controller=context.controller)
        message = None
        try:
            traj = experiment.run(meta={"run_id": run.run_id, "sweep_run": run.index})
        except SimulationDivergedError as err:
            traj, message = err.trajectory, str(err)
            traj.meta.update(diverged_at=err.time, diverged=message)
        except SimulationInterruptedError as err:
            raise KeyboardInterrupt(str(err)) from err
        record = run_record(experiment, traj, message)
        extra = dict(context.measure(experiment, traj)) if context.measure is not None else {}
        row = _row(run, record, extra)
        if context.trajectory_dir is not None:
            path = f"{TRAJECTORY_DIR}/{run.run_id}.npz"
            traj.save(Path(context.trajectory_dir) / f"{run.run_id}.npz")
    except (KeyboardInterrupt, MemoryError):
        raise
    except Exception as err:
        row = _row(run, {"outcome": "error", "message": f"{type(err).__name__}: {err}"}, {})
        path = None
    row["wall_time"] = time.perf_counter() - start
    if context.trajectory_dir is not None:
        row["trajectory"] = path
    return row


def _row(run: RunSpec, record: Mapping[str, Any], extra: Mapping[str, Any]) -> dict[str, Any]:
    row: dict[str, Any] = {"run": run.index, "run_id": run.run_id}
    for key, value in run.params:
        row[key] = cell(value)
    row["seed"] = run.seed
    outcome = str(record.get("outcome"))
    row["outcome_class"] = outcome_class(outcome)
    row["outcome"] = outcome
    for key, value in record.items():
        if key in ("outcome", "message"):
            continue
        if isinstance(value, Mapping):
            for inner, v in value.items():
                row[f"{key}.{inner}"] = cell(v)
        elif key == "joints_at_limit":
            row[key] = ", ".join(map(str, value)) if value else None
        else:
            row[key] = cell(value)
    row["message"] = record.get("message")
    for key, value in extra.items():
        if key in row or key in TRAILING_COLUMNS:
            raise ConfigError(f"the sweep's measure returns {key!r}, a column the row already has: rename it")
        row[str(key)] = cell(value)
    return row


def cell(value: Any) -> Any:
    """A value as a table cell: ``None``, a bool, an int, a float, or a string (lists and tables as JSON text)."""
    value = plain(value)
    if value is None or isinstance(value, (bool, int, str)):
        return value
    if isinstance(value, float):
        return value
    return json.dumps(value, allow_nan=True)


def same_row(a: Mapping[str, Any], b: Mapping[str, Any], ignore: Sequence[str] = ("wall_time",)) -> bool:
    """Whether two rows are equal but for ``ignore`` (NaN equal to NaN)."""
    keys = (set(a) | set(b)) - set(ignore)
    for key in keys:
        x, y = a.get(key), b.get(key)
        if isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y):
            continue
        if x != y or type(x) is not type(y):
            return False
    return True


__all__ = [
    "CLASS_ORDER",
    "OUTCOME_CLASSES",
    "RunContext",
    "cell",
    "check_run",
    "check_runs",
    "outcome_class",
    "run_row",
    "same_row",
]
