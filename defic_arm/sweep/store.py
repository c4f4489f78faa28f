"""A sweep's folder: its definition, a journal of finished rows, and the table; resumable, never torn.

The folder holds:

====================  =====================================================================================
``sweep.json``        the sweep (scenario, law, parameters, values, seeds) and its fingerprint
``rows.jsonl``        the journal: one finished run a line, appended as each run comes back
``results.parquet``   the table, one row per run in the order of the run list (:mod:`~defic_arm.sweep.table`)
``results.csv``       the same table as CSV
``runs/``             the runs' trajectories, ``RUN_ID.npz``, when asked
====================  =====================================================================================

Only the process that runs the sweep writes into the folder (one at a time: :class:`~defic_arm.files.FolderLock`);
workers only compute rows and, when asked, save trajectories (atomically, before their row is sent). A row is
appended to the journal in one write, after its run is complete; the journal is read back on a new start:
a last line cut short (the process killed, or the disk full, while writing it) is dropped, and a run found
twice counts once. So a sweep stopped in any way and started again with the same command runs exactly the
runs whose rows are missing (and those whose row is an ``error``), and ends with the same table as an
uninterrupted one. The table files are rewritten, atomically, whenever the sweep ends (done, Ctrl-C, an
error): a reader never sees a torn table.

The fingerprint (:meth:`~defic_arm.sweep.spec.SweepSpec.fingerprint`) guards the folder: a sweep of another
base scenario, law, parameter set or measure is refused there. Values and seeds are not in it: a sweep
extended with more values, started on the same folder, runs only the new runs.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import threading
import time
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from defic_arm.errors import DeficArmError
from defic_arm.files import FolderLock, check_output_folder, write_json
from defic_arm.sweep.runner import TRAJECTORY_DIR, cell
from defic_arm.sweep.spec import RunSpec
from defic_arm.sweep.table import CSV_FILE, PARQUET_FILE, rows_to_table, table_rows, write_csv, write_parquet

SPEC_FILE = "sweep.json"
JOURNAL_FILE = "rows.jsonl"

#: The journal is flushed to the disk (fsync) at most this often [s], and when the sweep ends.
SYNC_INTERVAL = 2.0


class MemoryStore:
    """The rows of a sweep with no folder: nothing is written, nothing resumes."""

    folder: Path | None = None
    trajectory_dir: Path | None = None

    def __init__(self) -> None:
        self.rows: dict[str, dict[str, Any]] = {}

    def __enter__(self) -> MemoryStore:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def open(self, fingerprint: str, identity: Mapping[str, Any]) -> None:
        """Nothing to check."""

    def commit(self, record: Mapping[str, Any]) -> None:
        """Nothing to write."""

    def append(self, row: dict[str, Any]) -> None:
        """Keep a row."""
        self.rows[row["run_id"]] = row

    def ordered(self, runs: Sequence[RunSpec]) -> list[dict[str, Any]]:
        """The rows of ``runs`` there are, in their order, with their index and values as this run list has them."""
        out = []
        for run in runs:
            row = self.rows.get(run.run_id)
            if row is not None:
                out.append(row | {"run": run.index} | {k: cell(v) for k, v in run.params})
        return out

    def finish(self, runs: Sequence[RunSpec]) -> Any:
        """The table of ``runs``."""
        return rows_to_table(self.ordered(runs))


class SweepStore(MemoryStore):
    """A sweep's folder (module docstring). Use as a context manager around :meth:`open`."""

    def __init__(self, folder: str | os.PathLike[str]) -> None:
        super().__init__()
        self.folder = Path(folder)
        self.trajectory_dir = self.folder / TRAJECTORY_DIR
        self._lock: FolderLock | None = None
        self._fd: int | None = None
        self._synced = 0.0
        self._fingerprint = ""

    @property
    def journal(self) -> Path:
        """The journal's path."""
        assert self.folder is not None
        return self.folder / JOURNAL_FILE

    def __enter__(self) -> SweepStore:
        assert self.folder is not None
        check_output_folder(self.folder)
        lock = FolderLock(self.folder)
        lock.__enter__()
        self._lock = lock
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Flush the journal and release the folder."""
        if self._fd is not None:
            try:
                os.fsync(self._fd)
            except OSError:
                pass
            os.close(self._fd)
            self._fd = None
        if self._lock is not None:
            self._lock.__exit__()
            self._lock = None

    def open(self, fingerprint: str, identity: Mapping[str, Any]) -> None:
        """Check that the folder holds no other sweep, and read the rows it has.

        Raises:
            DeficArmError: The folder holds another sweep (what differs is named), or a journal without its
                ``sweep.json``, or cannot be read.
        """
        assert self.folder is not None
        spec_path = self.folder / SPEC_FILE
        self._fingerprint = fingerprint
        if spec_path.is_file():
            try:
                old = json.loads(spec_path.read_text(encoding="utf-8"))
            except (OSError, ValueError) as err:
                raise DeficArmError(
                    f"cannot read {str(spec_path)!r}: {err}; remove the folder or give another --out"
                ) from err
            if old.get("fingerprint") != fingerprint:
                what = _differences(old.get("identity", {}), identity)
                raise DeficArmError(
                    f"{str(self.folder)!r} holds another sweep (it differs in {what}): give another --out, or remove "
                    "the folder to start it again"
                )
        elif self.journal.exists():
            raise DeficArmError(
                f"{str(self.folder)!r} holds a journal of rows but no {SPEC_FILE}: not a sweep this command can "
                "resume; give another --out"
            )
        self.rows = self._read_journal()

    def _read_journal(self) -> dict[str, dict[str, Any]]:
        """The journal's rows by run id; a torn last line is cut off, a damaged or repeated line dropped."""
        path = self.journal
        if not path.exists():
            return {}
        try:
            data = path.read_bytes()
        except OSError as err:
            raise DeficArmError(f"cannot read {str(path)!r}: {err.strerror or err}") from err
        rows: dict[str, dict[str, Any]] = {}
        lines = data.split(b"\n")
        torn = lines.pop()  # b"" when the file ends with a newline
        bad = 0
        count = 0
        for line in lines:
            try:
                row = json.loads(line)
                rows[row["run_id"]] = row
                count += 1
            except (ValueError, KeyError, TypeError):
                bad += 1
        try:
            if bad or count != len(rows):
                from defic_arm.files import atomic_write

                with atomic_write(path, "wb") as fh:
                    fh.write(b"".join(_line(r) for r in rows.values()))
            elif torn:
                os.truncate(path, len(data) - len(torn))
        except OSError as err:
            raise DeficArmError(f"cannot repair {str(path)!r}: {err.strerror or err}") from err
        return rows

    def commit(self, record: Mapping[str, Any]) -> None:
        """Write ``sweep.json`` and open the journal for appending (once every run's check passed)."""
        assert self.folder is not None
        write_json(self.folder / SPEC_FILE, dict(record) | {"fingerprint": self._fingerprint})
        if record.get("trajectories"):
            assert self.trajectory_dir is not None
            self.trajectory_dir.mkdir(exist_ok=True)
        try:
            self._fd = os.open(self.journal, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        except OSError as err:
            raise DeficArmError(f"cannot write {str(self.journal)!r}: {err.strerror or err}") from err
        self._synced = time.monotonic()

    def append(self, row: dict[str, Any]) -> None:
        """Append a row to the journal in one write (flushed to the disk every :data:`SYNC_INTERVAL`).

        Raises:
            DeficArmError: The write failed (a full disk): the rows before it are kept, and the run again.
        """
        assert self._fd is not None, "commit() opens the journal"
        data = _line(row)
        with _uninterrupted():  # Ctrl-C waits until the row is both on disk and in the table
            try:
                self._write(data)
                now = time.monotonic()
                if now - self._synced >= SYNC_INTERVAL:
                    os.fsync(self._fd)
                    self._synced = now
            except OSError as err:
                raise DeficArmError(
                    f"cannot write the row of run {row.get('run')} into {str(self.journal)!r}: {err.strerror or err}; "
                    f"the {len(self.rows)} rows before it are kept: make room and run the same command again to resume"
                ) from err
            self.rows[row["run_id"]] = row

    def _write(self, data: bytes) -> None:
        assert self._fd is not None
        view = memoryview(data)
        while view:
            n = os.write(self._fd, view)
            view = view[n:]

    def finish(self, runs: Sequence[RunSpec]) -> Any:
        """Write the table of ``runs`` (Parquet and CSV, atomically) and return it."""
        assert self.folder is not None
        table = rows_to_table(self.ordered(runs))
        write_parquet(table, self.folder / PARQUET_FILE)
        write_csv(table_rows(table), self.folder / CSV_FILE)
        return table


@contextlib.contextmanager
def _uninterrupted() -> Iterator[None]:
    """Hold Ctrl-C (SIGINT) back while the block runs, in the main thread on POSIX; deliver it after."""
    if not hasattr(signal, "pthread_sigmask") or threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _line(row: Mapping[str, Any]) -> bytes:
    return (json.dumps(row, allow_nan=True, separators=(",", ":")) + "\n").encode()


def _differences(old: Mapping[str, Any], new: Mapping[str, Any], prefix: str = "", limit: int = 3) -> str:
    """The first few paths at which two plain-data trees differ, as text."""
    found: list[str] = []

    def walk(a: Any, b: Any, path: str) -> None:
        if len(found) >= limit:
            return
        if isinstance(a, Mapping) and isinstance(b, Mapping):
            for key in list(dict.fromkeys([*a, *b])):
                walk(a.get(key), b.get(key), f"{path}.{key}" if path else str(key))
        elif json.dumps(a, sort_keys=True, default=str) != json.dumps(b, sort_keys=True, default=str):
            found.append(f"{path}: {a!r} there, {b!r} here")

    walk(old, new, prefix)
    return "; ".join(found) or "its fingerprint"


def load_rows(folder: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The rows a sweep folder's journal holds, sorted by run (for a sweep stopped before it wrote its table)."""
    path = Path(folder) / JOURNAL_FILE
    rows: dict[str, dict[str, Any]] = {}
    if path.exists():
        for line in path.read_bytes().split(b"\n"):
            try:
                row = json.loads(line)
                rows[row["run_id"]] = row
            except (ValueError, KeyError, TypeError):
                continue
    return sorted(rows.values(), key=lambda r: r.get("run", 0))


def load_table(folder: str | os.PathLike[str]) -> Any:
    """A sweep folder's table: ``results.parquet``, or the journal's rows if the sweep was killed after it.

    Raises:
        DeficArmError: The folder holds no sweep.
    """
    from defic_arm.sweep.table import read_table

    folder = Path(folder)
    table, journal = folder / PARQUET_FILE, folder / JOURNAL_FILE
    if table.is_file() and not (journal.is_file() and journal.stat().st_mtime_ns > table.stat().st_mtime_ns):
        return read_table(table)
    if journal.is_file():  # a sweep killed before it wrote its table: its rows as they are
        return rows_to_table(load_rows(folder))
    raise DeficArmError(f"{str(folder)!r} holds no sweep table ({PARQUET_FILE} or {JOURNAL_FILE})")


def load_record(folder: str | os.PathLike[str]) -> dict[str, Any]:
    """A sweep folder's ``sweep.json`` (empty if it has none)."""
    path = Path(folder) / SPEC_FILE
    if not path.is_file():
        return {}
    try:
        return dict(json.loads(path.read_text(encoding="utf-8")))
    except (OSError, ValueError) as err:
        raise DeficArmError(f"cannot read {str(path)!r}: {err}") from err


__all__ = [
    "JOURNAL_FILE",
    "SPEC_FILE",
    "MemoryStore",
    "SweepStore",
    "load_record",
    "load_rows",
    "load_table",
]
