"""The 3-D viewer: a run replayed in meshcat, as a live viewer or as one self-contained HTML page.

The scene shows the robot's visual meshes, the contact surface, the tool's path, and two force arrows at
the contact frame: the measured contact force ``f_ext[:, :3]`` (red) and the desired force ``f_des[:3]``
(a wider translucent green sleeve). Both are the force **on the robot** (:mod:`defic_arm.conventions`) and
are drawn as pushes on the tool: the arrow's tip is at the contact frame's origin ``ee_pos``, its tail behind
the surface (seen through it), pointing along the surface's outward normal while the tool presses. An arrow
is ``force_scale`` metres long per newton.

Pinocchio's ``MeshcatVisualizer`` loads the meshes; it has no animation export, so the animation is built
here from the geometry placements (``pin.forwardKinematics`` + ``pin.updateGeometryPlacements``) at the run's
samples resampled to ``fps``.

Scene paths, under meshcat's root ``/meshcat``:

========================  =============================================================================
``robot/visuals/<name>``  one node per visual geometry object (Pinocchio's naming)
``surface``               a thin translucent slab whose face is the contact plane
``forces/measured``       arrow of ``f_ext[:, :3]``; children ``shaft`` and ``head``
``forces/desired``        arrow of ``f_des[:3]`` (drawn only if it is not zero)
``tool_path``             line through ``ee_pos``
========================  =============================================================================

:func:`export_html` needs no server: the scene is recorded by :class:`SceneRecorder`, which stands in for
meshcat's server-backed window, and written with meshcat's viewer script inlined. :func:`show` starts a
meshcat server (a subprocess that lives until Python exits).
"""

from __future__ import annotations

import base64
import contextlib
import html
import importlib.resources
import io
import json
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
import umsgpack
import zmq
from meshcat.animation import Animation
from meshcat.servers.tree import SceneTree, find_node, walk

from defic_arm.errors import ConfigError, DeficArmError, RobotLoadError
from defic_arm.robot import Robot
from defic_arm.trajectory import Trajectory
from defic_arm.validation import positive

#: Root of the robot's nodes; its visual geometry objects live under ``<ROBOT_NODE>/visuals``.
ROBOT_NODE = "robot"
SURFACE_NODE = "surface"
MEASURED_FORCE_NODE = "forces/measured"
DESIRED_FORCE_NODE = "forces/desired"
TOOL_PATH_NODE = "tool_path"

#: Side length [m] and thickness [m] of the slab that shows the contact surface.
SURFACE_SIZE = 0.6
SURFACE_THICKNESS = 0.004
SURFACE_OPACITY = 0.3

#: Arrow dimensions [m]: shaft radius, head radius, head length (the head shrinks on shorter arrows).
ARROW_SHAFT_RADIUS = 0.008
ARROW_HEAD_RADIUS = 0.02
ARROW_HEAD_LENGTH = 0.045
#: The desired-force arrow is a wider translucent sleeve, so that the measured one shows inside it.
DESIRED_ARROW_WIDENING = 1.8
DESIRED_OPACITY = 0.35

MEASURED_COLOR = 0xD62728
DESIRED_COLOR = 0x2CA02C
SURFACE_COLOR = 0xE8C98A
TOOL_PATH_COLOR = 0xFF7F0E

#: Vertical field of view [deg] of meshcat's default camera.
CAMERA_FOV_DEG = 75.0

_Y_AXIS = np.array([0.0, 1.0, 0.0])
_Z_AXIS = np.array([0.0, 0.0, 1.0])


