"""matplotlib figures of runs: one run's overview, each of its panels on an ``Axes`` of yours, the paper's figures.

Every figure function returns a :class:`matplotlib.figure.Figure` (made without pyplot: no global state, any
backend), to restyle, compose or save with :func:`save_figure` (atomic, 300 dpi for raster formats). Each panel
function draws into the ``ax`` it is given and returns it, so that a panel can sit in a figure of your own:

=============================  ==============================================================================
:func:`plot_run`               one run on four panels (below); the joints' legend under them, by URDF name
:func:`plot_normal_force`      the contact force along the surface's normal against the desired one [N]
:func:`plot_tool`              the tool's path error or displacement [mm] and its speed [m/s]
:func:`plot_joint_efforts`     joint torques [N m] (revolute) or forces [N] (prismatic), limits when on-scale
:func:`plot_joint_speeds`      joint speeds as a share of their URDF limits [%] (or in rad/s, m/s)
:func:`plot_paper_figure`      the paper's Fig. 5 / Fig. 6 layout, with a zoom on the force regulation
=============================  ==============================================================================

Conventions: every axis carries its unit; joints are named by their URDF names (a joint of several velocity
coordinates, such as a free flyer, as ``name[k]``); torques of revolute joints [N m] and forces of prismatic
joints [N] never share an axis. Legends sit outside the plotting area, so they never cover a curve. An arm of
many joints (TIAGo: 48) names the :data:`NAMED_JOINTS` joints that come closest to their limits and draws the
others in grey.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from defic_arm.files import atomic_write
from defic_arm.robot import Robot, is_prismatic
from defic_arm.trajectory import Trajectory
from defic_arm.viz.labels import label

#: Resolution [dpi] of raster figures.
RASTER_DPI = 300

#: Largest number of joints named in a run's legend; the others are drawn in grey.
NAMED_JOINTS = 8

#: Colour of the desired values (force, path) and of the limits.
REFERENCE_COLOR = "k"
OTHER_JOINTS_COLOR = "0.65"
_LEGEND = {"fontsize": 8, "frameon": False}


def save_figure(figure: Figure, path: str | os.PathLike[str], *, dpi: int = RASTER_DPI) -> Path:
    """Save ``figure`` to ``path`` (format from the suffix: png, pdf, svg), atomically; return the path."""
    path = Path(path)
    fmt = path.suffix.lstrip(".").lower() or "png"
    with atomic_write(path, "wb") as fh:
        figure.savefig(fh, format=fmt, dpi=dpi)
    return path


# ---------------------------------------------------------------------------------------------- the joints
@dataclass(frozen=True)
class JointColumn:
    """One velocity coordinate of the robot, as the plots name and scale it.

    Attributes:
        name: The URDF joint's name (``name[k]`` for the k-th coordinate of a joint of several).
        index: Its column in ``v`` and ``tau``.
        prismatic: Whether it slides (its effort is a force [N], its speed in m/s) rather than turns.
    """

    name: str
    index: int
    prismatic: bool

    @property
    def effort_unit(self) -> str:
        """``"N"`` for a prismatic joint, ``"N m"`` otherwise."""
        return "N" if self.prismatic else "N m"

    @property
    def speed_unit(self) -> str:
        """``"m/s"`` for a prismatic joint, ``"rad/s"`` otherwise."""
        return "m/s" if self.prismatic else "rad/s"


def joint_columns(traj: Trajectory, robot: Robot | None = None) -> list[JointColumn]:
    """The velocity coordinates of a run, named by the URDF and typed (revolute or prismatic).

    The names come from ``traj.meta["joints"]``; which joints slide from ``robot`` if given, else from the
    ``kind`` of each joint in the meta if it says so, else from the robot's URDF (``meta["robot_source"]``,
    parsed without its meshes). A joint whose kind cannot be found is taken as revolute.
    """
    nv = traj.v.shape[1]
    joints = [j for j in traj.meta.get("joints") or [] if isinstance(j, dict) and "name" in j]
    prismatic = _prismatic_joint_names(traj, robot)
    columns: list[JointColumn] = []
    for joint in joints:
        n, start = int(joint.get("nv", 1)), int(joint.get("idx_v", len(columns)))
        for k in range(n):
            name = joint["name"] if n == 1 else f"{joint['name']}[{k}]"
            columns.append(JointColumn(name, start + k, joint["name"] in prismatic))
    if sorted(c.index for c in columns) != list(range(nv)):  # an older log: its joint names, or numbers
        names = list(traj.meta.get("joint_names") or [])
        names = names if len(names) == nv else [f"v[{i}]" for i in range(nv)]
        columns = [JointColumn(name, i, name in prismatic) for i, name in enumerate(names)]
    return sorted(columns, key=lambda c: c.index)


def _prismatic_joint_names(traj: Trajectory, robot: Robot | None) -> frozenset[str]:
    if robot is not None:
        model = robot.model
        return frozenset(model.names[j] for j in range(1, model.njoints) if is_prismatic(model.joints[j]))
    joints = [j for j in traj.meta.get("joints") or [] if isinstance(j, dict)]
    if joints and all("kind" in j for j in joints):
        return frozenset(j["name"] for j in joints if j["kind"] == "prismatic")
    return _urdf_prismatic_joints(str(traj.meta.get("robot_source") or ""))


@functools.lru_cache(maxsize=32)
def _urdf_prismatic_joints(source: str) -> frozenset[str]:
    """Names of the prismatic joints of a robot's URDF (an example-robot-data name or a path); empty if unknown."""
    if not source:
        return frozenset()
    import pinocchio as pin

    from defic_arm.robot import resolve_source

    try:
        model = pin.buildModelFromUrdf(resolve_source(source).urdf)
    except Exception:  # a plot must not fail on a robot whose files moved: it takes every joint as revolute
        return frozenset()
    return frozenset(model.names[j] for j in range(1, model.njoints) if is_prismatic(model.joints[j]))


