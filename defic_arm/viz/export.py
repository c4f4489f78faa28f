"""The run's animation written as one self-contained HTML page, with no server."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from defic_arm.files import atomic_write
from defic_arm.robot import Robot
from defic_arm.trajectory import Trajectory
from defic_arm.viz.animation import frame_samples
from defic_arm.viz.labels import label
from defic_arm.viz.overlay import LegendEntry, Overlay, overlay_html
from defic_arm.viz.recorder import _offline_visualizer
from defic_arm.viz.scene import (
    DESIRED_COLOR,
    DESIRED_PATH_COLOR,
    MEASURED_COLOR,
    SURFACE_COLOR,
    TOOL_PATH_COLOR,
    SceneKey,
    draw_scene,
)


def scale_in_words(force_scale: float, capped_force: float) -> str:
    """The arrows' scale as the legend says it: ``"arrows: 2 cm per N, no longer than at 25 N"``."""
    if force_scale <= 0:
        return "arrows: not drawn (force scale 0)"
    cm_per_newton = 100.0 * force_scale
    text = f"{cm_per_newton:.3g} cm per N" if cm_per_newton >= 1 else f"1 cm per {1 / cm_per_newton:.3g} N"
    if np.isfinite(capped_force):
        text += f", no longer than at {capped_force:.3g} N"
    return f"arrows: {text}"


def legend(robot: Robot, trajectory: Trajectory, key: SceneKey, fps: float) -> Overlay:
    """What the page says over the view of a run drawn with ``key`` (:mod:`defic_arm.viz.overlay`)."""
    entries = [LegendEntry("arrow", MEASURED_COLOR, "measured contact force f_ext")]
    if key.desired_force:
        entries.append(LegendEntry("wide-arrow", DESIRED_COLOR, "desired force f_des (around it)"))
    entries.append(LegendEntry("line", TOOL_PATH_COLOR, "travelled path"))
    if key.desired_path:
        entries.append(LegendEntry("line", DESIRED_PATH_COLOR, "desired path"))
    if key.surface is not None:
        entries.append(LegendEntry("patch", SURFACE_COLOR, f"contact surface ({key.surface})"))
    notes = [
        scale_in_words(key.force_scale, key.capped_force) + ", pushing on the tool, drawn over everything",
        "drag: turn · right-drag: pan · scroll: zoom",
    ]
    samples = frame_samples(trajectory.t, fps)
    if trajectory.has_surface:
        readout = [
            ("normal force", "N", trajectory.f_normal[samples].tolist()),
            ("(desired", "N)", trajectory.f_des_normal[samples].tolist()),
        ]
    else:
        readout = [("|contact force|", "N", np.linalg.norm(trajectory.f_ext[samples, :3], axis=1).tolist())]
    meta = trajectory.meta
    scenario = meta.get("scenario_name") or ""
    description = (meta.get("scenario") or {}).get("description", "") if isinstance(meta.get("scenario"), dict) else ""
    if scenario == robot.model.name:  # a run of simulate --robot: its scenario is named after the robot
        scenario = ""
    subtitle = " · ".join(part for part in (str(scenario), str(description)) if part)
    return Overlay(
        title=f"{robot.model.name} · {label(trajectory)}",
        subtitle=subtitle,
        entries=entries,
        notes=notes,
        fps=fps,
        duration=float((len(samples) - 1) / fps),
        readout=readout,
    )


def page_html(
    robot: Robot, trajectory: Trajectory, *, fps: float = 30, force_scale: float | None = None, play: bool = True
) -> str:
    """The run's animation as one self-contained HTML page (a string); see :func:`export_html`."""
    vis = _offline_visualizer()
    key = draw_scene(vis, robot, trajectory, fps=fps, force_scale=force_scale, play=play)
    recorder = vis.window
    controller = trajectory.meta.get("controller", "")
    recorder.title = f"defic_arm: {robot.model.name}" + (f" ({controller})" if controller else "")
    recorder.overlay = overlay_html(legend(robot, trajectory, key, fps))
    return str(vis.static_html())


def export_html(
    robot: Robot,
    trajectory: Trajectory,
    path: str | os.PathLike[str],
    *,
    fps: float = 30,
    force_scale: float | None = None,
    play: bool = True,
) -> Path:
    """Write the run's animation as one self-contained HTML page; return the path written.

    The page holds meshcat's viewer script, the meshes and the animation, framed from the side of the contact
    (:mod:`defic_arm.viz.framing`), with a legend, a readout of the force and play / pause and time controls
    over the view (:mod:`defic_arm.viz.overlay`); it opens from disk in a browser with no server and no
    network. No meshcat server is started. With the Panda the page weighs about 15 MB.

    Args:
        robot: The robot of the run.
        trajectory: The run's log.
        path: Where to write (parent folders are created); ``.html`` is the usual suffix.
        fps: Frames per second of the animation.
        force_scale: Arrow length per unit force [m/N]; ``None`` picks one for the scene's size.
        play: Start the animation when the page opens (else it waits at the first frame for "play").

    Raises:
        ConfigError: Bad parameters, or a trajectory that does not fit the robot.
        RobotLoadError: The robot's meshes cannot be loaded or drawn.
        DeficArmError: The file cannot be written (it is written atomically: never half a page).

    """
    page = page_html(robot, trajectory, fps=fps, force_scale=force_scale, play=play)
    path = Path(path)
    with atomic_write(path) as fh:
        fh.write(page)
    return path