# ---------------------------------------------------------------------------------------------- offline scene
class SceneRecorder:
    """A stand-in for meshcat's ``ViewerWindow`` that keeps the scene instead of sending it to a server.

    ``meshcat.Visualizer(window=SceneRecorder())`` takes every drawing command as usual. The recorder files
    the commands in a tree of paths the way meshcat's server does (a new ``set_object`` on a path replaces the
    old object and its properties, ``delete`` drops a subtree), and :meth:`get_scene` writes the page that
    ``Visualizer.static_html()`` returns: the viewer script inlined and the commands embedded, replayed in the
    server's order when the page loads. Nothing is started and no port is opened.
    """

    def __init__(self) -> None:
        self.tree = SceneTree()
        self.title = "MeshCat"

    def send(self, command: Any) -> None:
        """File one meshcat command (``SetObject``, ``SetTransform``, ..., or Pinocchio's mesh objects)."""
        data = command.lower()
        kind = data["type"]
        path = [p for p in data.get("path", "").split("/") if p]
        packed = umsgpack.packb(data)
        if kind == "delete":
            if path:
                find_node(self.tree, path[:-1]).pop(path[-1], None)
            else:
                self.tree = SceneTree()
            return
        node = find_node(self.tree, path)
        if kind == "set_object":
            node.object = packed
            node.properties = []
        elif kind == "set_transform":
            node.transform = packed
        elif kind == "set_property":
            node.properties.append(packed)
        elif kind == "set_animation":
            node.animation = packed
        else:
            raise DeficArmError(f"meshcat command {kind!r} cannot be saved in a static page")

    def commands(self) -> list[bytes]:
        """Return the msgpack-packed commands that rebuild the scene, in the order the page replays them."""
        packed: list[bytes] = []
        for node in walk(self.tree):
            if node.object is not None:
                packed.append(node.object)
            packed.extend(node.properties)
            if node.transform is not None:
                packed.append(node.transform)
            if node.animation is not None:
                packed.append(node.animation)
        return packed

    def get_scene(self) -> str:
        """Return the scene as one self-contained HTML page (what ``Visualizer.static_html()`` returns)."""
        viewer_js = importlib.resources.files("meshcat").joinpath("viewer/dist/main.min.js").read_text("utf-8")
        encoded = [base64.b64encode(c).decode("ascii") for c in self.commands()]
        return _PAGE.format(title=html.escape(self.title), viewer_js=viewer_js, commands=json.dumps(encoded))

    def __repr__(self) -> str:
        return "<SceneRecorder (no server)>"