def _limits(traj: Trajectory, key: str, nv: int) -> np.ndarray:
    """A per-joint limit from the meta (nv,), ``inf`` where it is not given or not positive."""
    value = np.asarray(traj.meta.get(key) or [], dtype=float).ravel()
    if value.size != nv:
        return np.full(nv, np.inf)
    return np.where(np.isfinite(value) & (value > 0), value, np.inf)


def _torque_limits(traj: Trajectory, nv: int) -> np.ndarray:
    limits = _limits(traj, "torque_limit", nv)
    return limits if np.isfinite(limits).any() else _limits(traj, "effort_limit", nv)


@dataclass(frozen=True)
class _JointStyle:
    """How each joint is drawn: its colour, and its legend label (``None`` for the joints drawn in grey)."""

    colors: dict[int, Any]
    labels: dict[int, str | None]
    others: int  # how many joints are drawn in grey


def _joint_style(traj: Trajectory, columns: Sequence[JointColumn]) -> _JointStyle:
    """Colours and labels: every joint named when there are few, else the :data:`NAMED_JOINTS` nearest a limit."""
    from matplotlib import colormaps

    nv = len(columns)
    if nv <= NAMED_JOINTS:
        named = [c.index for c in columns]
    else:
        tau, v = np.abs(traj.tau), np.abs(traj.v)
        closeness = np.maximum(
            np.nan_to_num(tau / _torque_limits(traj, nv)).max(axis=0),
            np.nan_to_num(v / _limits(traj, "velocity_limit", nv)).max(axis=0),
        )
        if not closeness.any():
            closeness = tau.max(axis=0)
        named = sorted(int(i) for i in np.argsort(-closeness, kind="stable")[:NAMED_JOINTS])
    cmap = colormaps["tab10"] if len(named) <= 10 else colormaps["tab20"]
    palette = [cmap(k) for k in range(cmap.N)]
    colors: dict[int, Any] = {c.index: OTHER_JOINTS_COLOR for c in columns}
    labels: dict[int, str | None] = {c.index: None for c in columns}
    for k, index in enumerate(named):
        colors[index] = palette[k % len(palette)]
        labels[index] = columns[index].name
    return _JointStyle(colors, labels, nv - len(named))


