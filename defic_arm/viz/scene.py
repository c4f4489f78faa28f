"""The scene of a run in meshcat: the robot's meshes, the contact surface, the tool's path, the arrows, the camera.

The scene shows the robot's visual meshes, the contact surface, the tool's path, and two force arrows at
the contact frame: the measured contact force ``f_ext[:, :3]`` (red) and the desired force ``f_des[:, :3]``
(a wider translucent green sleeve). Both are the force **on the robot** (:mod:`defic_arm.conventions`) and
are drawn as pushes on the tool: the arrow's tip is at the contact frame's origin ``ee_pos``, its tail behind
the surface (seen through it), pointing along the surface's outward normal while the tool presses. An arrow
is ``force_scale`` metres long per newton.

Pinocchio's ``MeshcatVisualizer`` loads the meshes; their motion and the arrows' are keyed by
:mod:`defic_arm.viz.animation`, which defines the paths of the animated nodes.

Scene paths, under meshcat's root ``/meshcat``:

========================  =============================================================================
``robot/visuals/<name>``  one node per visual geometry object (Pinocchio's naming)
``surface``               the surface, translucent (a thin slab whose face is a plane; a sphere, cylinder,
                          box or mesh as it is)
``forces/measured``       arrow of ``f_ext[:, :3]``; children ``shaft`` and ``head``
``forces/desired``        arrow of ``f_des[:, :3]`` (drawn only if it is not zero)
``tool_path``             line through ``ee_pos`` (the travelled path)
``desired_path``          line through ``ref_pos`` (the desired path, when the task has one)
========================  =============================================================================
"""

from __future__ import annotations

import warnings

import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin

from defic_arm.errors import RobotLoadError
from defic_arm.robot import Robot
from defic_arm.surfaces import Box, Cylinder, Mesh, Plane, Sphere, surface_from_description
from defic_arm.trajectory import Trajectory
from defic_arm.viz.animation import (
    ARROW_HEAD_LENGTH,
    DESIRED_FORCE_NODE,
    MEASURED_FORCE_NODE,
    ROBOT_NODE,
    _animation,
    _ArrowKeys,
    _Frames,
    _frames,
)

SURFACE_NODE = "surface"
TOOL_PATH_NODE = "tool_path"
DESIRED_PATH_NODE = "desired_path"

#: Side length [m] and thickness [m] of the slab that shows the contact surface.
SURFACE_SIZE = 0.6
SURFACE_THICKNESS = 0.004
SURFACE_OPACITY = 0.3

#: Arrow radii [m]: shaft and head (the head's length is :data:`~defic_arm.viz.animation.ARROW_HEAD_LENGTH`).
ARROW_SHAFT_RADIUS = 0.008
ARROW_HEAD_RADIUS = 0.02
#: The desired-force arrow is a wider translucent sleeve, so that the measured one shows inside it.
DESIRED_ARROW_WIDENING = 1.8
DESIRED_OPACITY = 0.35

MEASURED_COLOR = 0xD62728
DESIRED_COLOR = 0x2CA02C
SURFACE_COLOR = 0xE8C98A
TOOL_PATH_COLOR = 0xFF7F0E
DESIRED_PATH_COLOR = 0x1F77B4

#: Vertical field of view [deg] of meshcat's default camera.
CAMERA_FOV_DEG = 75.0

_Z_AXIS = np.array([0.0, 0.0, 1.0])
_Y_AXIS = np.array([0.0, 1.0, 0.0])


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
    """Draw the run's surface, translucent.

    A slab for a plane (centred under the tool's mean position), the shape itself for a sphere, a cylinder (its
    drawn length), a box or a mesh.
    """
    surface = surface_from_description(trajectory.meta["surface"])
    material = mg.MeshPhongMaterial(color=SURFACE_COLOR, opacity=SURFACE_OPACITY)
    transform = np.eye(4)
    if isinstance(surface, Plane):
        normal = surface.normal
        mean_tool = trajectory.ee_pos.mean(axis=0)
        centre = mean_tool - ((mean_tool - surface.point) @ normal) * normal  # the tool's projection on the plane
        transform[:3, :3] = pin.Quaternion.FromTwoVectors(_Z_AXIS, normal).toRotationMatrix()
        transform[:3, 3] = centre - 0.5 * SURFACE_THICKNESS * normal  # the slab lies behind the plane
        vis.set_object(mg.Box([SURFACE_SIZE, SURFACE_SIZE, SURFACE_THICKNESS]), material)
    elif isinstance(surface, Sphere):
        transform[:3, 3] = surface.center
        vis.set_object(mg.Sphere(surface.radius), material)
    elif isinstance(surface, Cylinder):
        transform[:3, :3] = pin.Quaternion.FromTwoVectors(_Y_AXIS, surface.axis).toRotationMatrix()  # along +y
        transform[:3, 3] = surface.point
        vis.set_object(mg.Cylinder(surface.length, surface.radius), material)
    elif isinstance(surface, Box):
        transform[:3, :3] = surface.rotation  # type: ignore[attr-defined]
        transform[:3, 3] = surface.center
        vis.set_object(mg.Box(surface.size.tolist()), material)
    else:
        assert isinstance(surface, Mesh)
        vis.set_object(mg.TriangularMeshGeometry(surface.vertices, surface.triangles), material)
    vis.set_transform(transform)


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
        normal = np.asarray(trajectory.normal[-1], dtype=float)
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
    if trajectory.has_surface and "surface" in trajectory.meta:
        _draw_surface(vis[SURFACE_NODE], trajectory)
    if len(trajectory) > 1:
        points = np.asarray(trajectory.ee_pos, dtype=np.float32).T  # (3, N)
        material = mg.LineBasicMaterial(color=TOOL_PATH_COLOR)
        vis[TOOL_PATH_NODE].set_object(mg.Line(mg.PointsGeometry(points), material))
        desired = trajectory.ref_pos[np.all(np.isfinite(trajectory.ref_pos), axis=1)]
        if len(desired) > 1 and np.ptp(desired, axis=0).max() > 1e-4:  # a path, not a held point
            line = mg.Line(
                mg.PointsGeometry(np.asarray(desired, dtype=np.float32).T),
                mg.LineBasicMaterial(color=DESIRED_PATH_COLOR),
            )
            vis[DESIRED_PATH_NODE].set_object(line)
    _draw_arrow(vis[MEASURED_FORCE_NODE], frames.arrows[MEASURED_FORCE_NODE], MEASURED_COLOR)
    if DESIRED_FORCE_NODE in frames.arrows:
        _draw_arrow(
            vis[DESIRED_FORCE_NODE],
            frames.arrows[DESIRED_FORCE_NODE],
            DESIRED_COLOR,
            opacity=DESIRED_OPACITY,
            widening=DESIRED_ARROW_WIDENING,
        )
    _aim_camera(vis, robot, trajectory, frames)
    if len(frames.samples) > 1:  # a single frame is a still: no clip of zero duration
        vis.set_animation(_animation(frames), play=play, repetitions=1)
