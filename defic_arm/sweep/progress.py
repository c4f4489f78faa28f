"""The progress bar of a sweep.

It shows the runs done out of all (those a resumed sweep already had included), the runs failed, the outcome
classes so far, and the estimated time left (tqdm's, from the rate of this session's runs).
"""

from __future__ import annotations

import sys
from collections import Counter
from collections.abc import Mapping
from typing import Any


class SweepProgress:
    """Counts of a sweep's runs, shown as a tqdm bar on stderr when ``enabled``.

    Attributes:
        total: Runs in the sweep.
        done: Runs with a row (those found in the folder included).
        failed: Runs whose row is an ``error``, or that did not come back (a worker lost).
        counts: Rows by outcome class, this session's.
    """

    def __init__(self, total: int, done: int = 0, *, enabled: bool = True, desc: str = "sweep") -> None:
        self.total = total
        self.done = done
        self.failed = 0
        self.counts: Counter[str] = Counter()
        self._bar: Any = None
        if enabled:
            from tqdm import tqdm

            self._bar = tqdm(
                total=total, initial=done, unit="run", desc=desc, file=sys.stderr, dynamic_ncols=True, smoothing=0.1
            )

    def row(self, row: Mapping[str, Any]) -> None:
        """One run came back with its row."""
        kind = str(row.get("outcome_class"))
        self.counts[kind] += 1
        self.done += 1
        if kind == "error":
            self.failed += 1
        self._advance(1)

    def advance(self, n: int = 1) -> None:
        """``n`` more done, with nothing to count (a check)."""
        self.done += n
        if self._bar is not None:
            self._bar.update(n)

    def lost(self) -> None:
        """One run did not come back (it will be run by the next start)."""
        self.failed += 1
        self._advance(0)

    def _advance(self, n: int) -> None:
        if self._bar is None:
            return
        self._bar.set_postfix_str(self.postfix(), refresh=False)
        self._bar.update(n)

    def postfix(self) -> str:
        """``"failed 0 | settled 12, bouncing 3"``: what the bar shows after the counts."""
        top = ", ".join(f"{c} {n}" for c, n in self.counts.most_common(3))
        return f"failed {self.failed}" + (f" | {top}" if top else "")

    def close(self) -> None:
        """Take the bar off the terminal."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None


__all__ = ["SweepProgress"]
