"""The log of a run: arrays at the control rate, the run's description, and saving to ``.npz`` and CSV.

Array names, shapes and units (``N`` samples, one per control tick, taken before that tick's torque acts):

==================  ==========  =====================================================================
``t``               (N,)        time [s]
``q``               (N, nq)     configuration
``v``               (N, nv)     joint velocity
``tau``             (N, nv)     commanded joint torque (after saturation, if any) [N m]
``f_ext``           (N, 6)      contact wrench on the robot, world-aligned, about the contact frame
                                (:mod:`defic_arm.conventions`) [N, N m]
``f_meas``          (N, 6)      the sensor's reading of ``f_ext``, which the controller used
``ee_pos``          (N, 3)      contact frame position in the world [m]
``ee_vel``          (N, 3)      its linear velocity [m/s]
``state_<name>``    (N, nv)     the controller's integrator states before the tick (``z_force``, ...)
==================  ==========  =====================================================================

Besides the arrays, ``f_des`` (6,), the surface (``surface_point``, ``surface_normal``, NaN without contact)
and ``meta`` (a JSON-able dict: robot, frame, controller and gains, steps, the scenario) travel with it.
"""

from __future__ import annotations

import csv
import json
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from defic_arm.errors import TrajectoryFormatError

#: Version of the ``.npz`` layout; :func:`Trajectory.load` refuses files of another major version.
FORMAT_VERSION = 1
FORMAT_TAG = "defic_arm.trajectory"

ARRAY_NAMES = ("t", "q", "v", "tau", "f_ext", "f_meas", "ee_pos", "ee_vel")
_WRENCH_LABELS = ("fx", "fy", "fz", "tx", "ty", "tz")