#: The static page. The commands sit in a JSON block and are replayed synchronously, in order.
_PAGE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<meta name="generator" content="defic_arm.viz.meshcat_view">
<title>{title}</title>
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<script>
{viewer_js}
</script>
<script type="application/json" id="meshcat-commands">{commands}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(function () {{
  var commands = JSON.parse(document.getElementById("meshcat-commands").textContent);
  for (var i = 0; i < commands.length; i++) {{
    var text = atob(commands[i]);
    var bytes = new Uint8Array(text.length);
    for (var k = 0; k < text.length; k++) bytes[k] = text.charCodeAt(k);
    viewer.handle_command_bytearray(bytes);
  }}
}})();
</script>
</body>
</html>
"""


def _offline_visualizer() -> meshcat.Visualizer:
    """Make a ``meshcat.Visualizer`` backed by a :class:`SceneRecorder`: no server, ``static_html()`` works."""
    return meshcat.Visualizer(window=SceneRecorder())


# ---------------------------------------------------------------------------------------------- frames
@dataclass(frozen=True)
class _ArrowKeys:
    """One force arrow at every animation frame (F frames)."""

    transform_arrow_to_world: np.ndarray  # (F, 4, 4), the arrow's +y axis along the force
    shaft_length: np.ndarray  # (F,) [m]
    head_scale: np.ndarray  # (F,) in [0, 1]: arrows shorter than the head shrink, width included


def _check_inputs(robot: Robot, trajectory: Trajectory) -> None:
    n = len(trajectory)
    if n == 0:
        raise ConfigError("the trajectory is empty: there is nothing to animate")
    expected = {"t": (n,), "q": (n, robot.nq), "f_ext": (n, 6), "ee_pos": (n, 3)}
    for name, shape in expected.items():
        value = np.asarray(getattr(trajectory, name))
        if value.shape != shape:
            raise ConfigError(
                f"trajectory.{name} has shape {value.shape}, expected {shape} for robot {robot.model.name!r} "
                f"(nq={robot.nq}); was the trajectory made with another robot?"
            )
        if not np.all(np.isfinite(value)):
            raise ConfigError(f"trajectory.{name} has non-finite entries: a diverged run cannot be animated")
    if np.any(np.diff(trajectory.t) < 0):
        raise ConfigError("trajectory.t must not decrease")


def frame_samples(t: np.ndarray, fps: float) -> np.ndarray:
    """Return the indices (F,) of the samples shown at ``fps``: the last at or before each frame's time.

    Frame ``i`` shows time ``t[0] + i / fps``; the nearest earlier sample is used rather than an
    interpolation, which keeps ``q`` valid on any joint (continuous joints included).
    """
    t = np.asarray(t, dtype=float)
    n_frames = int(np.floor((t[-1] - t[0]) * fps + 1e-9)) + 1
    frame_times = t[0] + np.arange(n_frames) / fps
    return np.clip(np.searchsorted(t, frame_times + 1e-12, side="right") - 1, 0, len(t) - 1)


def _rotation_y_to(direction: np.ndarray) -> np.ndarray:
    """Rotation (3, 3) that takes +y onto the unit vector ``direction``."""
    return pin.Quaternion.FromTwoVectors(_Y_AXIS, direction).toRotationMatrix()


def _arrow_keys(tip_world: np.ndarray, force_world: np.ndarray, force_scale: float) -> _ArrowKeys:
    """Arrow poses and lengths for forces (F, 3) [N] whose tips are at the points (F, 3) [m].

    The arrow ends at the point it acts on, as a push drawn on a free-body diagram: a contact force on the
    robot starts behind the surface and ends at the tool, instead of disappearing into the robot's links.
    """
    lengths = np.linalg.norm(force_world, axis=1) * force_scale  # (F,) [m]
    transforms = np.tile(np.eye(4), (len(lengths), 1, 1))
    rotation = np.eye(3)
    for i, (length, force) in enumerate(zip(lengths, force_world, strict=True)):
        if length > 1e-9:  # a zero force keeps the previous direction: the arrow just shrinks to nothing
            rotation = _rotation_y_to(force / np.linalg.norm(force))
        transforms[i, :3, :3] = rotation
        transforms[i, :3, 3] = tip_world[i] - length * rotation[:, 1]
    head = np.minimum(lengths, ARROW_HEAD_LENGTH)
    return _ArrowKeys(transforms, lengths - head, head / ARROW_HEAD_LENGTH)


def _geometry_placements(robot: Robot, visual_model: pin.GeometryModel, qs: np.ndarray) -> np.ndarray:
    """World placements (F, G, 4, 4) of the G visual geometry objects at the configurations ``qs`` (F, nq)."""
    data = robot.model.createData()  # the robot's own data is left alone
    geom_data = visual_model.createData()
    out = np.empty((len(qs), visual_model.ngeoms, 4, 4))
    for i, q in enumerate(qs):
        pin.forwardKinematics(robot.model, data, q)
        pin.updateGeometryPlacements(robot.model, data, visual_model, geom_data)
        for g in range(visual_model.ngeoms):
            out[i, g] = geom_data.oMg[g].homogeneous
    return out


def _geometry_node(name: str) -> str:
    """Path of a visual geometry object, as Pinocchio's ``MeshcatVisualizer.getViewerNodeName`` names it."""
    return f"{ROBOT_NODE}/visuals/{name}"


@dataclass(frozen=True)
class _Frames:
    """What the animation shows at each of its F frames, computed once for the scene and the keyframes."""

    fps: float
    samples: np.ndarray  # (F,) index of the trajectory sample shown at each frame
    geometry_nodes: tuple[str, ...]  # (G,) scene paths of the visual geometry objects
    placements: np.ndarray  # (F, G, 4, 4) transform_geometry_to_world
    arrows: dict[str, _ArrowKeys]  # scene path of each force arrow -> its keys


def _frames(robot: Robot, trajectory: Trajectory, fps: float, force_scale: float) -> _Frames:
    """Validate the inputs and compute every frame's placements and arrows."""
    fps = positive("fps", fps)
    force_scale = positive("force_scale", force_scale, allow_zero=True)
    _check_inputs(robot, trajectory)
    samples = frame_samples(trajectory.t, fps)
    visual_model = robot.visual_model
    anchors = trajectory.ee_pos[samples]
    arrows = {MEASURED_FORCE_NODE: _arrow_keys(anchors, trajectory.f_ext[samples, :3], force_scale)}
    f_des = np.asarray(trajectory.f_des, dtype=float)[:3]
    if np.linalg.norm(f_des) > 0:
        arrows[DESIRED_FORCE_NODE] = _arrow_keys(anchors, np.tile(f_des, (len(samples), 1)), force_scale)
    return _Frames(
        fps=fps,
        samples=samples,
        geometry_nodes=tuple(_geometry_node(obj.name) for obj in visual_model.geometryObjects),
        placements=_geometry_placements(robot, visual_model, trajectory.q[samples]),
        arrows=arrows,
    )


