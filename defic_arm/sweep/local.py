"""A pool of worker processes on this machine: the sweep's default backend, one process a core.

The workers are forked from a fork server that has imported the simulation stack once (Pinocchio, defic_arm),
so a pool starts in a fraction of a second after the first, and no worker inherits the threads of the
process that started it (a notebook's, a Dask client's). They ignore Ctrl-C: the sweep's own process takes
it, stops them, and keeps what has come back.

A worker that dies (killed, out of memory) breaks the pool: the pool is started again and the runs that were
under way are given out again. A run that was under way at :data:`MAX_BREAKS` breaks is given up (it is
likely what kills its worker): :class:`LostRunError` stands for its result, and the sweep reports it missing.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import signal
from collections import Counter, deque
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from defic_arm.errors import DeficArmError

#: A run under way when the pool broke this many times is given up.
MAX_BREAKS = 3

#: Runs handed to the pool ahead of those running, per worker (keeps every worker busy, and little in flight).
AHEAD = 2

#: What the fork server imports once, for every worker it forks.
PRELOAD = ["defic_arm.sweep.runner", "defic_arm.experiment", "defic_arm.run"]


class LostRunError(DeficArmError):
    """A run whose worker died :data:`MAX_BREAKS` times while it was under way.

    Attributes:
        position: The run's position in what was mapped.
    """

    def __init__(self, message: str, position: int) -> None:
        super().__init__(message)
        self.position = position


def _init_worker() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the sweep's process's to handle


def _context() -> Any:
    try:
        ctx = multiprocessing.get_context("forkserver")
    except ValueError:  # no fork server on this platform
        return multiprocessing.get_context("spawn")
    with contextlib.suppress(Exception):
        ctx.set_forkserver_preload(PRELOAD)
    return ctx


class LocalPool:
    """Worker processes on this machine (module docstring); a context manager, or :meth:`close` it.

    Args:
        workers: Number of processes (default: one a core).
    """

    def __init__(self, workers: int | None = None) -> None:
        from defic_arm.sweep.backend import available_cores

        self._workers = available_cores() if workers is None else int(workers)
        if self._workers < 1:
            raise DeficArmError(f"a local pool needs at least one worker, got {workers!r}")
        self._executor: ProcessPoolExecutor | None = None
        self.breaks = 0

    @property
    def workers(self) -> int:
        """Number of worker processes."""
        return self._workers

    def __enter__(self) -> LocalPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _pool(self) -> ProcessPoolExecutor:
        if self._executor is None:
            self._executor = ProcessPoolExecutor(self._workers, mp_context=_context(), initializer=_init_worker)
        return self._executor

    def warm_up(self) -> None:
        """Start every worker now (and wait until each has imported the stack), not at the first run."""
        pool = self._pool()
        for f in [pool.submit(_ready) for _ in range(self._workers)]:
            f.result()

    def map_unordered(
        self, fn: Callable[[Any, Any], Any], context: Any, items: Sequence[Any], keys: Sequence[str] | None = None
    ) -> Iterator[tuple[int, Any]]:
        """Yield ``(position, result)`` as each item comes back (module docstring: a worker that dies)."""
        pending = deque(range(len(items)))
        inflight: dict[Future[Any], int] = {}
        breaks: Counter[int] = Counter()
        window = AHEAD * self._workers
        while pending or inflight:
            pool = self._pool()
            broken = False
            try:
                while pending and len(inflight) < window:
                    i = pending[0]
                    inflight[pool.submit(fn, context, items[i])] = i
                    pending.popleft()
            except BrokenProcessPool:
                broken = True
            if not broken:
                done, _ = wait(inflight, return_when=FIRST_COMPLETED)
                for future in done:
                    try:
                        result = future.result()
                    except BrokenProcessPool:
                        broken = True
                        continue
                    except Exception as err:
                        result = err
                    yield inflight.pop(future), result
            if broken:  # every run under way is lost with the pool: give them out again, or give up on them
                self.breaks += 1
                self._terminate()
                lost = sorted(inflight.values())
                inflight.clear()
                for i in reversed(lost):
                    breaks[i] += 1
                    if breaks[i] >= MAX_BREAKS:
                        yield (
                            i,
                            LostRunError(
                                f"its worker process died {breaks[i]} times while it ran (killed, out of memory, or an "
                                'unguarded script: guard its code with if __name__ == "__main__":)',
                                i,
                            ),
                        )
                    else:
                        pending.appendleft(i)

    def _terminate(self) -> None:
        """Stop every worker now (what runs is lost)."""
        pool, self._executor = self._executor, None
        if pool is None:
            return
        processes = list(getattr(pool, "_processes", {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            with contextlib.suppress(Exception):
                process.kill()
        for process in processes:
            with contextlib.suppress(Exception):
                process.join(timeout=5)

    def close(self) -> None:
        """Stop the workers (what still runs is lost: a sweep closes its pool once every run is back or given up)."""
        self._terminate()

    def pids(self) -> list[int]:
        """The worker processes' ids (started ones)."""
        if self._executor is None:
            return []
        return [p.pid for p in getattr(self._executor, "_processes", {}).values() if p.pid is not None]


def _ready() -> bool:
    return True


__all__ = ["AHEAD", "MAX_BREAKS", "LocalPool", "LostRunError"]