# ---------------------------------------------------------------------------------------------- the panels
def _mark_phases(ax: Axes, traj: Trajectory) -> list[Any]:
    """Mark the first contact (a grey dashed line) and shade the path phase; return their legend handles."""
    meta, handles = traj.meta, cast("list[Any]", [])
    touch = meta.get("touch_time")
    if isinstance(touch, int | float) and np.isfinite(touch):
        handles.append(ax.axvline(touch, color="0.5", ls="--", lw=0.7, label="first contact"))
    start, end = meta.get("path_start_time"), meta.get("path_end_time")
    reference = traj.ref_pos[np.all(np.isfinite(traj.ref_pos), axis=1)]
    moving = len(reference) > 1 and np.ptp(reference, axis=0).max() > 1e-6
    if moving and isinstance(start, int | float) and np.isfinite(start):
        end = end if isinstance(end, int | float) and np.isfinite(end) else float(traj.t[-1])
        handles.append(ax.axvspan(start, end, color="C0", alpha=0.06, lw=0, label="path phase"))
    return handles


def _legend_above(ax: Axes, handles: Sequence[Any] | None = None, ncol: int = 3) -> None:
    """A legend in a row above the axes, outside the plotting area."""
    handles = list(handles) if handles is not None else ax.get_legend_handles_labels()[0]
    if handles:
        ax.legend(handles=handles, loc="lower left", bbox_to_anchor=(0.0, 1.01), ncol=ncol, borderaxespad=0, **_LEGEND)


def plot_normal_force(ax: Axes, traj: Trajectory) -> Axes:
    """The contact force along the surface's outward normal, ``f_ext . n`` [N], against the desired one.

    Also the sensor's reading when it differs from the true force. The scale follows the 0.5 to 99.5
    percentiles, so that an impact does not flatten the regulation; the peak is then named in the legend.
    """
    ax.set_ylabel("normal contact force [N]")
    if not traj.has_surface:
        ax.text(0.5, 0.5, "no surface: free motion", transform=ax.transAxes, ha="center", va="center")
        return ax
    handles = []
    f_normal, f_des = traj.f_normal, traj.f_des_normal
    (line,) = ax.plot(traj.t, f_normal, color="C0", lw=1.2, label="contact force")
    handles.append(line)
    if not np.array_equal(traj.f_meas, traj.f_ext):
        f_meas = np.einsum("ij,ij->i", traj.f_meas[:, :3], np.nan_to_num(traj.normal))
        handles += ax.plot(traj.t, f_meas, color="C1", lw=0.8, alpha=0.8, label="sensor reading")
    handles += ax.plot(traj.t, f_des, color=REFERENCE_COLOR, ls=":", lw=1.2, label="desired")
    handles += _mark_phases(ax, traj)
    _limit(ax, [f_normal, f_des], floor=1.5 * float(np.nanmax(f_des)), robust=True)
    peak = int(np.nanargmax(f_normal))
    if f_normal[peak] > ax.get_ylim()[1]:
        line.set_label(f"contact force (peak {f_normal[peak]:.3g} N at {traj.t[peak]:.3g} s: off-scale)")
    _legend_above(ax, handles, ncol=2)
    return ax