def _animation(frames: _Frames) -> Animation:
    animation = Animation(default_framerate=frames.fps)
    root = _offline_visualizer()  # only its path (/meshcat) is used
    for frame in range(len(frames.samples)):
        with animation.at_frame(root, frame) as keys:
            for node, transform in zip(frames.geometry_nodes, frames.placements[frame], strict=True):
                keys[node].set_transform(transform)
            for node, arrow in frames.arrows.items():
                _key_arrow(keys[node], arrow, frame)
    return animation


def build_animation(robot: Robot, trajectory: Trajectory, *, fps: float = 30, force_scale: float = 0.01) -> Animation:
    """Build the meshcat animation of a run: robot geometry and force arrows, one keyframe per frame.

    Frame ``i`` shows the sample at or just before ``t[0] + i / fps`` (see :func:`frame_samples`), played
    in real time (meshcat's ``timeScale`` control slows it down). The tracks set the pose of every visual
    geometry object (``robot/visuals/<name>``) and the pose and length of the force arrows; the static parts
    of the scene (meshes, surface, path, camera) are drawn by :func:`draw_scene`.

    Args:
        robot: The robot of the run (its ``nq`` must match ``trajectory.q``).
        trajectory: The run's log.
        fps: Frames per second of the animation.
        force_scale: Arrow length per unit force [m/N].

    Returns:
        The animation, to pass to ``Visualizer.set_animation``.

    Raises:
        ConfigError: Bad ``fps`` or ``force_scale``, an empty trajectory, or one of another robot.
        RobotLoadError: The robot's visual geometry cannot be loaded.

    """
    return _animation(_frames(robot, trajectory, fps, force_scale))


def _key_arrow(keys: Any, arrow: _ArrowKeys, frame: int) -> None:
    """Set one frame's keys of an arrow (``keys`` is meshcat's ``AnimationFrameVisualizer`` at its node)."""
    keys.set_transform(arrow.transform_arrow_to_world[frame])
    shaft = max(float(arrow.shaft_length[frame]), 1e-6)  # a zero scale would make a singular matrix
    head = max(float(arrow.head_scale[frame]), 1e-6)
    keys["shaft"].set_property("scale", "vector3", [head, shaft, head])
    keys["head"].set_property("position", "vector3", [0.0, float(arrow.shaft_length[frame]), 0.0])
    keys["head"].set_property("scale", "vector3", [head, head, head])


# ---------------------------------------------------------------------------------------------- static scene
class _BaseAtOrigin(mg.Cylinder):
    """A cylinder or cone along +y whose base is at the origin (meshcat centres them on it)."""

    def intrinsic_transform(self) -> np.ndarray:
        """Return the shift by half the height along +y, transposed.

        meshcat sends this matrix row by row while three.js reads it column by column (``SetTransform``
        transposes its matrix, ``Object.lower`` does not).
        """
        T = np.eye(4)
        T[1, 3] = self.height / 2
        return T.T


def _draw_arrow(
    vis: meshcat.Visualizer, arrow: _ArrowKeys, color: int, *, opacity: float = 1.0, widening: float = 1.0
) -> None:
    """Draw an arrow at its first frame: a unit shaft scaled along +y and a cone on top."""
    material = mg.MeshPhongMaterial(color=color, opacity=opacity)
    shaft_geometry = _BaseAtOrigin(1.0, widening * ARROW_SHAFT_RADIUS)
    head_geometry = _BaseAtOrigin(ARROW_HEAD_LENGTH, radiusTop=0.0, radiusBottom=widening * ARROW_HEAD_RADIUS)
    vis["shaft"].set_object(shaft_geometry, material)
    vis["head"].set_object(head_geometry, material)
    vis.set_transform(arrow.transform_arrow_to_world[0])
    shaft = max(float(arrow.shaft_length[0]), 1e-6)
    head = max(float(arrow.head_scale[0]), 1e-6)
    vis["shaft"].set_property("scale", [head, shaft, head])
    vis["head"].set_property("position", [0.0, float(arrow.shaft_length[0]), 0.0])
    vis["head"].set_property("scale", [head, head, head])


