"""Writing files safely: atomic replacement, and strict JSON.

:func:`atomic_write` writes into a temporary file in the target's own folder and renames it over the
target only once the content is complete and flushed to disk: a reader sees the old file or the new one,
never a torn one, and a run interrupted while saving (Ctrl-C, a full disk, even SIGKILL) leaves the earlier
file as it was (at worst a stray ``.tmp`` file, which the next write of the same folder cleans up).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from defic_arm.errors import DeficArmError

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


__all__ = ["TEMP_SUFFIX", "FolderLock", "atomic_write", "check_output_folder", "remove_stale", "strict", "write_json"]
