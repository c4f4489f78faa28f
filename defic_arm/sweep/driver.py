"""Running a sweep: check every run, compute the missing ones where asked, keep each row, write the table.

:func:`sweep` (from Python) and :func:`run_sweep` (a :class:`~defic_arm.sweep.spec.SweepSpec`, what
``defic-arm sweep`` builds) do, in this order:

1. make the run list (:meth:`SweepSpec.runs`) and open the folder (``out``): refuse a folder that holds another
   sweep, read the rows it has (:class:`~defic_arm.sweep.store.SweepStore`); the runs still to do are those
   without a row, or whose row is an ``error``;
2. check every run still to do, on the backend, before any simulation: its scenario (typed, checked values)
   and its experiment (:func:`defic_arm.experiment.build`: every check the package makes before a run), once
   a parameter set (the seed changes no check). One bad value anywhere refuses the whole sweep, the run, its
   parameters and the key named (:class:`~defic_arm.errors.ConfigError`);
3. compute the runs (:func:`~defic_arm.sweep.runner.run_row`) on the backend, appending each row to the
   journal as it comes back, a progress bar over the whole sweep;
4. write the table (Parquet and CSV) in the order of the run list, whatever the order the rows came back in,
   and return it: when the sweep completes, and also when it stops (Ctrl-C, a full disk, runs lost), before
   the error goes on.

Where: ``workers=None`` (default) a local pool of one process a core; ``workers=N`` ``N`` processes;
``workers=0`` this process; ``scheduler=ADDRESS`` (or a ``distributed.Client``) a Dask cluster;
``backend=`` an open backend, reused across sweeps (:mod:`defic_arm.sweep.backend`).
"""

from __future__ import annotations

import json
import math
import os
import sys
from collections.abc import Mapping, Sequence
from typing import Any

from defic_arm.errors import ConfigError
from defic_arm.scenario import Scenario
from defic_arm.sweep.backend import open_backend
from defic_arm.sweep.errors import SweepIncompleteError
from defic_arm.sweep.progress import SweepProgress
from defic_arm.sweep.runner import RunContext, check_runs, run_row
from defic_arm.sweep.spec import RunSpec, Sample, SweepSpec
from defic_arm.sweep.store import MemoryStore, SweepStore

#: Check tasks hold at most this many runs.
CHECK_CHUNK = 32


def sweep(
    scenario: str | os.PathLike[str] | Scenario,
    grid: Mapping[str, Any] | None = None,
    *,
    sample: Sample | None = None,
    points: Sequence[Mapping[str, Any]] = (),
    overrides: Sequence[str] | Mapping[str, Any] | None = None,
    seeds: int | Sequence[int] | None = None,
    controller: str | None = None,
    measure: Any = None,
    out: str | os.PathLike[str] | None = None,
    trajectories: bool = False,
    workers: int | None = None,
    scheduler: Any = None,
    backend: Any = None,
    progress: bool = False,
) -> Any:
    """Run ``scenario`` over ``grid`` (and samples, points, seeds) and return the table, a ``pyarrow.Table``.

    Example::

        table = sweep("rail_1dof", {"controller.K_I": "10:400:40", "nominal.mass_scale": [0.5, 1.0, 1.6]},
                      overrides=["simulation.duration=1.0"], out="out/rail_sweep")

    Args:
        scenario: A shipped scenario's name, a scenario file, or a :class:`~defic_arm.scenario.Scenario`.
        grid: ``{"section.key": values}``, values as ``"start:stop:num[:log]"``, ``"v1,v2"`` or a list.
        sample: Random or Latin-hypercube points (:class:`~defic_arm.sweep.spec.Sample`).
        points: Explicit parameter sets, ``[{"section.key": value, ...}, ...]``.
        overrides: Fixed for every run: ``["section.key=value", ...]`` or ``{"section.key": value}``.
        seeds: A count (the scenario's ``sensor.seed`` and the next ones) or a list of seeds; default: the
            scenario's seed alone.
        controller: The law to run instead of the scenario's.
        measure: ``measure(experiment, trajectory) -> {column: value}``: more columns, computed in the worker.
        out: The sweep's folder (resumable, :mod:`~defic_arm.sweep.store`); ``None`` keeps nothing on disk.
        trajectories: Also save each run's trajectory into ``out/runs/``.
        workers: ``None``: one process a core; ``N``: ``N`` processes; ``0``: this process.
        scheduler: A Dask scheduler's address, or a ``distributed.Client``.
        backend: An open backend (:mod:`~defic_arm.sweep.backend`), left open.
        progress: Show a progress bar on stderr.

    Raises:
        ConfigError: A bad parameter or value (before any run), named with its run.
        DeficArmError: ``out`` holds another sweep or cannot be written; a row that cannot be written.
        SweepIncompleteError: Some runs did not come back (their workers were lost); the table holds the rest.
    """
    spec = SweepSpec.make(
        scenario,
        grid,
        sample=sample,
        points=points,
        overrides=overrides,
        seeds=seeds,
        controller=controller,
        trajectories=trajectories,
        measure=measure,
    )
    return run_sweep(spec, out=out, workers=workers, scheduler=scheduler, backend=backend, progress=progress)


