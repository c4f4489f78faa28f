"""What a sweep costs: throughput on 1 and 2 workers, the overhead of a run, a 2,000-run sweep resumed after a kill.

``python -m defic_arm.sweep.bench`` measures, and prints (``--json``: as JSON):

- **throughput and overhead**, local pool and Dask LocalCluster: ``--runs`` runs of ``panda_wall`` as shipped
  (2 s simulated, ``K_I`` from 20 to 200). The baseline is the loop a user would write in one process
  (``build``, ``run``, ``run_record``: the checks, the simulation and the summary of each run, nothing else);
  then the same runs as a sweep into a folder on 1 and on 2 workers (the pool or the cluster started and warmed
  up first: its start is not a per-run cost). Speedup: the 1-worker sweep's time over the 2-worker one's.
  Overhead per run: the sweep's time on all its workers less the time its runs took in them (their rows'
  ``wall_time``: build, simulation, summary), over the number of runs: the up-front check of every run,
  scheduling, sending the row back, writing the journal and the table; as a share of one baseline run too.
  Beside it, a run's own time in a worker, and the whole sweep's worker time over the baseline loop's (end to
  end: what a user gains or loses against writing the loop, the check included). The machine may be shared:
  each timing waits until its cores are idle, is the best of ``--repeats``, and has the busy share of all the
  machine's cores during it reported beside it (0.5 is one core, ours, for the baseline and one worker; 1.0 for
  two). The runs take the Python path (``simulation.engine = "python"``; ``--engine default`` leaves the
  scenario's engine).
- **a 2,000-run rail sweep** (``--rail``): Table I's rail over 40 gains x 50 true masses, 1 s runs 2 cm from the
  wall, through the command line on 2 workers, once uninterrupted, once killed (SIGKILL to the whole process
  group) when about half its rows are in, then started again with the same command; the two tables compared
  row for row (wall time aside), and the journal checked for repeated rows.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

#: The Panda runs' gains.
PANDA_GAINS = (20.0, 200.0)

#: The rail sweep's grid: 40 gains x 50 true masses (payload 0 to 4.9 kg on the 5 kg cart), 1 s runs that start
#: 2 cm from the wall (the impact at 0.2 s: the second after it tells the outcomes apart; from Table I's 0.28 m
#: every run would still be bouncing at 1 s).
RAIL_GRID = ("controller.K_I=20:800:40", "robot.payload_mass=0:4.9:50")
RAIL_SET = ("simulation.duration=1.0", "surface.gap=0.02")


#: Before each timing, wait (at most this long [s]) until the machine's cores are idle: others may share them.
QUIET_TIMEOUT = 900.0

#: The machine counts as idle below this busy share of all its cores.
QUIET_BUSY = 0.1


def _cpu_times() -> tuple[float, float]:
    """(busy, total) jiffies of all the machine's cores (Linux's /proc/stat)."""
    with open("/proc/stat") as fh:
        values = [float(v) for v in fh.readline().split()[1:]]
    idle = values[3] + (values[4] if len(values) > 4 else 0.0)
    return sum(values) - idle, sum(values)


def busy_share(seconds: float = 2.0) -> float:
    """The share of the machine's cores busy over the next ``seconds``."""
    b0, t0 = _cpu_times()
    time.sleep(seconds)
    b1, t1 = _cpu_times()
    return (b1 - b0) / max(t1 - t0, 1e-9)


def wait_for_quiet(timeout: float = QUIET_TIMEOUT) -> float:
    """Wait until the machine is idle (another user's jobs done), at most ``timeout`` [s]; the busy share seen last."""
    deadline = time.monotonic() + timeout
    share = busy_share()
    while share > QUIET_BUSY and time.monotonic() < deadline:
        time.sleep(5.0)
        share = busy_share()
    return share


class _Busy:
    """The machine's busy share over a block of code (ours and anyone else's)."""

    def __enter__(self) -> _Busy:
        self._start = _cpu_times()
        return self

    def __exit__(self, *exc: object) -> None:
        b1, t1 = _cpu_times()
        self.share = (b1 - self._start[0]) / max(t1 - self._start[1], 1e-9)


def _engine(engine: str | None) -> list[str]:
    """The override that selects ``engine`` (none when the scenario has no engine key, or ``engine`` is None)."""
    from defic_arm.scenario import SCHEMA

    if engine is None or "engine" not in SCHEMA["simulation"]:
        return []
    return [f'simulation.engine="{engine}"']


def _gains(n: int) -> list[float]:
    return [float(f"{g:.6g}") for g in np.geomspace(PANDA_GAINS[0], PANDA_GAINS[1], n)]


