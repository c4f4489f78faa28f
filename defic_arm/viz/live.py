"""The live viewer: a run replayed in meshcat's server-backed viewer.

One server per process and address (:func:`start_server`), reused by every :func:`show`: a child process
(:mod:`defic_arm.viz.server`) that serves on the loopback interface unless told otherwise, and ends with the
process that started it, however that process ends.
"""

from __future__ import annotations

import atexit
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass

import meshcat
import zmq

from defic_arm.errors import DeficArmError
from defic_arm.robot import Robot
from defic_arm.trajectory import Trajectory
from defic_arm.viz.animation import _frames
from defic_arm.viz.export import legend, scale_in_words
from defic_arm.viz.scene import (
    DESIRED_COLOR,
    DESIRED_PATH_COLOR,
    MEASURED_COLOR,
    SURFACE_COLOR,
    TOOL_PATH_COLOR,
    _draw,
)

_COLOR_NAMES = {
    MEASURED_COLOR: "red",
    DESIRED_COLOR: "green",
    TOOL_PATH_COLOR: "orange",
    DESIRED_PATH_COLOR: "blue",
    SURFACE_COLOR: "sand",
}

#: Seconds to wait for a new server to say where it listens.
SERVER_START_TIMEOUT = 20.0


@dataclass
class Server:
    """A running meshcat server: its process and where it listens."""

    process: subprocess.Popen[bytes]
    zmq_url: str
    web_url: str
    host: str


_SERVERS: dict[str, Server] = {}


def start_server(host: str = "127.0.0.1") -> Server:
    """The meshcat server of this process on ``host`` (started on first use, then reused).

    Raises:
        DeficArmError: The server did not start.
    """
    server = _SERVERS.get(host)
    if server is not None and server.process.poll() is None:
        return server
    args = [sys.executable, "-u", "-m", "defic_arm.viz.server", "--host", host, "--parent", str(os.getpid())]
    try:
        proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    except OSError as err:
        raise DeficArmError(f"cannot start the meshcat server: {err}") from err
    urls: dict[str, str] = {}
    deadline = time.monotonic() + SERVER_START_TIMEOUT
    assert proc.stdout is not None
    while len(urls) < 2:
        line = proc.stdout.readline().decode("utf-8", "replace").strip()
        if "=" in line:
            key, value = line.split("=", 1)
            urls[key] = value
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            said = proc.stderr.read().decode("utf-8", "replace") if proc.stderr else ""
            raise DeficArmError(f"the meshcat server did not start on {host!r}: {said.strip()[-500:]}")
    server = Server(proc, urls["zmq_url"], urls["web_url"], host)
    _SERVERS[host] = server
    return server


def stop_servers() -> None:
    """Stop every server this process started."""
    for server in _SERVERS.values():
        if server.process.poll() is None:
            server.process.kill()
            server.process.wait()
    _SERVERS.clear()


atexit.register(stop_servers)


def show(
    robot: Robot,
    trajectory: Trajectory,
    *,
    open_browser: bool = False,
    fps: float = 30,
    force_scale: float | None = None,
    host: str = "127.0.0.1",
) -> meshcat.Visualizer:
    """Replay a run in the live meshcat viewer; return the visualizer.

    Draws the scene, sets the animation and prints the viewer's URL and what its colours mean (the live
    viewer is meshcat's own page: it has no legend of its own). In a notebook,
    :func:`defic_arm.viz.notebook.inline` shows a self-contained view that needs no server at all; this one
    needs the kernel alive.

    Args:
        robot: The robot of the run.
        trajectory: The run's log.
        open_browser: Also open the URL in the system's web browser.
        fps: Frames per second of the animation.
        force_scale: Arrow length per unit force [m/N]; ``None`` picks one for the scene's size.
        host: The address the server listens on (the loopback interface by default: only this machine sees it).

    Raises:
        ConfigError: Bad parameters, or a trajectory that does not fit the robot.
        RobotLoadError: The robot's meshes cannot be loaded or drawn.
        DeficArmError: The meshcat server cannot be started.
    """
    frames = _frames(robot, trajectory, fps, force_scale)  # validate and load the meshes before starting a server
    server = start_server(host)
    try:
        vis = meshcat.Visualizer(zmq_url=server.zmq_url)
    except (RuntimeError, OSError, zmq.ZMQError) as err:
        raise DeficArmError(f"cannot reach the meshcat server at {server.zmq_url}: {err}") from err
    vis.delete()  # a reused server: start from an empty scene
    key = _draw(vis, robot, trajectory, frames, play=True)
    print(f"meshcat viewer of {robot.model.name!r}: {server.web_url}")
    entries = legend(robot, trajectory, key, fps).entries
    print("  " + "; ".join(f"{_COLOR_NAMES.get(e.color, hex(e.color))}: {e.text}" for e in entries))
    print("  " + scale_in_words(key.force_scale, key.capped_force) + "; play / pause: Open Controls > Animations")
    if open_browser:
        vis.open()
    return vis


def serve_forever(robot: Robot, trajectory: Trajectory, *, host: str = "127.0.0.1") -> None:
    """Show a run live and serve it until Ctrl-C, SIGTERM or SIGHUP; the server stops with this process."""

    def stop(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, stop)
    show(robot, trajectory, host=host)
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        pass
    finally:
        stop_servers()
