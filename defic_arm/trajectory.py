"""The log of a run: arrays at the control rate, the run's description, and saving to ``.npz`` and CSV.

Array names, shapes and units (``N`` samples, one per control tick, taken before that tick's torque acts;
``f_des`` and ``ref_pos`` are what the law aimed at in that tick):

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
``f_des``           (N, 6)      the desired wrench of the tick [N, N m]
``ref_pos``         (N, 3)      the tip-centre position the motion task steered to [m] (NaN: none)
``normal``          (N, 3)      the (true) surface's outward normal under the tool (NaN: no surface)
``ee_axis``         (N, 3)      the tool's axis (``meta["tool_axis"]`` in the contact frame) in world axes
``state_<name>``    (N, nv)     the controller's integrator states before the tick (``z_force``, ...)
==================  ==========  =====================================================================

Besides the arrays, ``meta`` (a JSON-able dict: robot, joints, frame, controller and gains, task, surface,
steps, limits, the scenario) travels with it.

Files. :meth:`Trajectory.save` writes atomically (a temporary file in the same folder, then a rename), so a
reader never sees a half-written file and an interrupted save leaves the earlier file whole.
:meth:`Trajectory.load` reads only the arrays it knows, checks each entry's stated size against the shape its
header declares before decompressing it, and turns every kind of damage (not a zip, a bad CRC, a truncated
entry, a malformed header) into :class:`~defic_arm.errors.TrajectoryFormatError`.
"""

from __future__ import annotations

import csv
import json
import math
import os
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from defic_arm.errors import TrajectoryFormatError
from defic_arm.files import atomic_write, strict

#: Version of the ``.npz`` layout; :func:`Trajectory.load` refuses files of another version.
FORMAT_VERSION = 2
FORMAT_TAG = "defic_arm.trajectory"

ARRAY_NAMES = ("t", "q", "v", "tau", "f_ext", "f_meas", "ee_pos", "ee_vel", "f_des", "ref_pos", "normal", "ee_axis")
_WIDTHS = {"f_ext": 6, "f_meas": 6, "ee_pos": 3, "ee_vel": 3, "f_des": 6, "ref_pos": 3, "normal": 3, "ee_axis": 3}
_WRENCH_LABELS = ("fx", "fy", "fz", "tx", "ty", "tz")

