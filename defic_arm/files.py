"""Writing files safely: atomic replacement, and strict JSON; reading a CSV of numbers.

:func:`atomic_write` writes into a temporary file in the target's own folder and renames it over the
target only once the content is complete and flushed to disk: a reader sees the old file or the new one,
never a torn one, and a run interrupted while saving (Ctrl-C, a full disk, even SIGKILL) leaves the earlier
file as it was (at worst a stray ``.tmp`` file, which the next write of the same folder cleans up).
"""

from __future__ import annotations

import contextlib
import csv
import json
import math
import os
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import IO, Any

import numpy as np

from defic_arm.errors import ConfigError, DeficArmError

#: Suffix of the temporary files that :func:`atomic_write` renames into place.
TEMP_SUFFIX = ".tmp"


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike[str], mode: str = "w", **kwargs: Any) -> Iterator[IO[Any]]:
    """Open a temporary file beside ``path`` for writing; on success rename it to ``path``.

    ``mode`` is ``"w"`` (text, UTF-8 unless ``encoding`` is given) or ``"wb"``. On any error the temporary
    file is removed and ``path`` is left untouched.

    Raises:
        DeficArmError: The folder cannot be created or written (the OS error is named).
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=TEMP_SUFFIX, dir=path.parent)
    except OSError as err:
        raise DeficArmError(f"cannot write {str(path)!r}: {err.strerror or err}") from err
    if "b" not in mode:
        kwargs.setdefault("encoding", "utf-8")
    try:
        with os.fdopen(fd, mode, **kwargs) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes it private; a saved file has the usual permissions
        os.replace(tmp, path)
    except BaseException as err:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(err, OSError):
            raise DeficArmError(f"cannot write {str(path)!r}: {err.strerror or err}") from err
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def strict(obj: Any) -> Any:
    """``obj`` with every non-finite float (NaN, inf) replaced by ``None``: data that strict JSON can hold."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: strict(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [strict(v) for v in obj]
    return obj


def write_json(path: str | os.PathLike[str], data: Any) -> Path:
    """Write ``data`` as strict JSON (NaN and inf as ``null``), atomically; return the path."""
    path = Path(path)
    with atomic_write(path) as fh:
        fh.write(json.dumps(strict(data), indent=2, allow_nan=False) + "\n")
    return path


def check_output_folder(path: str | os.PathLike[str]) -> Path:
    """Make sure ``path`` is a folder this process can write into, before any work is done; return it.

    Raises:
        DeficArmError: ``path`` is a file, cannot be created, or is not writable (the OS error is named).
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise DeficArmError(f"--out {str(path)!r} is a file, not a folder: give a folder to write the run into")
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".write-check.", suffix=TEMP_SUFFIX, dir=path)
        os.close(fd)
        os.unlink(probe)
    except OSError as err:
        raise DeficArmError(f"cannot write into --out {str(path)!r}: {err.strerror or err}") from err
    return path


class FolderLock:
    """An exclusive lock on a run folder (``flock`` on ``.defic-arm.lock``), so that two runs never write one folder.

    Used as a context manager; a second process asking for the same folder is refused at once with a clear
    message. The lock is released when the process ends, however it ends.
    """

    NAME = ".defic-arm.lock"

    def __init__(self, folder: str | os.PathLike[str]) -> None:
        self.folder = Path(folder)
        self._fd: int | None = None

    def __enter__(self) -> FolderLock:
        import fcntl

        path = self.folder / self.NAME
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as err:
            raise DeficArmError(f"cannot lock {str(self.folder)!r}: {err.strerror or err}") from err
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as err:
            os.close(fd)
            raise DeficArmError(
                f"another defic-arm run is writing into {str(self.folder)!r} right now: wait for it, or give "
                "another --out"
            ) from err
        self._fd = fd
        return self

    def __exit__(self, *exc: object) -> None:
        if self._fd is not None:
            os.close(self._fd)  # closing releases the flock
            self._fd = None


def remove_stale(folder: str | os.PathLike[str], names: list[str], keep: set[str]) -> list[Path]:
    """Delete the files ``names`` of an earlier run in ``folder`` that this run will not write again; return them."""
    removed = []
    for name in names:
        path = Path(folder) / name
        if name not in keep and path.is_file():
            with contextlib.suppress(OSError):
                path.unlink()
                removed.append(path)
    for stray in Path(folder).glob(f".*{TEMP_SUFFIX}"):  # temporary files of a save that was killed
        with contextlib.suppress(OSError):
            stray.unlink()
    return removed


def read_number_rows(
    path: str | os.PathLike[str], widths: Sequence[int], *, what: str, expected: str, empty: str
) -> np.ndarray:
    """The rows of numbers of a CSV file (a header line of words and ``#`` lines skipped), as an array.

    Every row has one of ``widths`` numbers, all rows the same. ``what`` names the file in the errors (``"the
    waypoint file"``), ``expected`` says what a row holds, ``empty`` what the file lacks when it holds no row.

    Raises:
        ConfigError: The file is missing, unreadable, holds no row, or a row does not parse (its line is named).
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{what.removeprefix('the ')} not found: {str(path)!r}")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise ConfigError(f"cannot read {what} {str(path)!r}: {err}") from err
    rows: list[list[float]] = []
    for number, row in enumerate(csv.reader(text.splitlines()), start=1):
        if not row or row[0].strip().startswith("#"):
            continue
        values: list[float] | None = None
        try:
            values = [float(c) for c in row]
            if len(values) not in widths or (rows and len(values) != len(rows[0])):
                raise ValueError(f"{len(values)} columns")
            rows.append(values)
        except ValueError as err:
            if number == 1 and values is None:
                continue  # a header line: words, not numbers
            raise ConfigError(f"{str(path)!r} line {number}: expected {expected}, got {row!r} ({err})") from err
    if not rows:
        raise ConfigError(f"{str(path)!r} holds no {empty}")
    return np.array(rows)


__all__ = [
    "TEMP_SUFFIX",
    "FolderLock",
    "atomic_write",
    "check_output_folder",
    "read_number_rows",
    "remove_stale",
    "strict",
    "write_json",
]
