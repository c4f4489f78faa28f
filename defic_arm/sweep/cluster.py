"""A Dask distributed cluster as a sweep's backend: ``--scheduler ADDRESS`` (or a ``distributed.Client``).

Start the cluster the way Dask documents it, on machines that have defic_arm installed and the scenario's files
at the same paths (a URDF, a mesh; and a shared folder for ``--trajectories``)::

    dask scheduler                       # prints its address, tcp://HOST:8786
    dask worker tcp://HOST:8786 --nworkers 8 --nthreads 1   # on each machine: one single-threaded worker a core

then ``defic-arm sweep ... --scheduler tcp://HOST:8786``. Only the sweep's own process writes the table: the
workers compute rows and send them back.

Each run is one task, its key ``defic-run-FINGERPRINT-RUN_ID``: the same key is the same run, so a task
given twice is computed once. The base scenario is scattered to every worker once. At most
:data:`AHEAD` tasks a worker thread are submitted ahead of those that have come back, so that a sweep of a
million runs does not sit in the scheduler's memory, and each result is released as soon as its row is kept.
A worker that dies is Dask's to handle: its tasks go to the other workers (a nanny starts it again); a task
whose workers died ``distributed.scheduler.allowed-failures`` times (3 by default) comes back as
``KilledWorker`` and the sweep reports it missing. Ctrl-C cancels every task still under way.

A worker runs its tasks in a thread beside its event loop, which by default profiles the task every 10 ms and
checks itself every 20 to 500 ms: on the simulator's Python loop, which holds the GIL, that costs a run 10 to
20 % of its time. :data:`QUIET_WORKERS` turns the profiler off and spaces the checks out; give it to the
workers' environment (``DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False`` and the others of
:func:`quiet_environment`), or start a cluster on this machine with :func:`local_cluster`.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from defic_arm.errors import DeficArmError

#: Dask settings of workers that leave their task thread alone (module docstring).
QUIET_WORKERS: dict[str, Any] = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "1s",
}

#: Tasks submitted ahead, per worker thread.
AHEAD = 2

#: How often the number of workers is asked of the scheduler, at most [s].
WORKERS_REFRESH = 5.0

#: Seconds to wait for the scheduler, and for its first worker.
CONNECT_TIMEOUT = 30.0


class DaskBackend:
    """A Dask cluster (module docstring).

    Args:
        scheduler: The scheduler's address (``tcp://host:8786``), or a ``distributed.Client`` (left open).
        timeout: Seconds to wait for the scheduler and a first worker.

    Raises:
        DeficArmError: distributed is not installed, the scheduler does not answer, or no worker joins.
    """

    def __init__(self, scheduler: Any, *, timeout: float = CONNECT_TIMEOUT) -> None:
        try:
            from distributed import Client
        except ModuleNotFoundError as err:  # pragma: no cover - an install without the sweep extra
            raise DeficArmError("--scheduler needs Dask's distributed: pip install 'defic_arm[sweep]'") from err
        self._own = isinstance(scheduler, str)
        if self._own:
            try:
                self.client = Client(scheduler, timeout=timeout)
            except (OSError, TimeoutError) as err:
                raise DeficArmError(f"no Dask scheduler answers at {scheduler!r}: {err}") from err
        else:
            self.client = scheduler
        try:
            self.client.wait_for_workers(1, timeout=timeout)
        except (OSError, TimeoutError) as err:
            self.close()
            raise DeficArmError(f"the Dask scheduler at {self.client.scheduler.address} has no worker: {err}") from err

    @property
    def workers(self) -> int:
        """Worker threads in the cluster now."""
        return max(1, sum(self.client.nthreads().values()))

    def __enter__(self) -> DaskBackend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def map_unordered(
        self, fn: Callable[[Any, Any], Any], context: Any, items: Sequence[Any], keys: Sequence[str] | None = None
    ) -> Iterator[tuple[int, Any]]:
        """Yield ``(position, result)`` as each task comes back; a lost task's exception stands for its result."""
        import time

        from distributed import as_completed

        client = self.client
        shared = client.scatter(context, broadcast=True, hash=False)
        position: dict[Any, int] = {}
        queue = iter(range(len(items)))
        done = as_completed(with_results=True, raise_errors=False)
        ahead = [AHEAD * self.workers, time.monotonic()]  # how many tasks to keep submitted, and when it was asked

        def target() -> int:
            if time.monotonic() - ahead[1] > WORKERS_REFRESH:  # workers come and go: ask the scheduler now and then
                ahead[:] = [AHEAD * self.workers, time.monotonic()]
            return int(ahead[0])

        def submit(n: int) -> None:
            for _ in range(n):
                i = next(queue, None)
                if i is None:
                    return
                key = None if keys is None else keys[i]
                future = client.submit(fn, shared, items[i], key=key, pure=False)
                position[future] = i
                done.add(future)

        try:
            submit(target())
            for future, result in done:
                i = position.pop(future)
                if future.status == "error":
                    result = result[1]  # (type, exception, traceback)
                elif future.status == "cancelled" and not isinstance(result, BaseException):
                    result = DeficArmError("the task was cancelled")
                future.release()
                yield i, result
                submit(max(1, target() - len(position)))
        finally:
            if position:
                with contextlib.suppress(Exception):
                    client.cancel(list(position))
            with contextlib.suppress(Exception):
                shared.release()

    def pids(self) -> dict[str, int]:
        """Each worker's address and process id."""
        import os

        return dict(self.client.run(os.getpid))

    def close(self) -> None:
        """Close the client if this backend opened it."""
        if self._own:
            with contextlib.suppress(Exception):
                self.client.close()


def quiet_environment() -> dict[str, str]:
    """:data:`QUIET_WORKERS` as the environment variables that ``dask worker`` reads."""
    return {
        "DASK_" + key.replace("-", "_").replace(".", "__").upper(): str(value) for key, value in QUIET_WORKERS.items()
    }


@contextlib.contextmanager
def local_cluster(workers: int = 2, **kwargs: Any) -> Iterator[Any]:
    """A ``distributed.Client`` of a cluster on this machine, closed on exit.

    The cluster has ``workers`` single-threaded worker processes started with :data:`QUIET_WORKERS`, and no
    dashboard; ``kwargs`` go to ``distributed.LocalCluster``.
    """
    import logging

    import dask
    from distributed import Client, LocalCluster

    options: dict[str, Any] = {
        "n_workers": workers,
        "threads_per_worker": 1,
        "processes": True,
        "dashboard_address": None,
        "silence_logs": logging.ERROR,
    }
    with dask.config.set(QUIET_WORKERS), LocalCluster(**(options | kwargs)) as cluster, Client(cluster) as client:
        yield client


__all__ = ["AHEAD", "QUIET_WORKERS", "DaskBackend", "local_cluster", "quiet_environment"]
