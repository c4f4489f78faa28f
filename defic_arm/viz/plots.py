"""matplotlib figures of runs: one run's overview, and the paper's four-panel figures. Saved as PNG."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from defic_arm.trajectory import Trajectory

_LABELS = {
    "fic": "FIC (2)",
    "fic_ad": "FIC + active damping (11)",
    "defic": "DEFIC (4)/(16)",
    "defic_aux": "DEFIC + auxiliary input (7)",
    "defic_ad": "DEFIC + active damping (12)",
    "none": "no control",
}


def _pyplot():
    # no matplotlib.use(): a notebook keeps its inline backend; without a display matplotlib picks Agg itself
    import matplotlib.pyplot as plt

    return plt


def label(traj: Trajectory) -> str:
    """A legend label for a run: the law and, for DEFIC, the momentum form."""
    name = str(traj.meta.get("controller", "?"))
    text = _LABELS.get(name, name)
    momentum = traj.meta.get("gains", {}).get("momentum")
    if momentum == "exact":
        text += ", exact momentum"
    return text


def plot_paper_figure(curves: dict[str, Trajectory], path: str | os.PathLike[str], *, title: str = "") -> Path:
    """The paper's layout: position, velocity, contact force and actuator force of the rail against time.

    Signs are the paper's: +x toward the wall, contact force ``f_ext`` (negative while pressing),
    actuator force ``f = tau``. A run that diverged is drawn up to where it stopped, and marked.
    """
    plt = _pyplot()
    fig, axes = plt.subplots(4, 1, figsize=(8, 10), sharex=True)
    for traj in curves.values():
        x = traj.ee_pos[:, 0] - traj.surface_point[0]
        lab = label(traj)
        if "diverged_at" in traj.meta:
            lab += f" (thrown off the wall, stopped at {traj.meta['diverged_at']:.3f} s)"
        axes[0].plot(traj.t, x, label=lab)
        axes[1].plot(traj.t, traj.v[:, 0])
        axes[2].plot(traj.t, traj.f_ext[:, 0])
        axes[3].plot(traj.t, traj.tau[:, 0])
    first = next(iter(curves.values()))
    axes[2].axhline(first.f_des[0], color="k", ls=":", lw=1, label=f"f_des = {first.f_des[0]:g} N")
    axes[0].axhline(0.0, color="k", lw=0.8)
    axes[0].set_ylabel("tip x - wall x [m]")
    axes[1].set_ylabel("velocity [m/s]")
    axes[2].set_ylabel("contact force f_ext [N]")
    axes[3].set_ylabel("actuator force f [N]")
    axes[3].set_xlabel("time [s]")
    # keep the axes on what the bounded runs do: a runaway curve leaves the frame instead of flattening the rest
    bounded = [c for c in curves.values() if "diverged_at" not in c.meta] or list(curves.values())
    _limit(axes[2], [c.f_ext[:, 0] for c in bounded])
    _limit(axes[3], [c.tau[:, 0] for c in bounded])
    _limit(axes[1], [c.v[:, 0] for c in bounded])
    _limit(axes[0], [c.ee_pos[:, 0] - c.surface_point[0] for c in bounded])
    axes[0].legend(loc="best", fontsize=8)
    axes[2].legend(loc="lower right", fontsize=8)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return _save(fig, path)


def plot_run(traj: Trajectory, path: str | os.PathLike[str]) -> Path:
    """One run: normal force against desired, tool position and speed, joint torques against limits, integrators."""
    plt = _pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(12, 8), sharex=True)
    ax = axes[0, 0]
    if traj.has_surface:
        ax.plot(traj.t, traj.f_normal, label="f_ext . n (measured by the plant)")
        if not np.array_equal(traj.f_meas, traj.f_ext):
            ax.plot(traj.t, traj.f_meas[:, :3] @ traj.surface_normal, lw=0.8, alpha=0.7, label="sensor reading")
        ax.axhline(traj.f_des_normal, color="k", ls=":", label=f"desired {traj.f_des_normal:g} N")
        _limit(ax, [traj.f_normal], floor=2.5 * traj.f_des_normal, robust=True)
    ax.set_ylabel("normal contact force [N]")
    ax.legend(fontsize=8)
    ax.set_title(f"{traj.meta.get('robot', '')}: {label(traj)}")

    ax = axes[0, 1]
    for i, c in enumerate("xyz"):
        ax.plot(traj.t, traj.ee_pos[:, i] - traj.ee_pos[0, i], label=f"{c} - {c}0")
    ax2 = ax.twinx()
    ax2.plot(traj.t, np.linalg.norm(traj.ee_vel, axis=1), "k", lw=0.8, alpha=0.6, label="speed")
    ax2.set_ylabel("tool speed [m/s]")
    ax.set_ylabel("tool displacement [m]")
    ax.legend(fontsize=8, loc="upper left")
    ax2.legend(fontsize=8, loc="upper right")

    ax = axes[1, 0]
    limits = np.asarray(traj.meta.get("effort_limit", []), dtype=float)
    for j in range(traj.tau.shape[1]):
        (line,) = ax.plot(traj.t, traj.tau[:, j], lw=1, label=f"joint {j}")
        if limits.size == traj.tau.shape[1] and np.isfinite(limits[j]):
            ax.axhline(limits[j], color=line.get_color(), ls="--", lw=0.6)
            ax.axhline(-limits[j], color=line.get_color(), ls="--", lw=0.6)
    _limit(ax, [traj.tau], floor=1.0, robust=True)
    ax.set_ylabel("joint torque [N m] (dashed: limits)")
    ax.set_xlabel("time [s]")
    ax.legend(fontsize=7, ncol=2)

    ax = axes[1, 1]
    for name, s in traj.states.items():
        ax.plot(traj.t, np.linalg.norm(s, axis=1), label=f"|{name}|")
    ax.set_ylabel("integrator states (norm) [N m s]")
    ax.set_xlabel("time [s]")
    ax.legend(fontsize=8)
    for a in axes.flat:
        a.grid(True, alpha=0.3)
    fig.tight_layout()
    return _save(fig, path)


def _limit(ax, series: list[np.ndarray], floor: float = 0.0, *, robust: bool = False) -> None:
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


def _save(fig, path: str | os.PathLike[str]) -> Path:
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