#: Largest width (columns) of an array a trajectory may hold: far above any robot's nv.
MAX_WIDTH = 4096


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
    f_des: np.ndarray
    ref_pos: np.ndarray
    normal: np.ndarray
    ee_axis: np.ndarray
    states: dict[str, np.ndarray] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = np.shape(self.t)[0] if np.ndim(self.t) == 1 else -1
        for name in ARRAY_NAMES[1:]:
            arr = getattr(self, name)
            if np.ndim(arr) != 2 or arr.shape[0] != n or (name in _WIDTHS and arr.shape[1] != _WIDTHS[name]):
                raise TrajectoryFormatError(
                    f"trajectory array {name!r} has shape {np.shape(arr)}; expected ({n}, "
                    f"{_WIDTHS.get(name, 'n')}) to match t of shape {np.shape(self.t)}"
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
        """Whether the run had a contact surface."""
        return bool(len(self)) and bool(np.all(np.isfinite(self.normal)))

    @property
    def f_normal(self) -> np.ndarray:
        """Normal contact force ``f_ext . n`` (N,) [N] along the local normal, positive while pressing."""
        if not self.has_surface:
            return np.zeros(len(self))
        return np.einsum("ij,ij->i", self.f_ext[:, :3], self.normal)

    @property
    def f_des_normal(self) -> np.ndarray:
        """Desired normal force ``f_des . n`` (N,) [N] (zeros without a surface)."""
        if not self.has_surface:
            return np.zeros(len(self))
        return np.einsum("ij,ij->i", self.f_des[:, :3], self.normal)

    def slice(self, stop: int) -> Trajectory:
        """The first ``stop`` samples, as a new trajectory."""
        arrays = {name: getattr(self, name)[:stop].copy() for name in ARRAY_NAMES}
        return Trajectory(**arrays, states={k: s[:stop].copy() for k, s in self.states.items()}, meta=dict(self.meta))

    # ------------------------------------------------------------------ files
    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write ``path`` (``.npz``) atomically, with the arrays under their names; return the path written."""
        path = Path(path)
        payload: dict[str, Any] = {name: getattr(self, name) for name in ARRAY_NAMES}
        payload.update({f"state_{k}": s for k, s in self.states.items()})
        header = {"format": FORMAT_TAG, "version": FORMAT_VERSION, "meta": self.meta}
        text = json.dumps(header, default=_json_default)  # numpy values to plain data first, then NaN to null
        payload["header"] = np.array(json.dumps(strict(json.loads(text)), allow_nan=False))
        with atomic_write(path, "wb") as fh:
            np.savez_compressed(fh, **payload)
        return path

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Trajectory:
        """Read a file written by :meth:`save` (module docstring: what is checked).

        Raises:
            TrajectoryFormatError: The file is missing, damaged, not a trajectory, or of another version.
        """
        path = Path(path)
        where = repr(str(path))
        if not path.is_file():
            raise TrajectoryFormatError(f"no such trajectory file: {where}")
        if not zipfile.is_zipfile(path):
            raise TrajectoryFormatError(f"{where} is not a defic_arm trajectory: it is not an .npz archive")
        try:
            with zipfile.ZipFile(path) as archive:
                entries = {info.filename: info for info in archive.infolist()}
                if "header.npy" not in entries:
                    raise TrajectoryFormatError(f"{where} is not a defic_arm trajectory: it has no 'header' entry")
                header = _read_header(archive, entries["header.npy"], where)
                missing = [n for n in ARRAY_NAMES if f"{n}.npy" not in entries]
                if missing:
                    raise TrajectoryFormatError(f"{where} lacks the arrays {', '.join(missing)}")
                t = _read_entry(archive, entries["t.npy"], where, lambda shape: len(shape) == 1)
                n = t.shape[0]

                def fits(shape: tuple[int, ...]) -> bool:
                    return len(shape) == 2 and shape[0] == n and 0 < shape[1] <= MAX_WIDTH

                arrays = {"t": t}
                for name in ARRAY_NAMES[1:]:
                    arrays[name] = _read_entry(archive, entries[f"{name}.npy"], where, fits)
                states = {
                    name[len("state_") : -len(".npy")]: _read_entry(archive, info, where, fits)
                    for name, info in entries.items()
                    if name.startswith("state_") and name.endswith(".npy")
                }
        except (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError) as err:
            raise TrajectoryFormatError(f"{where} is damaged or truncated: {err}") from err
        return cls(**arrays, states=states, meta=header.get("meta", {}))

    def to_csv(self, path: str | os.PathLike[str]) -> Path:
        """Write one row per sample, written atomically, columns named by joint.

        Columns: ``t``, ``q_<joint>`` (an angle [rad] for a continuous joint, whose two coordinates are
        ``cos, sin``), ``v_<joint>``, ``tau_<joint>``, ``f_ext_*``, ``f_meas_*``, ``f_des_*``, ``ee_pos_*``,
        ``ee_vel_*``.
        """
        path = Path(path)
        joints = self.meta.get("joints") or [
            {"name": str(i), "nq": 1, "nv": 1, "idx_q": i, "idx_v": i} for i in range(self.v.shape[1])
        ]
        angles = []
        for j in joints:
            block = self.q[:, j["idx_q"] : j["idx_q"] + j["nq"]]
            angles.append(np.arctan2(block[:, 1], block[:, 0]) if j["nq"] == 2 else block[:, 0])
        names = [j["name"] for j in joints]
        header = (
            ["t"]
            + [f"q_{n}" for n in names]
            + [f"v_{n}" for n in names]
            + [f"tau_{n}" for n in names]
            + [f"f_ext_{c}" for c in _WRENCH_LABELS]
            + [f"f_meas_{c}" for c in _WRENCH_LABELS]
            + [f"f_des_{c}" for c in _WRENCH_LABELS]
            + [f"ee_pos_{c}" for c in "xyz"]
            + [f"ee_vel_{c}" for c in "xyz"]
        )
        columns = [self.t, *angles]
        columns += [self.v[:, j["idx_v"]] for j in joints] + [self.tau[:, j["idx_v"]] for j in joints]
        table = np.column_stack([*columns, self.f_ext, self.f_meas, self.f_des, self.ee_pos, self.ee_vel])
        with atomic_write(path, "w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(header)
            writer.writerows(table.tolist())
        return path


def _read_header(archive: zipfile.ZipFile, info: zipfile.ZipInfo, where: str) -> dict[str, Any]:
    if info.file_size > 64 * 1024 * 1024:
        raise TrajectoryFormatError(f"{where} has a header entry of {info.file_size} bytes: not a trajectory")
    raw = _read_entry(archive, info, where, lambda shape: shape == ())
    try:
        header = json.loads(str(raw))
    except json.JSONDecodeError as err:
        raise TrajectoryFormatError(f"{where} has an unreadable header: {err}") from err
    if not isinstance(header, dict):
        raise TrajectoryFormatError(f"{where} has a header that is a {type(header).__name__}, not a table")
    if header.get("format") != FORMAT_TAG:
        raise TrajectoryFormatError(f"{where} is not a defic_arm trajectory (format {header.get('format')!r})")
    if header.get("version") != FORMAT_VERSION:
        raise TrajectoryFormatError(
            f"{where} was written in trajectory format version {header.get('version')!r}; "
            f"this defic_arm reads version {FORMAT_VERSION}"
        )
    if not isinstance(header.get("meta", {}), dict):
        raise TrajectoryFormatError(f"{where} has a header whose meta is not a table")
    return header


def _read_entry(archive: zipfile.ZipFile, info: zipfile.ZipInfo, where: str, shape_ok: Any) -> np.ndarray:
    """One ``.npy`` entry, its header checked (shape, dtype, stated size) before the data is decompressed."""
    name = info.filename[: -len(".npy")]
    with archive.open(info) as fh:
        version = np.lib.format.read_magic(fh)
        readers = {(1, 0): np.lib.format.read_array_header_1_0, (2, 0): np.lib.format.read_array_header_2_0}
        if version not in readers:
            raise TrajectoryFormatError(f"{where}: entry {name!r} is in .npy format {version}, not one written here")
        shape, fortran, dtype = readers[version](fh)
        if dtype.hasobject:
            raise TrajectoryFormatError(f"{where}: entry {name!r} holds Python objects, which are never loaded")
        if not shape_ok(shape):
            raise TrajectoryFormatError(f"{where}: entry {name!r} has the unexpected shape {shape}")
        expected = math.prod(shape) * dtype.itemsize
        if info.file_size > expected + 4096:
            raise TrajectoryFormatError(
                f"{where}: entry {name!r} holds {info.file_size} bytes, more than its header's {shape} {dtype} "
                f"({expected} bytes)"
            )
        data = fh.read(expected)
        if len(data) != expected:
            raise TrajectoryFormatError(f"{where}: entry {name!r} is truncated ({len(data)} of {expected} bytes)")
        if dtype.kind == "U" and shape == ():
            return np.array(np.frombuffer(data, dtype=dtype)[0])
        arr = np.frombuffer(data, dtype=dtype).reshape(shape, order="F" if fortran else "C")
        return np.array(arr, dtype=float) if dtype.kind in "fiub" else arr.copy()


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"cannot store {type(obj).__name__} in a trajectory's meta")


__all__ = ["ARRAY_NAMES", "FORMAT_VERSION", "Trajectory"]
