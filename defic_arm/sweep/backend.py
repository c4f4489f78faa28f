"""Where a sweep's runs are computed: the contract every backend meets, this process, and the choice of one.

A backend maps a function over items, in any order, and yields each item's result as it comes back:
``map_unordered(fn, context, items, keys)`` yields ``(position, result)`` pairs, ``result`` being what
``fn(context, items[position])`` returned, or the exception that stands for an item that could not be
computed (a worker lost more often than the backend tolerates). ``context`` is what every call shares, sent
once per worker where the backend can. ``keys`` name the items (a Dask backend uses them as task keys).

Three backends:

- :class:`SerialBackend`: this process, one item after the other (``workers=0``): small sweeps, debugging;
- :class:`~defic_arm.sweep.local.LocalPool`: a pool of worker processes on this machine (the default, one a core);
- :class:`~defic_arm.sweep.cluster.DaskBackend`: a Dask distributed cluster (``scheduler=ADDRESS``).
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator, Sequence
from typing import Any, Protocol

from defic_arm.errors import ConfigError


class Backend(Protocol):
    """What a sweep needs of a place to compute (module docstring)."""

    @property
    def workers(self) -> int:
        """How many items it computes at once."""
        ...

    def map_unordered(
        self, fn: Callable[[Any, Any], Any], context: Any, items: Sequence[Any], keys: Sequence[str] | None = None
    ) -> Iterator[tuple[int, Any]]:
        """Yield ``(position, fn(context, items[position]) or an exception)`` as each comes back."""
        ...

    def close(self) -> None:
        """Release the workers (stop what still runs)."""
        ...


class SerialBackend:
    """This process: each item in turn, in order. Ctrl-C goes straight through."""

    workers = 1

    def map_unordered(
        self, fn: Callable[[Any, Any], Any], context: Any, items: Sequence[Any], keys: Sequence[str] | None = None
    ) -> Iterator[tuple[int, Any]]:
        """Yield each result in order."""
        for i, item in enumerate(items):
            try:
                yield i, fn(context, item)
            except (KeyboardInterrupt, MemoryError):
                raise
            except Exception as err:
                yield i, err

    def close(self) -> None:
        """Nothing to release."""

    def __enter__(self) -> SerialBackend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def available_cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # not Linux
        return os.cpu_count() or 1


@contextlib.contextmanager
def open_backend(
    workers: int | None = None, scheduler: Any = None, backend: Any = None, *, runs: int | None = None
) -> Iterator[Any]:
    """The backend a sweep asked for, closed on exit unless it was given open (``backend``).

    ``workers``: ``None`` for one process a core, ``0`` for this process, ``N`` for ``N`` processes (never more
    than ``runs``, the runs to compute). ``scheduler``: a Dask scheduler's address, or a ``distributed.Client``.

    Raises:
        ConfigError: ``workers`` with ``scheduler``, or a bad ``workers``.
    """
    if backend is not None:
        if workers is not None or scheduler is not None:
            raise ConfigError("give a backend, or workers / scheduler to make one, not both")
        yield backend
        return
    if scheduler is not None:
        if workers is not None:
            raise ConfigError("--workers and --scheduler exclude each other: the cluster has its own workers")
        from defic_arm.sweep.cluster import DaskBackend

        made: Any = DaskBackend(scheduler)
    else:
        if workers is not None and (not isinstance(workers, int) or isinstance(workers, bool) or workers < 0):
            raise ConfigError(f"workers must be a whole number >= 0 (0: in this process), got {workers!r}")
        n = available_cores() if workers is None else workers
        if runs is not None:
            n = min(n, max(runs, 1))
        if n == 0 or (workers is None and n == 1 and runs is not None and runs <= 1):
            made = SerialBackend()
        else:
            from defic_arm.sweep.local import LocalPool

            made = LocalPool(n)
    try:
        yield made
    finally:
        made.close()


__all__ = ["Backend", "SerialBackend", "available_cores", "open_backend"]
