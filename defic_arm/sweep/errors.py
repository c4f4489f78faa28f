"""The errors a sweep raises beyond the package's own (:mod:`defic_arm.errors`)."""

from __future__ import annotations

from typing import Any

from defic_arm.errors import DeficArmError


class SweepIncompleteError(DeficArmError):
    """Some runs did not come back (workers lost); the others' rows are kept and the table written.

    Attributes:
        table: The table of the runs that came back (a ``pyarrow.Table``).
        missing: The runs that did not (:class:`~defic_arm.sweep.spec.RunSpec`).
        reasons: Why, one text a missing run.
    """

    def __init__(self, message: str, table: Any, missing: list[Any], reasons: list[str]) -> None:
        super().__init__(message)
        self.table = table
        self.missing = missing
        self.reasons = reasons


__all__ = ["SweepIncompleteError"]
