"""Parameter sweeps: the run list, one checked table, resumable and deterministic, on a local pool and on Dask.

The runs are the rail of Table I 2 cm from its wall for 0.4 s (:data:`FAST`): an impact and its rebound, a
tenth of a second of computing each. A :class:`Probe` measure logs every run that finished computing (its
process and its gain) into a file, so that a test can tell what ran, where, and how often.
"""

from __future__ import annotations

import csv
import errno
import json
import logging
import math
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from defic_arm.errors import ConfigError, DeficArmError
from defic_arm.sweep import (
    CLASS_ORDER,
    Range,
    Sample,
    SweepSpec,
    column,
    load_table,
    sweep,
    table_rows,
)
from defic_arm.sweep.runner import OUTCOME_CLASSES, same_row
from defic_arm.sweep.spec import Axis, parse_values, spec_from_command_line
from defic_arm.sweep.store import JOURNAL_FILE, SweepStore

ROOT = Path(__file__).resolve().parent.parent

#: Short rail runs: 2 cm from the wall, 0.4 s.
FAST = ["surface.gap=0.02", "simulation.duration=0.4"]

GRID = {"controller.K_I": [60.0, 115.0, 300.0], "robot.payload_mass": [0.0, 3.0]}


@dataclass(frozen=True)
class Probe:
    """A sweep measure that appends ``PID K_I PAYLOAD`` to ``path`` for every run that finished; no column."""

    path: str

    def __call__(self, experiment: Any, trajectory: Any) -> dict[str, Any]:
        scenario = experiment.scenario
        with open(self.path, "a") as fh:
            fh.write(f"{os.getpid()} {scenario.controller.K_I!r} {scenario.robot.payload_mass!r}\n")
        return {}


def executions(path: Path) -> list[tuple[int, tuple[float, float]]]:
    """``(pid, (K_I, payload))`` of every run that finished computing, in order."""
    if not path.exists():
        return []
    return [(int(p), (float(k), float(m))) for p, k, m in (line.split() for line in path.read_text().splitlines())]


def repeated(ran: list[tuple[int, tuple[float, float]]]) -> dict[tuple[float, float], list[int]]:
    """The runs computed more than once, with the processes that computed them, in order."""
    by: dict[tuple[float, float], list[int]] = {}
    for pid, run in ran:
        by.setdefault(run, []).append(pid)
    return {run: pids for run, pids in by.items() if len(pids) > 1}


def same_tables(a: Any, b: Any) -> bool:
    ra, rb = table_rows(a), table_rows(b)
    return a.column_names == b.column_names and len(ra) == len(rb) and all(map(same_row, ra, rb))


@pytest.fixture(scope="module")
def reference() -> Any:
    """The grid computed in this process, one run after the other: what every other way must give."""
    return sweep("rail_1dof", GRID, overrides=FAST, workers=0)


@pytest.fixture(scope="module")
def big_grid() -> dict[str, list[float]]:
    return {"controller.K_I": [float(k) for k in range(40, 400, 30)], "robot.payload_mass": [0.0, 3.0]}


@pytest.fixture(scope="module")
def big_reference(big_grid: dict[str, list[float]]) -> Any:
    return sweep("rail_1dof", big_grid, overrides=FAST, workers=2)


# ------------------------------------------------------------------------------------------------ the run list
def test_a_range_is_start_stop_num_with_both_ends():
    assert parse_values("10:400:40") == list(range(10, 401, 10))
    assert parse_values("1e4:1e6:3:log") == [1e4, 1e5, 1e6]
    assert parse_values("0:0.01:11")[3] == 0.003  # rounded to 12 significant digits


def test_a_list_parses_each_value_as_toml_and_a_bare_word_as_a_string():
    assert Axis("nominal.mass_scale", tuple(parse_values("0.5,1,1.6"))).values == (0.5, 1.0, 1.6)
    assert parse_values("defic,fic") == ["defic", "fic"]
    assert parse_values("[1,0,0],[0,1,0]") == [[1, 0, 0], [0, 1, 0]]


def test_bad_grids_are_refused_by_name():
    with pytest.raises(ConfigError, match="num must be >= 1"):
        parse_values("10:400:0")
    with pytest.raises(ConfigError, match="a log range needs start and stop > 0"):
        parse_values("0:1:3:log")
    with pytest.raises(ConfigError, match=r"unknown key 'K_J' \(did you mean"):
        SweepSpec.make("rail_1dof", {"controller.K_J": [1.0]})
    with pytest.raises(ConfigError, match="sensor.seed is the sweep's seed column"):
        SweepSpec.make("rail_1dof", {"sensor.seed": [1, 2]})
    with pytest.raises(ConfigError, match="repeats a value"):
        SweepSpec.make("rail_1dof", {"controller.K_I": [1.0, 1]})


