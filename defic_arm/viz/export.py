"""The run's animation written as one self-contained HTML page, with no server."""

from __future__ import annotations

import os
from pathlib import Path

from defic_arm.files import atomic_write
from defic_arm.robot import Robot
from defic_arm.trajectory import Trajectory
from defic_arm.viz.recorder import _offline_visualizer
from defic_arm.viz.scene import draw_scene


def page_html(
    robot: Robot, trajectory: Trajectory, *, fps: float = 30, force_scale: float = 0.01, play: bool = True
) -> str:
    """The run's animation as one self-contained HTML page (a string); see :func:`export_html`."""
    vis = _offline_visualizer()
    draw_scene(vis, robot, trajectory, fps=fps, force_scale=force_scale, play=play)
    recorder = vis.window
    controller = trajectory.meta.get("controller", "")
    recorder.title = f"defic_arm: {robot.model.name}" + (f" ({controller})" if controller else "")
    return str(vis.static_html())


def export_html(
    robot: Robot,
    trajectory: Trajectory,
    path: str | os.PathLike[str],
    *,
    fps: float = 30,
    force_scale: float = 0.01,
    play: bool = True,
) -> Path:
    """Write the run's animation as one self-contained HTML page; return the path written.

    The page holds meshcat's viewer script, the meshes and the animation with its play, pause and time
    controls (the "Animations" folder of the control panel); it opens from disk in a browser with no server
    and no network. No meshcat server is started. With the Panda the page weighs about 15 MB.

    Args:
        robot: The robot of the run.
        trajectory: The run's log.
        path: Where to write (parent folders are created); ``.html`` is the usual suffix.
        fps: Frames per second of the animation.
        force_scale: Arrow length per unit force [m/N].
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