def baseline(n: int, engine: str | None = "python") -> float:
    """The user's own loop over the ``n`` Panda runs, in this process [s]."""
    from defic_arm.experiment import build
    from defic_arm.run import run_record
    from defic_arm.scenario import load_scenario
    from defic_arm.sweep.spec import apply_run

    base = load_scenario("panda_wall", _engine(engine))
    start = time.perf_counter()
    for K in _gains(n):
        experiment = build(apply_run(base, [("controller.K_I", K)], 0))
        run_record(experiment, experiment.run())
    return time.perf_counter() - start


def timed_sweep(n: int, backend: Any, engine: str | None = "python") -> tuple[float, float]:
    """The ``n`` Panda runs as a sweep into a fresh folder on ``backend``, after a warm-up sweep of 2 runs.

    Returns the sweep's elapsed time and the sum of its runs' own times in their workers (the rows' ``wall_time``:
    build, simulation, summary) [s].
    """
    from defic_arm.sweep import column, sweep

    with tempfile.TemporaryDirectory() as folder:
        overrides = _engine(engine)
        sweep("panda_wall", {"controller.K_I": [11.0, 12.0]}, overrides=overrides, backend=backend)  # imports, caches
        start = time.perf_counter()
        table = sweep(
            "panda_wall", {"controller.K_I": _gains(n)}, overrides=overrides, backend=backend, out=Path(folder) / "s"
        )
        elapsed = time.perf_counter() - start
    if table.num_rows != n:
        raise RuntimeError(f"the sweep gave {table.num_rows} rows of {n}")
    return elapsed, float(column(table, "wall_time").sum())


def _best(measure: Any, repeats: int, busy: dict[str, float], name: str) -> Any:
    """The fastest of ``repeats`` measurements, each taken once the machine is quiet.

    The first of what ``measure`` returns is the time; the machine's busy share during the fastest is kept in
    ``busy[name]``.
    """
    best: Any = None
    for _ in range(repeats):
        wait_for_quiet()
        with _Busy() as b:
            result = measure()
        first = result[0] if isinstance(result, tuple) else result
        if best is None or first < (best[0] if isinstance(best, tuple) else best):
            best, busy[name] = result, b.share
    return best


def throughput(n: int, repeats: int, where: str, engine: str | None = "python") -> dict[str, Any]:
    """Speedup and overhead on ``where`` (``"local"`` or ``"dask"``), against the baseline loop (module docstring)."""
    busy: dict[str, float] = {}
    bare = _best(lambda: baseline(n, engine), repeats, busy, "baseline")
    times: dict[int, tuple[float, float]] = {}
    for workers in (1, 2):
        if where == "local":
            from defic_arm.sweep.local import LocalPool

            with LocalPool(workers) as pool:
                pool.warm_up()
                times[workers] = _best(lambda: timed_sweep(n, pool, engine), repeats, busy, f"{workers}_workers")
        else:
            from defic_arm.sweep.cluster import DaskBackend, local_cluster

            with local_cluster(workers) as client:
                backend = DaskBackend(client)
                times[workers] = _best(lambda: timed_sweep(n, backend, engine), repeats, busy, f"{workers}_workers")  # noqa: B023
    per_run = bare / n
    report: dict[str, Any] = {
        "backend": where,
        "engine": engine or "default",
        "runs": n,
        "baseline_s": bare,
        "baseline_per_run_s": per_run,
        "speedup_2_over_1": times[1][0] / times[2][0],
    }
    for workers, (elapsed, in_workers) in times.items():
        overhead = (elapsed * workers - in_workers) / n
        report[f"{workers}_worker"] = {
            "elapsed_s": elapsed,
            "run_in_worker_s": in_workers / n,
            "overhead_per_run_s": overhead,
            "overhead_share_of_a_run": overhead / per_run,
            "end_to_end_per_run_s": elapsed * workers / n,
            "end_to_end_over_baseline": elapsed * workers / bare,
        }
    report["machine_busy_share"] = busy
    return report


def _command(out: Path, engine: str | None = "python") -> list[str]:
    command = [sys.executable, "-m", "defic_arm.cli", "sweep", "rail_1dof", "--out", str(out), "--workers", "2"]
    for grid in RAIL_GRID:
        command += ["--grid", grid]
    for item in (*RAIL_SET, *_engine(engine)):
        command += ["--set", item]
    return [*command, "--quiet"]


