"""The desired force: a world-aligned force (3,) or wrench (6,) at the contact frame, or joint torques (nv,).

The value is what ``f_ext`` should reach (:mod:`defic_arm.conventions`); its joint-space image,
``tau_des = J(q)^T f_des``, is computed by the laws (:class:`~defic_arm.controllers.base.Controller`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from defic_arm.errors import ConfigError
from defic_arm.validation import choice, finite_vector

TargetKind = Literal["force", "wrench", "torque"]
TARGET_KINDS: tuple[str, ...] = ("force", "wrench", "torque")


@dataclass(frozen=True)
class ForceTarget:
    """What the controller regulates ``f_ext`` to.

    Attributes:
        kind: ``"force"`` (3,) [N], ``"wrench"`` (6,) [N, N m], both world-aligned at the contact frame, or
            ``"torque"`` (nv,) [N m] in joint space.
        value: The desired value, of the size that ``kind`` implies.
    """

    kind: TargetKind
    value: np.ndarray

    def __post_init__(self) -> None:
        choice("target kind", self.kind, TARGET_KINDS)
        sizes = {"force": 3, "wrench": 6}
        if self.kind in sizes:
            object.__setattr__(self, "value", finite_vector(f"desired {self.kind}", self.value, sizes[self.kind]))
        else:
            object.__setattr__(self, "value", finite_vector("desired torque", self.value, np.size(self.value)))

    @classmethod
    def from_value(cls, value: np.ndarray | list[float], nv: int) -> ForceTarget:
        """Infer the kind from the size: 3 is a force, 6 a wrench, ``nv`` joint torques (6 = nv is a wrench)."""
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError) as err:
            raise ConfigError(f"desired force must be numbers, got {value!r}") from err
        if arr.ndim != 1:
            raise ConfigError(
                f"desired force must have 3 (force), 6 (wrench) or nv={nv} (joint torques) entries in a flat "
                f"vector, got shape {arr.shape}: {arr.tolist()!r}"
            )
        if arr.size == 3:
            return cls("force", arr)
        if arr.size == 6:
            return cls("wrench", arr)
        if arr.size == nv:
            return cls("torque", arr)
        raise ConfigError(
            f"desired force must have 3 (force), 6 (wrench) or nv={nv} (joint torques) entries, got {arr.size}: "
            f"{arr.tolist()!r}"
        )

    def check(self, nv: int) -> None:
        """Raise :class:`ConfigError` if a joint-torque target does not have ``nv`` entries."""
        if self.kind == "torque" and self.value.size != nv:
            raise ConfigError(f"desired torque must have nv={nv} entries, got {self.value.size}")

    @property
    def wrench(self) -> np.ndarray:
        """The target as a wrench (6,); zeros for a joint-torque target (it has no Cartesian image)."""
        out = np.zeros(6)
        if self.kind == "force":
            out[:3] = self.value
        elif self.kind == "wrench":
            out[:] = self.value
        return out