def test_the_run_list_is_the_product_of_the_grids_the_last_varying_fastest_and_the_seeds_faster_still():
    spec = SweepSpec.make("rail_1dof", {"controller.K_I": [10, 20], "nominal.mass_scale": [0.5, 1.0]}, seeds=2)
    runs = spec.runs()
    assert [r.index for r in runs] == list(range(8))
    assert [(dict(r.params)["controller.K_I"], dict(r.params)["nominal.mass_scale"], r.seed) for r in runs[:4]] == [
        (10, 0.5, 0),
        (10, 0.5, 1),
        (10, 1.0, 0),
        (10, 1.0, 1),
    ]
    assert len({r.run_id for r in runs}) == 8


def test_a_run_id_is_its_values_and_seed_so_50_and_50_0_are_one_run():
    a = SweepSpec.make("rail_1dof", {"controller.K_I": [50]}).runs()[0]
    b = SweepSpec.make("rail_1dof", {"controller.K_I": [50.0]}).runs()[0]
    c = SweepSpec.make("rail_1dof", {"controller.K_I": [50.0]}, seeds=[3]).runs()[0]
    assert a.run_id == b.run_id != c.run_id


def test_a_latin_hypercube_puts_one_point_in_each_stratum_of_every_range_and_a_seed_repeats_it():
    ranges = (Range("controller.K_I", 10.0, 1000.0, log=True), Range("nominal.mass_scale", 0.5, 2.0))
    points = Sample(ranges, 20, "lhs", seed=7).points()
    k = np.array([p["controller.K_I"] for p in points])
    m = np.array([p["nominal.mass_scale"] for p in points])
    assert sorted(np.floor(np.log(k / 10) / np.log(100) * 20).astype(int)) == list(range(20))
    assert sorted(np.floor((m - 0.5) / 1.5 * 20).astype(int)) == list(range(20))
    assert Sample(ranges, 20, "lhs", seed=7).points() == points != Sample(ranges, 20, "lhs", seed=8).points()
    drawn = Sample(ranges, 50, "random", seed=1).points()
    assert all(10 <= p["controller.K_I"] <= 1000 and 0.5 <= p["nominal.mass_scale"] <= 2 for p in drawn)


def test_a_point_that_leaves_a_key_out_takes_the_base_scenarios_value():
    spec = SweepSpec.make("rail_1dof", points=[{"sensor.delay": 0.005}, {"sensor.cutoff_hz": 50.0}])
    first, second = (dict(r.params) for r in spec.runs())
    assert first == {"sensor.delay": 0.005, "sensor.cutoff_hz": None}
    assert second == {"sensor.delay": 0.0, "sensor.cutoff_hz": 50.0}


def test_a_sweep_file_gives_grids_samples_points_and_fixed_values_and_the_command_line_adds_to_it(tmp_path):
    path = tmp_path / "sweep.toml"
    path.write_text(
        'scenario = "rail_1dof"\ncontroller = "defic"\nseeds = 2\n'
        '[set]\n"simulation.duration" = 0.4\n'
        '[grid]\n"controller.K_I" = "50:150:3"\n[grid.nominal]\nmass_scale = [0.8, 1.0]\n'
        '[sample]\nkind = "lhs"\nn = 4\nseed = 3\n[sample.ranges]\n"surface.restitution" = { low = 0.3, high = 0.9 }\n'
    )
    spec = spec_from_command_line(str(path), grids=["controller.K_I=10,20"], overrides=["surface.gap=0.02"])
    assert spec.parameters == ("controller.K_I", "nominal.mass_scale", "surface.restitution")
    assert spec.scenario.simulation.duration == 0.4 and spec.scenario.surface.gap == 0.02
    assert spec.axes[0].values == (10, 20) and spec.seeds == (0, 1) and spec.controller == "defic"
    assert len(spec.runs()) == 2 * 2 * 4 * 2
    path.write_text('scenario = "rail_1dof"\n[grids]\n"controller.K_I" = [1]\n')
    with pytest.raises(ConfigError, match=r"unknown entry 'grids' \(did you mean 'grid'"):
        spec_from_command_line(str(path))


def test_the_shipped_sweep_file_is_a_valid_sweep():
    spec = spec_from_command_line(str(ROOT / "robots" / "sweeps" / "rail_mass_ratio.toml"))
    assert spec.parameters == ("controller.K_I", "robot.payload_mass") and len(spec.runs()) == 12 * 5
    assert spec.scenario.name == "rail_1dof" and spec.scenario.simulation.duration == 5.0


