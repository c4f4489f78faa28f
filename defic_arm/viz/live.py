"""The live viewer: a run replayed in meshcat's server-backed viewer.

:func:`show` starts a meshcat server (a subprocess that lives until Python exits, or until :func:`stop_server`).
"""

from __future__ import annotations

import contextlib
import io

import meshcat
import zmq

from defic_arm.errors import DeficArmError
from defic_arm.robot import Robot
from defic_arm.trajectory import Trajectory
from defic_arm.viz.animation import _frames
from defic_arm.viz.scene import _draw


def show(
    robot: Robot,
    trajectory: Trajectory,
    *,
    open_browser: bool = False,
    fps: float = 30,
    force_scale: float = 0.01,
) -> meshcat.Visualizer:
    """Replay a run in a live meshcat viewer; return the visualizer.

    Starts a meshcat server (a subprocess on local ports), draws the scene, sets the animation and prints the
    viewer's URL. In a notebook, end the cell with ``vis.jupyter_cell()`` to embed the viewer. The server
    stops when Python exits normally, or with :func:`stop_server`; a kernel that is killed leaves it running,
    so scripts and notebooks run unattended should call :func:`stop_server` when done.

    Args:
        robot: The robot of the run.
        trajectory: The run's log.
        open_browser: Also open the URL in the system's web browser.
        fps: Frames per second of the animation.
        force_scale: Arrow length per unit force [m/N].

    Raises:
        ConfigError: Bad parameters, or a trajectory that does not fit the robot.
        RobotLoadError: The robot's meshes cannot be loaded or drawn.
        DeficArmError: The meshcat server cannot be started.

    """
    frames = _frames(robot, trajectory, fps, force_scale)  # validate and load the meshes before starting a server
    output = io.StringIO()
    try:
        with contextlib.redirect_stdout(output):  # meshcat prints the URL itself; it is printed once below
            vis = meshcat.Visualizer()
    except (RuntimeError, OSError, zmq.ZMQError) as err:
        raise DeficArmError(f"cannot start the meshcat server: {err} {output.getvalue().strip()}") from err
    try:
        _draw(vis, robot, trajectory, frames, play=True)
    except BaseException:
        stop_server(vis)
        raise
    print(f"meshcat viewer of {robot.model.name!r}: {vis.url()}")
    if open_browser:
        vis.open()
    return vis


def stop_server(vis: meshcat.Visualizer) -> None:
    """Stop the meshcat server that :func:`show` started for ``vis`` (meshcat 0.3's ``close`` cannot)."""
    proc = getattr(vis.window, "server_proc", None)
    if proc is not None and proc.poll() is None:
        proc.kill()
        proc.wait()
