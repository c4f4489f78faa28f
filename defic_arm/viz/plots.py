"""matplotlib figures of runs: one run's overview, and the paper's four-panel figures.

Every function returns a :class:`matplotlib.figure.Figure` (made without pyplot: no global state, any
backend), to restyle, compose or save with :func:`save_figure` (atomic, 300 dpi for raster formats).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from defic_arm.files import atomic_write
from defic_arm.trajectory import Trajectory

_LABELS = {
    "fic": "FIC (2)",
    "fic_ad": "FIC + active damping (11)",
    "defic": "DEFIC (4)/(16)",
    "defic_aux": "DEFIC + auxiliary input (7)",
    "defic_ad": "DEFIC + active damping (12)",
    "none": "no control",
}

#: Resolution [dpi] of raster figures.
RASTER_DPI = 300


def label(traj: Trajectory) -> str:
    """A legend label for a run: the law and, for DEFIC, the momentum form."""
    name = str(traj.meta.get("controller", "?"))
    text = _LABELS.get(name, name)
    if traj.meta.get("gains", {}).get("momentum") == "exact":
        text += ", exact momentum"
    return text


def save_figure(figure: Figure, path: str | os.PathLike[str], *, dpi: int = RASTER_DPI) -> Path:
    """Save ``figure`` to ``path`` (format from the suffix: png, pdf, svg), atomically; return the path."""
    path = Path(path)
    fmt = path.suffix.lstrip(".").lower() or "png"
    with atomic_write(path, "wb") as fh:
        figure.savefig(fh, format=fmt, dpi=dpi)
    return path


def plot_paper_figure(curves: dict[str, Trajectory], *, title: str = "", figure: Figure | None = None) -> Figure:
    """The paper's layout: position, velocity, contact force and actuator force of the rail against time.

    Signs are the paper's: +x toward the wall, contact force ``f_ext`` (negative while pressing),
    actuator force ``f = tau``. A run that diverged is drawn up to where it stopped, and marked.
    """
    fig = figure or Figure(figsize=(8, 10), layout="constrained")
    axes = fig.subplots(4, 1, sharex=True)
    wall = None
    for traj in curves.values():
        wall = np.array(traj.meta.get("surface", {}).get("point", [np.nan] * 3))[0]
        x = traj.ee_pos[:, 0] - wall
        lab = label(traj)
        if "diverged_at" in traj.meta:
            lab += f" (thrown off the wall, stopped at {traj.meta['diverged_at']:.3f} s)"
        axes[0].plot(traj.t, x, label=lab)
        axes[1].plot(traj.t, traj.v[:, 0])
        axes[2].plot(traj.t, traj.f_ext[:, 0])
        axes[3].plot(traj.t, traj.tau[:, 0])
    first = next(iter(curves.values()))
    axes[2].axhline(first.f_des[0, 0], color="k", ls=":", lw=1, label=f"f_des = {first.f_des[0, 0]:g} N")
    axes[0].axhline(0.0, color="k", lw=0.8)
    axes[0].set_ylabel("tip x - wall x [m]")
    axes[1].set_ylabel("velocity [m/s]")
    axes[2].set_ylabel("contact force f_ext [N]")
    axes[3].set_ylabel("actuator force f [N]")
    axes[3].set_xlabel("time [s]")
    bounded = [c for c in curves.values() if "diverged_at" not in c.meta] or list(curves.values())
    _limit(axes[2], [c.f_ext[:, 0] for c in bounded])
    _limit(axes[3], [c.tau[:, 0] for c in bounded])
    _limit(axes[1], [c.v[:, 0] for c in bounded])
    _limit(axes[0], [c.ee_pos[:, 0] - wall for c in bounded])
    axes[0].legend(loc="best", fontsize=8)
    axes[2].legend(loc="lower right", fontsize=8)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    if title:
        fig.suptitle(title)
    return fig


def _joint_names(traj: Trajectory) -> list[str]:
    names = traj.meta.get("joint_names") or []
    return list(names) if len(names) == traj.v.shape[1] else [f"joint {j}" for j in range(traj.v.shape[1])]


def plot_run(traj: Trajectory, *, figure: Figure | None = None) -> Figure:
    """One run: normal force against desired, the tool's motion or path error, joint torques, joint speeds."""
    fig = figure or Figure(figsize=(12, 8), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True)
    title = f"{traj.meta.get('robot', '')}: {label(traj)}"
    ax = axes[0, 0]
    if traj.has_surface:
        ax.plot(traj.t, traj.f_normal, label="contact force along the normal")
        if not np.array_equal(traj.f_meas, traj.f_ext):
            f_meas = np.einsum("ij,ij->i", traj.f_meas[:, :3], traj.normal)
            ax.plot(traj.t, f_meas, lw=0.8, alpha=0.7, label="sensor reading")
        ax.plot(traj.t, traj.f_des_normal, color="k", ls=":", label="desired")
        _limit(ax, [traj.f_normal, traj.f_des_normal], floor=1.5 * float(traj.f_des_normal.max()), robust=True)
    ax.set_ylabel("normal contact force [N]")
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title(title)

    ax = axes[0, 1]
    if np.all(np.isfinite(traj.ref_pos)) and traj.has_surface:
        gap = traj.ee_pos - traj.ref_pos
        tangential = gap - np.einsum("ij,ij->i", gap, traj.normal)[:, None] * traj.normal
        moving = np.ptp(traj.ref_pos, axis=0).max() > 1e-6
        what = "path error" if moving else "distance to the touch point"
        ax.plot(traj.t, 1e3 * np.linalg.norm(tangential, axis=1), label=f"{what} (tangential)")
        ax.set_ylabel(f"{what} [mm]")
        _limit(ax, [1e3 * np.linalg.norm(tangential, axis=1)], robust=True)
    else:
        for i, c in enumerate("xyz"):
            ax.plot(traj.t, 1e3 * (traj.ee_pos[:, i] - traj.ee_pos[0, i]), label=f"{c} - {c}(0)")
        ax.set_ylabel("tool displacement [mm]")
    ax2 = ax.twinx()
    ax2.plot(traj.t, np.linalg.norm(traj.ee_vel, axis=1), "k", lw=0.8, alpha=0.6, label="tool speed")
    ax2.set_ylabel("tool speed [m/s]")
    ax.legend(fontsize=8, loc="upper left")
    ax2.legend(fontsize=8, loc="upper right")

    names = _joint_names(traj)
    many = len(names) > 8
    ax = axes[1, 0]
    for j, name in enumerate(names):
        ax.plot(traj.t, traj.tau[:, j], lw=1, label=None if many else name)
    _limit(ax, [traj.tau], floor=1.0, robust=True)
    ax.set_ylabel("joint torque [N m or N]")
    ax.set_xlabel("time [s]")
    if not many:
        ax.legend(fontsize=7, ncol=2, loc="upper right")

    ax = axes[1, 1]
    vmax = np.asarray(traj.meta.get("velocity_limit", []), dtype=float)
    if vmax.size == traj.v.shape[1] and np.isfinite(vmax).any():
        ratio = np.abs(traj.v) / np.where(np.isfinite(vmax) & (vmax > 0), vmax, np.inf)
        for j, name in enumerate(names):
            ax.plot(traj.t, ratio[:, j], lw=1, label=None if many else name)
        ax.axhline(1.0, color="k", ls="--", lw=0.8, label="URDF velocity limit")
        ax.set_ylabel("|joint speed| / its URDF limit")
    else:
        for j, name in enumerate(names):
            ax.plot(traj.t, np.abs(traj.v[:, j]), lw=1, label=None if many else name)
        ax.set_ylabel("|joint speed| [rad/s or m/s]")
    ax.set_yscale("symlog", linthresh=1e-3)
    ax.set_xlabel("time [s]")
    ax.legend(fontsize=7, ncol=2, loc="upper right")
    for a in axes.flat:
        a.grid(True, alpha=0.3)
    return fig


def _limit(ax: Any, series: list[np.ndarray], floor: float = 0.0, *, robust: bool = False) -> None:
    """Set y-limits to the range of the series, zero and ``floor`` included.

    ``robust`` takes the 0.5 .. 99.5 percentile band instead, so that an impact spike does not hide the rest.
    """
    data = np.concatenate([np.ravel(s) for s in series])
    data = data[np.isfinite(data)]
    if data.size == 0:
        return
    lo, hi = np.percentile(data, [0.5, 99.5]) if robust else (data.min(), data.max())
    lo, hi = min(lo, 0.0, floor), max(hi, 0.0, floor)
    pad = 0.08 * (hi - lo) or 1.0
    ax.set_ylim(lo - pad, hi + pad)