def plot_tool(ax: Axes, traj: Trajectory) -> Axes:
    """The tool: its tangential error to the path (or to the touch point) [mm], or its displacement [mm].

    The tool's speed [m/s] is on a second axis, on the right, in grey.
    """
    handles: list[Any] = []
    if np.all(np.isfinite(traj.ref_pos)) and traj.has_surface:
        gap = traj.ee_pos - traj.ref_pos
        normal = np.nan_to_num(traj.normal)
        tangential = 1e3 * np.linalg.norm(gap - np.einsum("ij,ij->i", gap, normal)[:, None] * normal, axis=1)
        moving = np.ptp(traj.ref_pos, axis=0).max() > 1e-6
        what = "path error" if moving else "distance to the touch point"
        handles += ax.plot(traj.t, tangential, color="C0", lw=1.2, label=what)
        ax.set_ylabel(f"{what} [mm]")
        _limit(ax, [tangential], robust=True)
    else:
        for i, c in enumerate("xyz"):
            shift = 1e3 * (traj.ee_pos[:, i] - traj.ee_pos[0, i])
            handles += ax.plot(traj.t, shift, color=f"C{i}", lw=1.2, label=f"{c} - {c}(0)")
        ax.set_ylabel("tool displacement [mm]")
    handles += _mark_phases(ax, traj)
    speed_ax = ax.twinx()
    handles += speed_ax.plot(
        traj.t, np.linalg.norm(traj.ee_vel, axis=1), color="0.35", lw=0.8, label="tool speed (right axis)"
    )
    speed_ax.set_ylabel("tool speed [m/s]", color="0.35")
    speed_ax.tick_params(axis="y", colors="0.35")
    _limit(speed_ax, [np.linalg.norm(traj.ee_vel, axis=1)], robust=True)
    _legend_above(ax, handles, ncol=3)
    return ax


def plot_joint_efforts(
    ax: Axes, traj: Trajectory, *, prismatic: bool | None = None, robot: Robot | None = None
) -> tuple[Axes, bool]:
    """The joints' commanded efforts: torques [N m] of revolute joints or forces [N] of prismatic ones.

    ``prismatic`` picks the kind (``None``: the kind most joints have). Each joint's torque limit (the one the
    law saturates at, else the URDF's) is drawn dashed in the joint's colour, but only when it falls inside the
    axis' range; returns the axes and whether some limit was drawn.
    """
    columns = joint_columns(traj, robot)
    if prismatic is None:
        prismatic = sum(c.prismatic for c in columns) > len(columns) / 2
    chosen = [c for c in columns if c.prismatic == prismatic]
    style = _joint_style(traj, columns)
    limits = _torque_limits(traj, len(columns))
    for c in sorted(chosen, key=lambda c: style.labels[c.index] is not None):  # named joints on top
        named = style.labels[c.index] is not None
        ax.plot(traj.t, traj.tau[:, c.index], color=style.colors[c.index], lw=1.0 if named else 0.6)
    kind = "joint force [N]" if prismatic else "joint torque [N m]"
    ax.set_ylabel(kind if chosen else f"{kind}: none")
    if chosen:
        _limit(ax, [traj.tau[:, [c.index for c in chosen]]], floor=1.0)
    lo, hi = ax.get_ylim()
    drawn = False
    for c in chosen:
        if style.labels[c.index] is None:  # a joint drawn in grey: its limit would be clutter
            continue
        lim = limits[c.index]
        for value in (-lim, lim):
            if np.isfinite(value) and lo <= value <= hi:
                ax.axhline(value, color=style.colors[c.index], ls="--", lw=0.8)
                drawn = True
    return ax, drawn


def plot_joint_speeds(ax: Axes, traj: Trajectory, *, prismatic: bool | None = None, robot: Robot | None = None) -> Axes:
    """The joints' speeds as a share of their URDF velocity limits [%], on a symmetric-log scale.

    With no velocity limits in the log, the speeds themselves: rad/s for revolute joints or m/s for prismatic
    ones (``prismatic`` picks the kind, as in :func:`plot_joint_efforts`).
    """
    columns = joint_columns(traj, robot)
    style = _joint_style(traj, columns)
    vmax = _limits(traj, "velocity_limit", len(columns))
    ordered = sorted(columns, key=lambda c: style.labels[c.index] is not None)
    if np.isfinite(vmax).all():
        for c in ordered:
            named = style.labels[c.index] is not None
            ratio = 100.0 * np.abs(traj.v[:, c.index]) / vmax[c.index]
            ax.plot(traj.t, ratio, color=style.colors[c.index], lw=1.0 if named else 0.6)
        ax.axhline(100.0, color=REFERENCE_COLOR, ls="--", lw=0.8, label="URDF velocity limit")
        ax.set_ylabel("|joint speed| / URDF limit [%]")
        ax.set_yscale("symlog", linthresh=1e-2)
        ax.set_ylim(0.0, 300.0)
        _legend_above(ax, ncol=1)
        return ax
    if prismatic is None:
        prismatic = sum(c.prismatic for c in columns) > len(columns) / 2
    for c in ordered:
        if c.prismatic == prismatic:
            ax.plot(traj.t, np.abs(traj.v[:, c.index]), color=style.colors[c.index], lw=1.0)
    ax.set_ylabel(f"|joint speed| [{'m/s' if prismatic else 'rad/s'}]")
    ax.set_yscale("symlog", linthresh=1e-4)
    return ax