def test_one_bad_value_anywhere_refuses_the_whole_sweep_before_anything_runs_naming_the_run_and_the_key(tmp_path):
    log = tmp_path / "ran.txt"
    bad = r"run 4 of 6 \(controller.K_I=-300.0, robot.payload_mass=0.0, seed 0\): controller.K_I must be >= 0, got -300"
    with pytest.raises(ConfigError, match=bad + r".*1 other parameter set fails too"):
        sweep(
            "rail_1dof",
            {"controller.K_I": [60.0, 115.0, -300.0], "robot.payload_mass": [0.0, 3.0]},
            overrides=FAST,
            out=tmp_path / "s",
            measure=Probe(str(log)),
            workers=2,
        )
    assert not log.exists() and not (tmp_path / "s" / JOURNAL_FILE).exists()


def test_a_value_the_experiment_cannot_run_is_refused_with_the_experiments_reason():
    """The checks are every check build() makes: here a wall too stiff for the physics step."""
    with pytest.raises(
        ConfigError, match=r"run 1 of 2 \(surface.stiffness=1000000000.0, seed 0\): physics_dt=5e-05 s is too large"
    ):
        sweep("rail_1dof", {"surface.stiffness": [1e7, 1e9]}, overrides=FAST, workers=0)


# ------------------------------------------------------------------------------------------------ the table
def test_a_row_holds_the_parameters_the_seed_every_summary_metric_the_outcome_class_and_the_wall_time(reference):
    from dataclasses import fields

    from defic_arm.analysis import Summary

    names = reference.column_names
    assert names[:5] == ["run", "run_id", "controller.K_I", "robot.payload_mass", "seed"]
    assert {"outcome_class", "outcome", "message", "wall_time"} <= set(names)
    assert {f.name for f in fields(Summary)} <= set(names)
    assert {"residual_17_rms.approach", "residual_17_rms.contact"} <= set(names)
    assert reference.num_rows == 6 and list(column(reference, "run")) == list(range(6))
    assert set(column(reference, "outcome_class")) <= set(CLASS_ORDER)
    assert np.all(column(reference, "wall_time") > 0)


def test_each_outcome_has_its_class_and_a_diverged_run_is_a_row():
    assert OUTCOME_CLASSES["lost contact"] == "thrown off" and set(OUTCOME_CLASSES.values()) == set(CLASS_ORDER)
    table = sweep("rail_1dof", {"controller.K_I": [115.0]}, overrides=FAST, controller="fic", workers=0)
    (row,) = table_rows(table)
    assert row["outcome_class"] == "diverged" and "diverged between" in row["message"]


def test_the_local_pool_gives_the_same_rows_as_this_process_whatever_the_order_they_come_back_in(reference, tmp_path):
    table = sweep("rail_1dof", GRID, overrides=FAST, workers=2, out=tmp_path / "s")
    assert same_tables(table, reference)
    assert not np.array_equal(column(table, "wall_time"), column(reference, "wall_time"))