def _load_robot_meshes(vis: meshcat.Visualizer, robot: Robot, q: np.ndarray) -> None:
    """Load the visual meshes with Pinocchio's ``MeshcatVisualizer`` and place them at ``q``."""
    from pinocchio.visualize import MeshcatVisualizer  # here: it imports every Pinocchio viewer backend

    viz = MeshcatVisualizer(robot.model, None, robot.visual_model)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        viz.initViewer(viewer=vis)
        viz.loadViewerModel(rootNodeName=ROBOT_NODE)
    problems = [str(w.message) for w in caught if issubclass(w.category, UserWarning)]
    if problems:
        raise RobotLoadError(f"cannot draw the visual geometry of {robot.model.name!r}: " + " | ".join(problems))
    viz.display(q)


def _draw_surface(vis: meshcat.Visualizer, trajectory: Trajectory) -> None:
    """Draw a translucent slab whose face is the contact plane, centred under the tool's mean position."""
    normal = np.asarray(trajectory.surface_normal, dtype=float)
    normal = normal / np.linalg.norm(normal)
    point = np.asarray(trajectory.surface_point, dtype=float)
    mean_tool = trajectory.ee_pos.mean(axis=0)
    centre = mean_tool - ((mean_tool - point) @ normal) * normal  # the tool's projection on the plane
    transform_slab_to_world = np.eye(4)
    transform_slab_to_world[:3, :3] = pin.Quaternion.FromTwoVectors(_Z_AXIS, normal).toRotationMatrix()
    transform_slab_to_world[:3, 3] = centre - 0.5 * SURFACE_THICKNESS * normal  # the slab lies behind the plane
    vis.set_object(
        mg.Box([SURFACE_SIZE, SURFACE_SIZE, SURFACE_THICKNESS]),
        mg.MeshPhongMaterial(color=SURFACE_COLOR, opacity=SURFACE_OPACITY),
    )
    vis.set_transform(transform_slab_to_world)


def _bounding_spheres(visual_model: pin.GeometryModel) -> tuple[np.ndarray, np.ndarray]:
    """Centres (G, 3) [m] in each geometry's frame and radii (G,) [m] of spheres that hold its shape."""
    centres = np.zeros((visual_model.ngeoms, 3))
    radii = np.full(visual_model.ngeoms, 0.05)  # a guess for a shape that Coal cannot bound
    for g, obj in enumerate(visual_model.geometryObjects):
        try:
            obj.geometry.computeLocalAABB()
            centres[g] = obj.geometry.aabb_center
            radii[g] = obj.geometry.aabb_radius
        except (AttributeError, RuntimeError, TypeError):
            pass
    return centres, radii