def plot_run(traj: Trajectory, *, figure: Figure | None = None, robot: Robot | None = None) -> Figure:
    """One run on four panels: normal force, tool, joint efforts, joint speeds; the joints' legend below.

    Top left :func:`plot_normal_force`, top right :func:`plot_tool`, bottom left :func:`plot_joint_efforts`
    (revolute torques [N m] and, on an axis of their own, prismatic forces [N]), bottom right
    :func:`plot_joint_speeds`. ``figure``: draw into this (empty) figure instead of a new one; ``robot``: the
    robot of the run, which tells prismatic from revolute joints without reading its URDF again.
    """
    fig = figure or Figure(figsize=(12, 8.5), layout="constrained")
    columns = joint_columns(traj, robot)
    kinds = sorted({c.prismatic for c in columns})  # [False], [True] or [False, True]
    grid = fig.add_gridspec(2, 2)
    force_ax = fig.add_subplot(grid[0, 0])
    plot_normal_force(force_ax, traj)
    tool_ax = plot_tool(fig.add_subplot(grid[0, 1], sharex=force_ax), traj)
    effort_grid = grid[1, 0].subgridspec(len(kinds), 1, height_ratios=(3, 2) if len(kinds) > 1 else None)
    drawn = False
    effort_axes = []
    for k, prismatic in enumerate(kinds):
        ax, limit_drawn = plot_joint_efforts(
            fig.add_subplot(effort_grid[k], sharex=force_ax), traj, prismatic=prismatic, robot=robot
        )
        effort_axes.append(ax)
        drawn |= limit_drawn
    speed_ax = plot_joint_speeds(fig.add_subplot(grid[1, 1], sharex=force_ax), traj, robot=robot)
    for ax in [*effort_axes[:-1], force_ax, tool_ax]:
        ax.tick_params(labelbottom=False)
    for ax in (effort_axes[-1], speed_ax):
        ax.set_xlabel("time [s]")
    for ax in fig.axes:
        ax.grid(True, alpha=0.3)
        ax.set_xlim(float(traj.t[0]), float(traj.t[-1]))
    style = _joint_style(traj, columns)
    handles: list[Any] = [
        Line2D([], [], color=style.colors[c.index], lw=1.5, label=style.labels[c.index])
        for c in columns
        if style.labels[c.index] is not None
    ]
    if style.others:
        handles.append(Line2D([], [], color=OTHER_JOINTS_COLOR, lw=1.0, label=f"{style.others} other joints"))
    if drawn:
        handles.append(Line2D([], [], color="0.3", ls="--", lw=0.8, label="torque limit (in the joint's colour)"))
    fig.legend(
        handles=handles,
        loc="outside lower center",
        ncol=min(len(handles), 5),
        title="joints (URDF names)",
        title_fontsize=8,
        **_LEGEND,
    )
    scenario, robot_name = traj.meta.get("scenario_name"), traj.meta.get("robot", "")
    named = f"{scenario} ({robot_name})" if scenario and scenario != robot_name else robot_name
    fig.suptitle(f"{named}: {label(traj)}")
    return fig