def test_the_folder_holds_the_table_as_parquet_and_csv_with_the_same_values(reference, tmp_path):
    sweep("rail_1dof", GRID, overrides=FAST, workers=0, out=tmp_path / "s")
    assert same_tables(load_table(tmp_path / "s"), reference)
    with open(tmp_path / "s" / "results.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [float(r["peak_contact_force"]) for r in rows] == list(column(reference, "peak_contact_force"))
    assert [r["outcome_class"] for r in rows] == list(column(reference, "outcome_class"))
    assert rows[0]["settling_time"] == "" and math.isnan(float(rows[0]["path_rms_error"] or "nan"))


def test_seeds_give_one_row_each_and_a_measure_adds_columns():
    from defic_arm.studies.sensor_stability import StabilityCriterion

    crit = StabilityCriterion(duration=0.4, window=0.1)
    table = sweep(
        "rail_1dof",
        {"controller.K_I": [115.0]},
        overrides=["surface.gap=0.0", "sensor.noise_std=0.5", "simulation.duration=0.4"],
        seeds=2,
        measure=crit.judge,
        workers=0,
    )
    a, b = table_rows(table)
    assert (a["seed"], b["seed"]) == (0, 1)
    assert a["max_error"] != b["max_error"] and a["verdict"] in ("stable", "unstable")


def test_trajectories_are_saved_only_when_asked(tmp_path):
    from defic_arm.trajectory import Trajectory

    table = sweep("rail_1dof", {"controller.K_I": [60.0, 115.0]}, overrides=FAST, workers=0, out=tmp_path / "a")
    assert "trajectory" not in table.column_names and not (tmp_path / "a" / "runs").exists()
    table = sweep(
        "rail_1dof", {"controller.K_I": [60.0, 115.0]}, overrides=FAST, workers=0, out=tmp_path / "b", trajectories=True
    )
    for row in table_rows(table):
        traj = Trajectory.load(tmp_path / "b" / row["trajectory"])
        assert traj.meta["run_id"] == row["run_id"] and traj.t[-1] == pytest.approx(0.4)


# ------------------------------------------------------------------------------------------------ resuming
def test_a_sweep_started_again_runs_only_what_is_missing_and_ends_with_the_same_table(reference, tmp_path):
    log = tmp_path / "ran.txt"
    half = dict(GRID, **{"robot.payload_mass": [0.0]})
    sweep("rail_1dof", half, overrides=FAST, out=tmp_path / "s", measure=Probe(str(log)), workers=0)
    assert len(executions(log)) == 3
    table = sweep("rail_1dof", GRID, overrides=FAST, out=tmp_path / "s", measure=Probe(str(log)), workers=0)
    assert len(executions(log)) == 6  # three more, not six
    assert same_tables(table, reference)
    sweep("rail_1dof", GRID, overrides=FAST, out=tmp_path / "s", measure=Probe(str(log)), workers=0)
    assert len(executions(log)) == 6  # nothing left to run


def test_a_torn_last_line_is_dropped_and_a_repeated_row_counts_once(reference, tmp_path):
    folder = tmp_path / "s"
    sweep("rail_1dof", GRID, overrides=FAST, out=folder, workers=0)
    journal = folder / JOURNAL_FILE
    lines = journal.read_bytes().splitlines(keepends=True)
    journal.write_bytes(b"".join(lines[:4]) + lines[1] + lines[4][: len(lines[4]) // 2])  # row 1 twice, row 4 torn
    table = sweep("rail_1dof", GRID, overrides=FAST, out=folder, workers=0)
    assert same_tables(table, reference)
    ids = [json.loads(line)["run_id"] for line in journal.read_bytes().splitlines()]
    assert len(ids) == len(set(ids)) == 6


def test_a_folder_that_holds_another_sweep_is_refused_naming_what_differs(tmp_path):
    sweep("rail_1dof", {"controller.K_I": [60.0]}, overrides=FAST, out=tmp_path / "s", workers=0)
    with pytest.raises(DeficArmError, match=r"holds another sweep \(it differs in scenario.simulation.duration: 0.4"):
        sweep("rail_1dof", {"controller.K_I": [60.0]}, overrides=[FAST[0]], out=tmp_path / "s", workers=0)


def test_a_full_disk_stops_the_sweep_with_the_rows_before_it_kept_and_a_new_start_completes_it(
    reference, tmp_path, monkeypatch
):
    calls = {"n": 0}
    original = SweepStore._write

    def write(self: SweepStore, data: bytes) -> None:
        calls["n"] += 1
        if calls["n"] == 3:  # half the row reaches the disk, then the disk is full
            original(self, data[: len(data) // 2])
            raise OSError(errno.ENOSPC, "No space left on device")
        original(self, data)

    monkeypatch.setattr(SweepStore, "_write", write)
    with pytest.raises(DeficArmError, match="No space left on device; the 2 rows before it are kept"):
        sweep("rail_1dof", GRID, overrides=FAST, out=tmp_path / "s", workers=0)
    assert load_table(tmp_path / "s").num_rows == 2
    monkeypatch.setattr(SweepStore, "_write", original)
    assert same_tables(sweep("rail_1dof", GRID, overrides=FAST, out=tmp_path / "s", workers=0), reference)


def _cli(out: Path, grid: dict[str, list[float]]) -> list[str]:
    command = [sys.executable, "-m", "defic_arm.cli", "sweep", "rail_1dof", "--out", str(out), "--workers", "2"]
    for key, values in grid.items():
        command += ["--grid", f"{key}={','.join(map(str, values))}"]
    for item in FAST:
        command += ["--set", item]
    return [*command, "--quiet"]


def _stop_midway(command: list[str], folder: Path, sig: int) -> int:
    """Start the command in its own session, wait for a few rows, send ``sig`` to its whole group."""
    proc = subprocess.Popen(command, cwd=ROOT, start_new_session=True, stderr=subprocess.PIPE, text=True)
    journal = folder / JOURNAL_FILE
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        if journal.exists() and journal.read_bytes().count(b"\n") >= 3:
            os.killpg(proc.pid, sig)
            break
        time.sleep(0.02)
    proc.communicate(timeout=60)
    return proc.returncode


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL], ids=["ctrl-c", "kill"])
def test_a_sweep_stopped_by_ctrl_c_or_killed_resumes_to_the_same_table(sig, big_grid, big_reference, tmp_path):
    folder = tmp_path / "s"
    code = _stop_midway(_cli(folder, big_grid), folder, sig)
    assert code == (130 if sig == signal.SIGINT else -signal.SIGKILL)
    kept = [json.loads(line) for line in (folder / JOURNAL_FILE).read_bytes().splitlines() if line.endswith(b"}")]
    assert 3 <= len(kept) < big_reference.num_rows
    if sig == signal.SIGINT:  # Ctrl-C writes the table of what is done
        assert load_table(folder).num_rows == len(kept)
    done = subprocess.run(_cli(folder, big_grid), cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert same_tables(load_table(folder), big_reference)


def test_a_killed_local_worker_loses_no_row_and_only_the_runs_under_way_run_again(
    big_grid, big_reference, tmp_path, monkeypatch
):
    """A worker's death breaks a process pool: it is started again, and the runs under way then are given out again."""
    from defic_arm.sweep.local import AHEAD, LocalPool
    from defic_arm.sweep.store import MemoryStore

    log = tmp_path / "ran.txt"
    original = MemoryStore.append
    with LocalPool(2) as pool:
        pool.warm_up()

        def append(self: MemoryStore, row: dict[str, Any]) -> None:
            original(self, row)
            if len(self.rows) == 3:
                os.kill(pool.pids()[0], signal.SIGKILL)

        monkeypatch.setattr(MemoryStore, "append", append)
        table = sweep("rail_1dof", big_grid, overrides=FAST, backend=pool, measure=Probe(str(log)))
        assert pool.breaks == 1
    assert same_tables(table, big_reference)
    ran = executions(log)
    assert {run for _, run in ran} == {
        (k, m) for k in big_grid["controller.K_I"] for m in big_grid["robot.payload_mass"]
    }
    again = repeated(ran)
    assert all(len(pids) == 2 for pids in again.values()) and len(again) <= AHEAD * 2


# ------------------------------------------------------------------------------------------------ Dask
@pytest.fixture(scope="module")
def dask_client():
    """A real distributed.LocalCluster of 2 worker processes (no mock)."""
    pytest.importorskip("distributed")
    from defic_arm.sweep.cluster import local_cluster

    with local_cluster(2, silence_logs=logging.CRITICAL) as client:
        yield client


def test_a_dask_local_cluster_gives_the_local_table_row_for_row(dask_client, reference):
    table = sweep("rail_1dof", GRID, overrides=FAST, scheduler=dask_client)
    assert same_tables(table, reference)


def test_the_command_line_runs_a_sweep_on_a_dask_scheduler_given_by_its_address(dask_client, reference, tmp_path):
    from defic_arm.cli import main

    argv = ["sweep", "rail_1dof", "--out", str(tmp_path / "s"), "--scheduler", dask_client.scheduler.address, "--quiet"]
    argv += [a for key, values in GRID.items() for a in ("--grid", f"{key}={','.join(map(str, values))}")]
    assert main(argv + [a for item in FAST for a in ("--set", item)]) == 0
    assert same_tables(load_table(tmp_path / "s"), reference)


def test_a_killed_dask_worker_loses_no_row_and_runs_nothing_twice_but_what_it_held(
    dask_client, big_grid, big_reference, tmp_path, monkeypatch
):
    from defic_arm.sweep.cluster import DaskBackend
    from defic_arm.sweep.store import MemoryStore

    backend = DaskBackend(dask_client)
    pid = next(iter(backend.pids().values()))
    log = tmp_path / "ran.txt"
    original = MemoryStore.append

    def append(self: MemoryStore, row: dict[str, Any]) -> None:
        original(self, row)
        if len(self.rows) == 3:
            os.kill(pid, signal.SIGKILL)

    monkeypatch.setattr(MemoryStore, "append", append)
    table = sweep("rail_1dof", big_grid, overrides=FAST, backend=backend, measure=Probe(str(log)))
    assert same_tables(table, big_reference)
    assert pid not in backend.pids().values()  # the worker was killed (and its nanny started another)
    ran = executions(log)
    assert {run for _, run in ran} == {
        (k, m) for k in big_grid["controller.K_I"] for m in big_grid["robot.payload_mass"]
    }
    for run, pids in repeated(ran).items():  # computed twice: first by the killed worker, its result lost with it
        assert len(pids) == 2 and pids[0] == pid, (run, pids)