def rail_sweep(folder: Path, engine: str | None = "python") -> dict[str, Any]:
    """The 2,000-run rail sweep, uninterrupted and killed then resumed (module docstring)."""
    from defic_arm.sweep import load_table, table_rows
    from defic_arm.sweep.runner import same_row
    from defic_arm.sweep.store import JOURNAL_FILE

    whole, killed = folder / "whole", folder / "killed"
    for f in (whole, killed):
        shutil.rmtree(f, ignore_errors=True)
    start = time.perf_counter()
    subprocess.run(_command(whole, engine), check=True)
    t_whole = time.perf_counter() - start
    reference = load_table(whole)

    start = time.perf_counter()
    proc = subprocess.Popen(_command(killed, engine), start_new_session=True)
    journal = killed / JOURNAL_FILE
    half = reference.num_rows // 2
    while proc.poll() is None:
        if journal.exists() and journal.read_bytes().count(b"\n") >= half:
            os.killpg(proc.pid, signal.SIGKILL)
            break
        time.sleep(0.2)
    proc.wait()
    t_first = time.perf_counter() - start
    rows_at_kill = sum(1 for line in journal.read_bytes().split(b"\n") if line.endswith(b"}"))
    start = time.perf_counter()
    subprocess.run(_command(killed, engine), check=True)
    t_resume = time.perf_counter() - start
    resumed = load_table(killed)
    lines = [json.loads(line) for line in journal.read_bytes().splitlines()]
    ids = [row["run_id"] for row in lines]
    a, b = table_rows(reference), table_rows(resumed)
    return {
        "runs": reference.num_rows,
        "uninterrupted_s": t_whole,
        "killed_after_s": t_first,
        "rows_at_kill": rows_at_kill,
        "resumed_s": t_resume,
        "journal_rows": len(ids),
        "distinct_run_ids": len(set(ids)),
        "tables_equal": reference.column_names == resumed.column_names
        and len(a) == len(b)
        and all(map(same_row, a, b)),
        "outcomes": dict(
            zip(*np.unique(reference.column("outcome_class").to_pylist(), return_counts=True), strict=True)
        ),
    }


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark (module docstring)."""
    parser = argparse.ArgumentParser(prog="python -m defic_arm.sweep.bench", description=__doc__.split("\n")[0])
    parser.add_argument("--runs", type=int, default=40, help="Panda runs per measurement (default 40)")
    parser.add_argument("--repeats", type=int, default=2, help="repeats, the best kept (default 2)")
    parser.add_argument("--backend", choices=("local", "dask", "both", "none"), default="both")
    parser.add_argument("--rail", metavar="FOLDER", help="also run the 2,000-run rail sweep in FOLDER")
    parser.add_argument(
        "--engine",
        default="python",
        help='the runs\' simulation.engine (default "python"; "default": as the scenario has it)',
    )
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    args = parser.parse_args(argv)
    report: dict[str, Any] = {"cores": os.cpu_count(), "load_average": os.getloadavg()}
    engine = None if args.engine == "default" else args.engine
    for where in ("local", "dask"):
        if args.backend in (where, "both"):
            report[where] = throughput(args.runs, args.repeats, where, engine)
            report[f"{where}_load_average"] = os.getloadavg()
    if args.rail:
        report["rail_2000"] = rail_sweep(Path(args.rail), engine)
    if args.json:
        print(json.dumps(report, indent=2, default=lambda x: x.item() if hasattr(x, "item") else str(x)))
        return 0
    for where in ("local", "dask"):
        if where in report:
            r = report[where]
            one, two = r["1_worker"], r["2_worker"]
            print(
                f"{where}: {r['runs']} Panda runs of 2 s ({r['engine']}); the loop in one process: "
                f"{r['baseline_per_run_s'] * 1e3:.0f} ms a run. Sweep on 1 worker {one['elapsed_s']:.2f} s, on 2 "
                f"{two['elapsed_s']:.2f} s: speedup {r['speedup_2_over_1']:.2f}x. Overhead (check, scheduling, rows) "
                f"{one['overhead_per_run_s'] * 1e3:.1f} ms a run on 1 worker "
                f"({100 * one['overhead_share_of_a_run']:.1f} % of a run), {two['overhead_per_run_s'] * 1e3:.1f} ms on "
                "2; a run in a worker "
                f"{one['run_in_worker_s'] * 1e3:.0f} ms; end to end {one['end_to_end_over_baseline']:.3f}x the loop"
            )
    if "rail_2000" in report:
        r = report["rail_2000"]
        print(
            f"rail: {r['runs']} runs uninterrupted in {r['uninterrupted_s']:.0f} s; killed after {r['rows_at_kill']} "
            f"rows ({r['killed_after_s']:.0f} s), resumed in {r['resumed_s']:.0f} s; journal {r['journal_rows']} rows, "
            f"{r['distinct_run_ids']} distinct; tables equal: {r['tables_equal']}"
        )
    print(f"load average at the end: {os.getloadavg()}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
