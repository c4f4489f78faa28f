"""Parameter sweeps: grids and samples of scenario values -> runs -> one table, on all cores or a Dask cluster.

=====================================  ==================================================================
:mod:`~defic_arm.sweep.spec`           what varies: grids, random and Latin-hypercube samples, the run list
:mod:`~defic_arm.sweep.runner`         one run -> one row; the outcome classes
:mod:`~defic_arm.sweep.table`          rows <-> a ``pyarrow.Table``, Parquet and CSV
:mod:`~defic_arm.sweep.store`          the sweep's folder: resumable, no torn or repeated row
:mod:`~defic_arm.sweep.backend`        where runs are computed; this process
:mod:`~defic_arm.sweep.local`          a pool of processes on this machine (the default)
:mod:`~defic_arm.sweep.cluster`        a Dask distributed cluster
:mod:`~defic_arm.sweep.progress`       the progress bar
:mod:`~defic_arm.sweep.driver`         :func:`sweep`: check, compute, keep, write
:mod:`~defic_arm.sweep.bench`          throughput and overhead, measured
=====================================  ==================================================================

``sweep(scenario, grid, ...)`` returns a ``pyarrow.Table`` (:mod:`~defic_arm.sweep.table` reads it without
pandas). Importing this package imports neither pyarrow nor distributed.
"""

from defic_arm.sweep.driver import run_sweep, sweep
from defic_arm.sweep.errors import SweepIncompleteError
from defic_arm.sweep.runner import CLASS_ORDER, OUTCOME_CLASSES
from defic_arm.sweep.spec import Axis, Range, RunSpec, Sample, SweepSpec
from defic_arm.sweep.store import load_record, load_table
from defic_arm.sweep.table import column, describe, table_rows

__all__ = [
    "CLASS_ORDER",
    "OUTCOME_CLASSES",
    "Axis",
    "Range",
    "RunSpec",
    "Sample",
    "SweepIncompleteError",
    "SweepSpec",
    "column",
    "describe",
    "load_record",
    "load_table",
    "run_sweep",
    "sweep",
    "table_rows",
]