# ---------------------------------------------------------------------------------------------- the paper
def plot_paper_figure(curves: dict[str, Trajectory], *, title: str = "", figure: Figure | None = None) -> Figure:
    """The paper's Fig. 5 / Fig. 6 layout: position, velocity, contact force and actuator force against time.

    The contact force twice more: over the whole run its scale is set by the impacts (thousands of newtons), so
    below it a zoom on its regulation at ``f_des`` (a few newtons) over the whole run and, beside that, around
    the settling of the last run to settle (within 2 % of ``f_des``: what the figure is about). Signs are the
    paper's: +x toward the wall, contact force ``f_ext`` (negative while pressing), actuator force ``f = tau``. A
    run that diverged is drawn up to where it stopped, and said so in the legend.
    """
    from defic_arm.analysis import summarize

    fig = figure or Figure(figsize=(8, 11), layout="constrained")
    grid = fig.add_gridspec(5, 3, height_ratios=(1.0, 1.0, 0.8, 1.2, 1.0))
    position = fig.add_subplot(grid[0, :])
    velocity = fig.add_subplot(grid[1, :], sharex=position)
    force = fig.add_subplot(grid[2, :], sharex=position)
    settled = [s for c in curves.values() if "diverged_at" not in c.meta and (s := summarize(c).settling_time)]
    zoom = fig.add_subplot(grid[3, :2] if settled else grid[3, :], sharex=position)
    settling = fig.add_subplot(grid[3, 2], sharey=zoom) if settled else None
    actuator = fig.add_subplot(grid[4, :], sharex=position)
    handles = []
    wall = 0.0
    for k, traj in enumerate(curves.values()):
        wall = np.array(traj.meta.get("surface", {}).get("point", [np.nan] * 3), dtype=float)[0]
        lab = label(traj)
        if "diverged_at" in traj.meta:
            lab += f": thrown off the wall, run stopped at {traj.meta['diverged_at']:.3f} s"
        (line,) = position.plot(traj.t, traj.ee_pos[:, 0] - wall, color=f"C{k}", label=lab)
        handles.append(line)
        velocity.plot(traj.t, traj.v[:, 0], color=f"C{k}")
        for ax in (force, zoom, settling):
            if ax is not None:
                ax.plot(traj.t, traj.f_ext[:, 0], color=f"C{k}", lw=1.0)
        actuator.plot(traj.t, traj.tau[:, 0], color=f"C{k}")
    first = next(iter(curves.values()))
    f_des = float(first.f_des[0, 0])
    handles.append(position.axhline(0.0, color="0.3", lw=0.8, label="the wall"))
    for ax in (force, zoom, settling):
        if ax is not None:
            desired = ax.axhline(f_des, color=REFERENCE_COLOR, ls=":", lw=1.2, label=f"f_des = {f_des:g} N")
    handles.append(desired)
    position.set_ylabel("tip x - wall x [m]")
    velocity.set_ylabel("velocity [m/s]")
    force.set_ylabel("contact force\nf_ext [N]")
    zoom.set_ylabel("f_ext, zoom on the\nregulation [N]\n(impacts off-scale)")
    actuator.set_ylabel("actuator force f [N]")
    actuator.set_xlabel("time [s]")
    bounded = [c for c in curves.values() if "diverged_at" not in c.meta] or list(curves.values())
    _limit(force, [c.f_ext[:, 0] for c in bounded])
    _limit(actuator, [c.tau[:, 0] for c in bounded])
    _limit(velocity, [c.v[:, 0] for c in bounded])
    _limit(position, [c.ee_pos[:, 0] - wall for c in bounded])
    band = max(abs(f_des), 1.0)
    zoom.set_ylim(min(f_des, 0.0) - band, max(f_des, 0.0) + 0.5 * band)
    position.set_xlim(0.0, max(float(c.t[-1]) for c in curves.values()))
    if settling is not None:
        t_settled = max(settled)
        settling.set_xlim(t_settled - 0.15, t_settled + 0.1)
        settling.axvline(t_settled, color="0.5", ls="--", lw=0.7)
        settling.set_xlabel("time [s]")
        settling.set_title(f"settled within 2 % at {t_settled:.3g} s", fontsize=8)
        settling.tick_params(labelleft=False)
        zoom.tick_params(labelbottom=True)
        zoom.set_xlabel("time [s]")
    for ax in (position, velocity, force):
        ax.tick_params(labelbottom=False)
    for ax in fig.axes:
        ax.grid(True, alpha=0.3)
    _legend_above(position, handles, ncol=2)
    if title:
        fig.suptitle(title)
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