def run_sweep(
    spec: SweepSpec,
    *,
    out: str | os.PathLike[str] | None = None,
    workers: int | None = None,
    scheduler: Any = None,
    backend: Any = None,
    progress: bool = False,
) -> Any:
    """Run a sweep (module docstring) and return its table; see :func:`sweep` for the arguments and errors."""
    _not_while_importing_main()
    runs = spec.runs()
    if spec.trajectories and out is None:
        raise ConfigError("trajectories are saved into the sweep's folder: give out=FOLDER (--out)")
    store: MemoryStore = SweepStore(out) if out is not None else MemoryStore()
    fingerprint = spec.fingerprint()
    with store:
        store.open(fingerprint, spec.identity())
        todo = [r for r in runs if r.run_id not in store.rows or store.rows[r.run_id].get("outcome_class") == "error"]
        trajectory_dir = str(store.trajectory_dir.resolve()) if spec.trajectories and store.trajectory_dir else None
        context = RunContext(spec.scenario, spec.controller, spec.measure, trajectory_dir)
        with open_backend(workers, scheduler, backend, runs=len(todo)) as where:
            _check(where, context, todo, len(runs), progress)
            store.commit(spec.record() | {"runs": len(runs)})
            bar = SweepProgress(len(runs), len(runs) - len(todo), enabled=progress)
            lost: list[RunSpec] = []
            reasons: list[str] = []
            finished = False
            try:
                keys = [f"defic-run-{fingerprint}-{r.run_id}" for r in todo]
                for i, result in where.map_unordered(run_row, context, todo, keys):
                    if isinstance(result, BaseException):
                        lost.append(todo[i])
                        reasons.append(f"{type(result).__name__}: {result}")
                        bar.lost()
                        continue
                    store.append(result)
                    bar.row(result)
                finished = True
            finally:
                bar.close()
                table = _finish(store, runs, finished)
    if lost:
        lost.sort(key=lambda r: r.index)
        raise SweepIncompleteError(
            f"{len(lost)} of {len(runs)} runs did not come back (run {lost[0].index}, {lost[0].describe()}: "
            f"{reasons[0]}); the table holds the {table.num_rows} that did: run the same command again to run the "
            "missing ones",
            table,
            lost,
            reasons,
        )
    return table


def _not_while_importing_main() -> None:
    """Refuse a sweep started by a worker process while it imports the main script (an unguarded script).

    Raises:
        RuntimeError: Always, in that case: the script must guard its code with ``if __name__ == "__main__":``.
    """
    import multiprocessing

    if getattr(multiprocessing.current_process(), "_inheriting", False):
        raise RuntimeError(
            "a sweep was started while a worker process imported the main script: a script that runs a sweep on "
            'worker processes must guard its code with if __name__ == "__main__": (as multiprocessing and Dask need)'
        )


def _finish(store: MemoryStore, runs: list[RunSpec], finished: bool) -> Any:
    """Write the table; when the sweep stops on an error, a failure to write it does not hide that error."""
    if finished:
        return store.finish(runs)
    try:
        return store.finish(runs)
    except Exception as err:
        print(f"defic-arm: the sweep's table could not be written ({err})", file=sys.stderr)
        return None


def _check(where: Any, context: RunContext, todo: list[RunSpec], total: int, progress: bool) -> None:
    """Check every run still to do, once a parameter set, on the backend (module docstring, step 2).

    Raises:
        ConfigError: The first failing run (by index), its parameters and the error; how many others fail.
    """
    firsts: dict[str, RunSpec] = {}
    for run in todo:
        firsts.setdefault(json.dumps(run.params, default=str), run)
    distinct = list(firsts.values())
    if not distinct:
        return
    size = max(1, min(CHECK_CHUNK, math.ceil(len(distinct) / (4 * where.workers))))
    chunks = [distinct[i : i + size] for i in range(0, len(distinct), size)]
    failures: list[tuple[int, str]] = []
    bar = SweepProgress(len(distinct), enabled=progress and len(distinct) > 8, desc="checking")
    try:
        for i, result in where.map_unordered(check_runs, context, chunks):
            if isinstance(result, BaseException):
                raise ConfigError(f"the sweep's runs could not be checked: {type(result).__name__}: {result}")
            failures += result
            bar.advance(len(chunks[i]))
    finally:
        bar.close()
    if failures:
        failures.sort()
        index, message = failures[0]
        run = next(r for r in distinct if r.index == index)
        others = len(failures) - 1
        more = (
            f"; {others} other parameter set{'s' if others > 1 else ''} fail{'' if others > 1 else 's'} too"
            if others
            else ""
        )
        raise ConfigError(
            f"the sweep is refused, nothing was run: run {index} of {total} ({run.describe()}): {message}{more}"
        )


__all__ = ["run_sweep", "sweep"]