def _aim_camera(vis: meshcat.Visualizer, robot: Robot, trajectory: Trajectory, frames: _Frames) -> None:
    """Frame the robot and the tool path from the side of the contact, all in view.

    meshcat 0.3's camera always looks at (and orbits about) the world origin: moving ``/Cameras/default``
    moves the camera but not the point it looks at. So the scene (``/meshcat``, with the grid and the axes)
    is shifted to put the middle of the run at the origin, and the camera is placed at a distance that fits
    every frame's geometry (a bounding sphere per object) and the tool path in the vertical field of view.
    """
    centres_local, radii = _bounding_spheres(robot.visual_model)
    rotations, translations = frames.placements[:, :, :3, :3], frames.placements[:, :, :3, 3]
    centres = (np.einsum("fgij,gj->fgi", rotations, centres_local) + translations).reshape(-1, 3)
    centres = np.vstack([centres, trajectory.ee_pos])
    radii = np.concatenate([np.tile(radii, len(frames.samples)), np.zeros(len(trajectory))])
    centre = 0.5 * ((centres - radii[:, None]).min(axis=0) + (centres + radii[:, None]).max(axis=0))
    radius = float(np.max(np.linalg.norm(centres - centre, axis=1) + radii)) + 0.05  # [m]
    direction = np.array([1.0, -1.0, 0.6])
    if trajectory.has_surface:
        normal = np.asarray(trajectory.surface_normal, dtype=float)
        side = np.cross(_Z_AXIS, normal)
        if np.linalg.norm(side) > 0.3:  # a wall: look along it from above, the arrows across the view
            direction = side / np.linalg.norm(side) + 0.15 * normal + 0.45 * _Z_AXIS
    direction /= np.linalg.norm(direction)
    offset_world = radius / np.sin(np.radians(CAMERA_FOV_DEG) / 2) * direction
    transform_run_to_scene = np.eye(4)
    transform_run_to_scene[:3, 3] = -centre
    for node in ("/meshcat", "/Grid", "/Axes"):
        vis[node].set_transform(transform_run_to_scene)
    # The camera's parent node is turned +90 deg about x to three.js's y-up axes: world (x, y, z) is (x, z, -y).
    offset_camera = [float(offset_world[0]), float(offset_world[2]), float(-offset_world[1])]
    vis["/Cameras/default/rotated/<object>"].set_property("position", offset_camera)


def draw_scene(
    vis: meshcat.Visualizer,
    robot: Robot,
    trajectory: Trajectory,
    *,
    fps: float = 30,
    force_scale: float = 0.01,
    play: bool = True,
) -> None:
    """Draw a run into a meshcat visualizer (live or offline) and set its animation.

    Args:
        vis: The visualizer, at its root path.
        robot: The robot of the run.
        trajectory: The run's log.
        fps: Frames per second of the animation.
        force_scale: Arrow length per unit force [m/N].
        play: Start the animation as soon as the scene is shown.

    Raises:
        ConfigError: Bad parameters, or a trajectory that does not fit the robot.
        RobotLoadError: The robot's meshes cannot be loaded or drawn.

    """
    _draw(vis, robot, trajectory, _frames(robot, trajectory, fps, force_scale), play=play)


def _draw(vis: meshcat.Visualizer, robot: Robot, trajectory: Trajectory, frames: _Frames, *, play: bool) -> None:
    _load_robot_meshes(vis, robot, trajectory.q[frames.samples[0]])
    if trajectory.has_surface and np.all(np.isfinite(trajectory.surface_point)):
        _draw_surface(vis[SURFACE_NODE], trajectory)
    if len(trajectory) > 1:
        points = np.asarray(trajectory.ee_pos, dtype=np.float32).T  # (3, N)
        material = mg.LineBasicMaterial(color=TOOL_PATH_COLOR)
        vis[TOOL_PATH_NODE].set_object(mg.Line(mg.PointsGeometry(points), material))
    _draw_arrow(vis[MEASURED_FORCE_NODE], frames.arrows[MEASURED_FORCE_NODE], MEASURED_COLOR)
    if DESIRED_FORCE_NODE in frames.arrows:
        desired = frames.arrows[DESIRED_FORCE_NODE]
        _draw_arrow(
            vis[DESIRED_FORCE_NODE], desired, DESIRED_COLOR, opacity=DESIRED_OPACITY, widening=DESIRED_ARROW_WIDENING
        )
    _aim_camera(vis, robot, trajectory, frames)
    if len(frames.samples) > 1:  # a single frame is a still: no clip of zero duration
        vis.set_animation(_animation(frames), play=play, repetitions=1)


# ---------------------------------------------------------------------------------------------- public API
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
        DeficArmError: The file cannot be written.

    """
    vis = _offline_visualizer()
    draw_scene(vis, robot, trajectory, fps=fps, force_scale=force_scale, play=play)
    recorder = vis.window
    controller = trajectory.meta.get("controller", "")
    recorder.title = f"defic_arm: {robot.model.name}" + (f" ({controller})" if controller else "")
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(vis.static_html(), encoding="utf-8")
    except OSError as err:
        raise DeficArmError(f"cannot write the viewer page {str(path)!r}: {err}") from err
    return path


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
