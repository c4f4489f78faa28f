"""The table of a sweep: rows (plain dicts, :mod:`defic_arm.sweep.runner`) as a :class:`pyarrow.Table` and back.

A sweep returns a ``pyarrow.Table`` with one row per run, in the order of the run list (column ``run``). Its
column types follow the values: ``int64``, ``float64`` (NaN and null kept apart: null is "no value", e.g.
the settling time of a run that never settled), ``bool`` or ``string``; a column whose every value is null is
``float64``, or ``string`` for the text columns (``message``, ``outcome`` ...). Read it with pandas
(``table.to_pandas()``), polars, DuckDB, or without any of them: :func:`table_rows` gives the rows as dicts
and :func:`column` one column as a numpy array (null as NaN in a numeric column).
"""

from __future__ import annotations

import csv
import io
import json
import os
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from defic_arm.errors import ConfigError, DeficArmError
from defic_arm.sweep.runner import CLASS_ORDER, TRAILING_COLUMNS

#: Columns that hold text even when every value is null.
TEXT_COLUMNS = ("run_id", "outcome_class", "outcome", "controller", "robot", "message", "joints_at_limit", "trajectory")

#: The table's files in a sweep folder.
PARQUET_FILE = "results.parquet"
CSV_FILE = "results.csv"


def _pa() -> Any:
    try:
        import pyarrow as pa
    except ModuleNotFoundError as err:  # pragma: no cover - an install without the sweep extra
        raise DeficArmError("sweeps write Parquet with pyarrow: pip install 'defic_arm[sweep]'") from err
    return pa


def columns_of(rows: Iterable[Mapping[str, Any]]) -> list[str]:
    """The columns of some rows: in the order first seen, :data:`TRAILING_COLUMNS` last."""
    seen: dict[str, None] = {}
    for row in rows:
        for key in row:
            seen.setdefault(key, None)
    head = [c for c in seen if c not in TRAILING_COLUMNS]
    return head + [c for c in TRAILING_COLUMNS if c in seen]


def _type_and_values(name: str, values: list[Any]) -> tuple[Any, list[Any]]:
    pa = _pa()
    present = [v for v in values if v is not None]
    if not present:
        return (pa.string() if name in TEXT_COLUMNS else pa.float64()), values
    if all(isinstance(v, bool) for v in present):
        return pa.bool_(), values
    if all(isinstance(v, int) and not isinstance(v, bool) for v in present):
        return pa.int64(), values
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in present):
        return pa.float64(), [None if v is None else float(v) for v in values]
    return pa.string(), [None if v is None else v if isinstance(v, str) else json.dumps(v) for v in values]


def rows_to_table(rows: Sequence[Mapping[str, Any]]) -> Any:
    """Rows as a ``pyarrow.Table`` (module docstring), in the order given."""
    pa = _pa()
    names = columns_of(rows)
    arrays, fields = [], []
    for name in names:
        kind, values = _type_and_values(name, [row.get(name) for row in rows])
        arrays.append(pa.array(values, type=kind, from_pandas=False))
        fields.append(pa.field(name, kind))
    return pa.Table.from_arrays(arrays, schema=pa.schema(fields))


def table_rows(table: Any) -> list[dict[str, Any]]:
    """The rows of a table as dicts (null as ``None``)."""
    return list(table.to_pylist())


def column(table: Any, name: str) -> np.ndarray:
    """One column as a numpy array: floats (null as NaN) for a numeric column, objects for text.

    Raises:
        ConfigError: No such column (the close ones named).
    """
    if name not in table.column_names:
        from defic_arm.errors import suggest

        raise ConfigError(f"the sweep's table has no column {name!r}{suggest(name, table.column_names)}")
    col = table.column(name)
    pa = _pa()
    if pa.types.is_integer(col.type) or pa.types.is_floating(col.type):
        return np.array([np.nan if v is None else float(v) for v in col.to_pylist()], dtype=float)
    return np.array(col.to_pylist(), dtype=object)


def write_parquet(table: Any, path: str | os.PathLike[str]) -> Path:
    """Write ``table`` as Parquet, atomically."""
    import pyarrow.parquet as pq

    from defic_arm.files import atomic_write

    with atomic_write(path, "wb") as fh:
        pq.write_table(table, fh)
    return Path(path)


def _csv_cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def write_csv(rows: Sequence[Mapping[str, Any]], path: str | os.PathLike[str]) -> Path:
    """Write rows as CSV (a header; empty for null; floats exactly, ``nan`` and ``inf`` as such), atomically."""
    from defic_arm.files import atomic_write

    names = columns_of(rows)
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(names)
    for row in rows:
        writer.writerow([_csv_cell(row.get(name)) for name in names])
    with atomic_write(path, newline="") as fh:
        fh.write(buffer.getvalue())
    return Path(path)


def read_table(path: str | os.PathLike[str]) -> Any:
    """A sweep's table from its Parquet file.

    Raises:
        DeficArmError: Missing or not Parquet.
    """
    import pyarrow.parquet as pq

    path = Path(path)
    if not path.is_file():
        raise DeficArmError(f"no sweep table {str(path)!r}")
    try:
        return pq.read_table(path)
    except Exception as err:
        raise DeficArmError(f"{str(path)!r} is not a readable Parquet table: {err}") from err


def outcome_counts(table: Any) -> dict[str, int]:
    """How many runs of each outcome class, in :data:`~defic_arm.sweep.runner.CLASS_ORDER`."""
    counts = Counter(table.column("outcome_class").to_pylist()) if table.num_rows else Counter()
    ordered = {c: counts[c] for c in CLASS_ORDER if counts.get(c)}
    ordered |= {str(c): n for c, n in counts.items() if c not in ordered}
    return ordered


def highest_settled(table: Any, by: str, at: Sequence[float], gain: str = "controller.K_I") -> tuple[float | None, ...]:
    """The edge of a map's settled region: for each value of ``at`` in the column ``by``, the highest ``gain``.

    That gain's run settled, as did every run of a lower gain there (``None``: the lowest gain did not settle).
    """
    where, gains, outcome = column(table, by), column(table, gain), column(table, "outcome_class")
    out: list[float | None] = []
    for value in at:
        rows = np.nonzero(np.isclose(where, value))[0]
        rows = rows[np.argsort(gains[rows])]
        settled = [outcome[i] == "settled" for i in rows]
        n = settled.index(False) if False in settled else len(settled)
        out.append(float(gains[rows[n - 1]]) if n else None)
    return tuple(out)


def describe(table: Any) -> str:
    """``"120 runs: settled 80, bouncing 30, diverged 10"``."""
    counts = outcome_counts(table)
    parts = ", ".join(f"{c} {n}" for c, n in counts.items())
    return f"{table.num_rows} runs" + (f": {parts}" if parts else "")


__all__ = [
    "CSV_FILE",
    "PARQUET_FILE",
    "TEXT_COLUMNS",
    "column",
    "columns_of",
    "describe",
    "highest_settled",
    "outcome_counts",
    "read_table",
    "rows_to_table",
    "table_rows",
    "write_csv",
    "write_parquet",
]