@dataclass(frozen=True)
class Trajectory:
    """A run's log (see the module docstring for names, shapes and units)."""

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    f_ext: np.ndarray
    f_meas: np.ndarray
    ee_pos: np.ndarray
    ee_vel: np.ndarray
    states: dict[str, np.ndarray] = field(default_factory=dict)
    f_des: np.ndarray = field(default_factory=lambda: np.zeros(6))
    surface_point: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))
    surface_normal: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = np.shape(self.t)[0] if np.ndim(self.t) == 1 else -1
        widths = {"f_ext": 6, "f_meas": 6, "ee_pos": 3, "ee_vel": 3}
        for name in ARRAY_NAMES[1:]:
            arr = getattr(self, name)
            if np.ndim(arr) != 2 or arr.shape[0] != n or (name in widths and arr.shape[1] != widths[name]):
                raise TrajectoryFormatError(
                    f"trajectory array {name!r} has shape {np.shape(arr)}; expected ({n}, "
                    f"{widths.get(name, 'n')}) to match t of shape {np.shape(self.t)}"
                )
        if self.v.shape[1] != self.tau.shape[1]:
            raise TrajectoryFormatError(f"v has {self.v.shape[1]} columns but tau has {self.tau.shape[1]}")
        for name, state in self.states.items():
            if np.shape(state) != self.v.shape:
                raise TrajectoryFormatError(f"state {name!r} has shape {np.shape(state)}, expected {self.v.shape}")

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def dt(self) -> float:
        """Control period [s]."""
        return float(self.meta.get("control_dt", self.t[1] - self.t[0] if len(self) > 1 else np.nan))

    @property
    def has_surface(self) -> bool:
        """Whether the run had a contact surface (a finite point and normal)."""
        return bool(np.all(np.isfinite(self.surface_normal)) and np.all(np.isfinite(self.surface_point)))

    @property
    def f_normal(self) -> np.ndarray:
        """Normal contact force ``f_ext . n`` (N,) [N], positive while pressing (zeros without a surface)."""
        if not self.has_surface:
            return np.zeros(len(self))
        return self.f_ext[:, :3] @ self.surface_normal

    @property
    def f_des_normal(self) -> float:
        """Desired normal force ``f_des . n`` [N]."""
        return float(self.f_des[:3] @ self.surface_normal) if self.has_surface else 0.0

    def slice(self, stop: int) -> Trajectory:
        """The first ``stop`` samples, as a new trajectory."""
        arrays = {name: getattr(self, name)[:stop].copy() for name in ARRAY_NAMES}
        states = {k: s[:stop].copy() for k, s in self.states.items()}
        return Trajectory(
            **arrays,
            states=states,
            f_des=self.f_des,
            surface_point=self.surface_point,
            surface_normal=self.surface_normal,
            meta=dict(self.meta),
        )

    # ------------------------------------------------------------------ files
    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write ``path`` (``.npz``) with the arrays under their names; return the path written."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        payload: dict[str, Any] = {name: getattr(self, name) for name in ARRAY_NAMES}
        payload.update({f"state_{k}": s for k, s in self.states.items()})
        payload.update(f_des=self.f_des, surface_point=self.surface_point, surface_normal=self.surface_normal)
        header = {"format": FORMAT_TAG, "version": FORMAT_VERSION, "meta": self.meta}
        payload["header"] = np.array(json.dumps(header, default=_json_default))
        np.savez_compressed(path, **payload)
        return path

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Trajectory:
        """Read a file written by :meth:`save`.

        Raises:
            TrajectoryFormatError: The file is missing, not an ``.npz``, not a trajectory, or of another version.
        """
        path = Path(path)
        if not path.is_file():
            raise TrajectoryFormatError(f"no such trajectory file: {str(path)!r}")
        if not zipfile.is_zipfile(path):
            raise TrajectoryFormatError(f"{str(path)!r} is not a defic_arm trajectory: it is not an .npz archive")
        try:
            with np.load(path, allow_pickle=False) as npz:
                data = {k: npz[k] for k in npz.files}
        except (OSError, ValueError) as err:
            raise TrajectoryFormatError(f"{str(path)!r} is not a defic_arm trajectory (.npz): {err}") from err
        if "header" not in data:
            raise TrajectoryFormatError(f"{str(path)!r} is not a defic_arm trajectory: it has no 'header' entry")
        try:
            header = json.loads(str(data.pop("header")))
        except json.JSONDecodeError as err:
            raise TrajectoryFormatError(f"{str(path)!r} has an unreadable header: {err}") from err
        if header.get("format") != FORMAT_TAG:
            raise TrajectoryFormatError(
                f"{str(path)!r} is not a defic_arm trajectory (format {header.get('format')!r})"
            )
        if header.get("version") != FORMAT_VERSION:
            raise TrajectoryFormatError(
                f"{str(path)!r} was written in trajectory format version {header.get('version')!r}; "
                f"this defic_arm reads version {FORMAT_VERSION}"
            )
        missing = [n for n in (*ARRAY_NAMES, "f_des", "surface_point", "surface_normal") if n not in data]
        if missing:
            raise TrajectoryFormatError(f"{str(path)!r} lacks the arrays {', '.join(missing)}")
        states = {k[len("state_") :]: data[k] for k in data if k.startswith("state_")}
        return cls(
            **{n: data[n] for n in ARRAY_NAMES},
            states=states,
            f_des=data["f_des"],
            surface_point=data["surface_point"],
            surface_normal=data["surface_normal"],
            meta=header.get("meta", {}),
        )

    def to_csv(self, path: str | os.PathLike[str]) -> Path:
        """Write one row per sample: ``t``, ``q_i``, ``v_i``, ``tau_i``, ``f_ext_*``, ``f_meas_*``, ``ee_*``."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        nq, nv = self.q.shape[1], self.v.shape[1]
        header = (
            ["t"]
            + [f"q_{i}" for i in range(nq)]
            + [f"v_{i}" for i in range(nv)]
            + [f"tau_{i}" for i in range(nv)]
            + [f"f_ext_{c}" for c in _WRENCH_LABELS]
            + [f"f_meas_{c}" for c in _WRENCH_LABELS]
            + [f"ee_pos_{c}" for c in "xyz"]
            + [f"ee_vel_{c}" for c in "xyz"]
        )
        table = np.column_stack([self.t, self.q, self.v, self.tau, self.f_ext, self.f_meas, self.ee_pos, self.ee_vel])
        with path.open("w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(header)
            writer.writerows(table.tolist())
        return path


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"cannot store {type(obj).__name__} in a trajectory's meta")
