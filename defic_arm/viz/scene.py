"""The scene of a run in meshcat: the robot's meshes, the contact surface, the tool's path, the arrows, the camera.

The scene shows the robot's visual meshes, the contact surface, the tool's path, and two force arrows at
the contact frame: the measured contact force ``f_ext[:, :3]`` (red) and the desired force ``f_des[:, :3]``
(a wider green arrow around it: a green rim where the two agree, a green tip where the measured force falls
short, a red tip where it overshoots). Both are the force **on the robot** (:mod:`defic_arm.conventions`)
and are drawn as pushes on the tool: the arrow's tip is at the contact frame's origin ``ee_pos``, its tail
behind the surface, pointing along the surface's outward normal while the tool presses. The arrows are flat
colours drawn over everything else, so that neither the tool nor the surface ever hides them; their scale
and the camera are chosen by :mod:`defic_arm.viz.framing`. :func:`draw_scene` returns a :class:`SceneKey`,
what the page's legend (:mod:`defic_arm.viz.overlay`) says about the scene.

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

meshcat's world axes (``/Axes``, whose red and green lines would read as forces) are hidden; the control
panel's "Axes" box shows them again.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin

from defic_arm.errors import RobotLoadError
from defic_arm.robot import Robot
from defic_arm.surfaces import Box, Cylinder, Mesh, Plane, Sphere, Surface, surface_from_description
from defic_arm.trajectory import Trajectory
from defic_arm.viz.animation import (
    DESIRED_FORCE_NODE,
    MEASURED_FORCE_NODE,
    ROBOT_NODE,
    _animation,
    _ArrowKeys,
    _Frames,
    _frames,
)
from defic_arm.viz.framing import Camera, fit_camera, points, robot_base, surface_extent, view_direction

SURFACE_NODE = "surface"
TOOL_PATH_NODE = "tool_path"
DESIRED_PATH_NODE = "desired_path"

#: Thickness [m] and opacity of the surface; a plane is drawn as a square slab of side
#: :data:`SURFACE_SIZE_RATIO` times the scene's radius, at least :data:`SURFACE_MIN_SIZE`.
SURFACE_THICKNESS = 0.004
SURFACE_OPACITY = 0.35
SURFACE_SIZE_RATIO = 1.2
SURFACE_MIN_SIZE = 0.3

#: Arrow radii as shares of the reference force's arrow length: shaft and head.
ARROW_SHAFT_RATIO = 0.035
ARROW_HEAD_RADIUS_RATIO = 0.09
#: The desired-force arrow is wider, so that the measured one shows inside it.
DESIRED_ARROW_WIDENING = 1.8
#: Draw order of the arrows: after everything else (the desired one first, the measured one over it).
DESIRED_RENDER_ORDER = 10
MEASURED_RENDER_ORDER = 11

MEASURED_COLOR = 0xD62728
DESIRED_COLOR = 0x2CA02C
SURFACE_COLOR = 0xE8C98A
TOOL_PATH_COLOR = 0xFF7F0E
DESIRED_PATH_COLOR = 0x1F77B4

_Z_AXIS = np.array([0.0, 0.0, 1.0])
_Y_AXIS = np.array([0.0, 1.0, 0.0])


@dataclass(frozen=True)
class SceneKey:
    """What a drawn scene shows, for its legend.

    Attributes:
        force_scale: Arrow length per newton [m/N].
        capped_force: The force [N] above which arrows stop growing.
        desired_force: Whether the desired-force arrow is drawn.
        surface: The surface's kind (``"plane"``, ...), or ``None``.
        desired_path: Whether the desired path is drawn.
        camera: Where the camera looks from.
    """

    force_scale: float
    capped_force: float
    desired_force: bool
    surface: str | None
    desired_path: bool
    camera: Camera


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


class _OrderedMesh(mg.Mesh):
    """A mesh drawn at its ``renderOrder`` (three.js reads it from the object; meshcat's properties cannot set it)."""

    def __init__(self, geometry: mg.Geometry, material: mg.Material, render_order: int) -> None:
        super().__init__(geometry, material)
        self.render_order = render_order

    def lower(self) -> dict:
        """The object as meshcat sends it, with ``renderOrder``."""
        data = super().lower()
        data["object"]["renderOrder"] = self.render_order
        return data


def _overlay_material(color: int) -> mg.MeshBasicMaterial:
    """A flat colour drawn over everything (no depth test), after the opaque and translucent objects."""
    return mg.MeshBasicMaterial(color=color, transparent=True, opacity=1.0, depthTest=False, depthWrite=False)


def _draw_arrow(
    vis: meshcat.Visualizer, arrow: _ArrowKeys, color: int, *, radius: float, render_order: int, widening: float = 1.0
) -> None:
    """Draw an arrow at its first frame: a unit shaft scaled along +y and a cone on top.

    ``radius`` [m] is the shaft's; the head's is :data:`ARROW_HEAD_RADIUS_RATIO` / :data:`ARROW_SHAFT_RATIO`
    times it.
    """
    material = _overlay_material(color)
    head_radius = radius * ARROW_HEAD_RADIUS_RATIO / ARROW_SHAFT_RATIO
    shaft_geometry = _BaseAtOrigin(1.0, widening * radius)
    head_geometry = _BaseAtOrigin(arrow.head_length, radiusTop=0.0, radiusBottom=widening * head_radius)
    vis["shaft"].set_object(_OrderedMesh(shaft_geometry, material, render_order))
    vis["head"].set_object(_OrderedMesh(head_geometry, material, render_order))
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


def _draw_surface(vis: meshcat.Visualizer, surface: Surface, trajectory: Trajectory, slab_size: float) -> None:
    """Draw the run's surface, translucent.

    A square slab of side ``slab_size`` [m] for a plane (centred under the tool's mean position), the shape
    itself for a sphere, a cylinder (its drawn length), a box or a mesh.
    """
    material = mg.MeshPhongMaterial(color=SURFACE_COLOR, opacity=SURFACE_OPACITY, depthWrite=False)
    transform = np.eye(4)
    if isinstance(surface, Plane):
        normal = surface.normal
        mean_tool = trajectory.ee_pos.mean(axis=0)
        centre = mean_tool - ((mean_tool - surface.point) @ normal) * normal  # the tool's projection on the plane
        transform[:3, :3] = pin.Quaternion.FromTwoVectors(_Z_AXIS, normal).toRotationMatrix()
        transform[:3, 3] = centre - 0.5 * SURFACE_THICKNESS * normal  # the slab lies behind the plane
        vis.set_object(mg.Box([slab_size, slab_size, SURFACE_THICKNESS]), material)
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


def _contact(trajectory: Trajectory) -> tuple[np.ndarray, np.ndarray | None]:
    """Where the tool presses (the mean over the samples in contact) and the mean normal there (or ``None``)."""
    if not trajectory.has_surface:
        return np.asarray(trajectory.ee_pos[-1], dtype=float), None
    touching = trajectory.f_normal > 0
    if not touching.any():
        touching = np.zeros(len(trajectory), dtype=bool)
        touching[-1] = True
    normal = np.asarray(trajectory.normal[touching], dtype=float).mean(axis=0)
    if np.linalg.norm(normal) < 1e-6:
        normal = np.asarray(trajectory.normal[-1], dtype=float)
    return np.asarray(trajectory.ee_pos[touching], dtype=float).mean(axis=0), normal / np.linalg.norm(normal)


def _aim_camera(
    vis: meshcat.Visualizer, robot: Robot, trajectory: Trajectory, frames: _Frames, surface: Surface | None
) -> Camera:
    """Frame the robot, the surface about the contact, the tool's path and the arrows (see :mod:`~.framing`).

    meshcat 0.3's camera always looks at (and orbits about) the world origin: moving ``/Cameras/default``
    moves the camera but not the point it looks at. So the scene (``/meshcat``, with the grid and the axes)
    is shifted to put the camera's target at the origin, and the camera is placed at its offset.
    """
    contact, normal = _contact(trajectory)
    extent = frames.extent
    for arrow in frames.arrows.values():  # the arrows' tails, however long they grow
        extent = extent + points(arrow.transform_arrow_to_world[:, :3, 3])
    if surface is not None:
        extent = extent + surface_extent(surface, contact, frames.extent.radius)
    base = robot_base(robot.model, trajectory.q[frames.samples[0]])
    camera = fit_camera(extent, view_direction(contact, normal, base))
    transform_run_to_scene = np.eye(4)
    transform_run_to_scene[:3, 3] = -camera.target
    for node in ("/meshcat", "/Grid", "/Axes"):
        vis[node].set_transform(transform_run_to_scene)
    vis["/Axes"].set_property("visible", False)
    # The camera's parent node is turned +90 deg about x to three.js's y-up axes: world (x, y, z) is (x, z, -y).
    offset = camera.offset
    camera_node = vis["/Cameras/default/rotated/<object>"]
    camera_node.set_property("position", [float(offset[0]), float(offset[2]), float(-offset[1])])
    camera_node.set_property("fov", float(camera.fov_deg))
    return camera


def draw_scene(
    vis: meshcat.Visualizer,
    robot: Robot,
    trajectory: Trajectory,
    *,
    fps: float = 30,
    force_scale: float | None = None,
    play: bool = True,
) -> SceneKey:
    """Draw a run into a meshcat visualizer (live or offline) and set its animation; return its legend's facts.

    Args:
        vis: The visualizer, at its root path.
        robot: The robot of the run.
        trajectory: The run's log.
        fps: Frames per second of the animation.
        force_scale: Arrow length per unit force [m/N]; ``None`` picks one for the scene's size
            (:func:`~defic_arm.viz.framing.auto_force_scale`).
        play: Start the animation as soon as the scene is shown.

    Raises:
        ConfigError: Bad parameters, or a trajectory that does not fit the robot.
        RobotLoadError: The robot's meshes cannot be loaded or drawn.

    """
    return _draw(vis, robot, trajectory, _frames(robot, trajectory, fps, force_scale), play=play)


def _draw(vis: meshcat.Visualizer, robot: Robot, trajectory: Trajectory, frames: _Frames, *, play: bool) -> SceneKey:
    _load_robot_meshes(vis, robot, trajectory.q[frames.samples[0]])
    surface = None
    if trajectory.has_surface and "surface" in trajectory.meta:
        surface = surface_from_description(trajectory.meta["surface"])
        slab = max(SURFACE_MIN_SIZE, SURFACE_SIZE_RATIO * frames.extent.radius)
        _draw_surface(vis[SURFACE_NODE], surface, trajectory, slab)
    desired_path = False
    if len(trajectory) > 1:
        points_world = np.asarray(trajectory.ee_pos, dtype=np.float32).T  # (3, N)
        material = mg.LineBasicMaterial(color=TOOL_PATH_COLOR)
        vis[TOOL_PATH_NODE].set_object(mg.Line(mg.PointsGeometry(points_world), material))
        desired = trajectory.ref_pos[np.all(np.isfinite(trajectory.ref_pos), axis=1)]
        if len(desired) > 1 and np.ptp(desired, axis=0).max() > 1e-4:  # a path, not a held point
            line = mg.Line(
                mg.PointsGeometry(np.asarray(desired, dtype=np.float32).T),
                mg.LineBasicMaterial(color=DESIRED_PATH_COLOR),
            )
            vis[DESIRED_PATH_NODE].set_object(line)
            desired_path = True
    radius = max(ARROW_SHAFT_RATIO * frames.arrow_length, 1e-4)
    if DESIRED_FORCE_NODE in frames.arrows:
        _draw_arrow(
            vis[DESIRED_FORCE_NODE],
            frames.arrows[DESIRED_FORCE_NODE],
            DESIRED_COLOR,
            radius=radius,
            render_order=DESIRED_RENDER_ORDER,
            widening=DESIRED_ARROW_WIDENING,
        )
    _draw_arrow(
        vis[MEASURED_FORCE_NODE],
        frames.arrows[MEASURED_FORCE_NODE],
        MEASURED_COLOR,
        radius=radius,
        render_order=MEASURED_RENDER_ORDER,
    )
    camera = _aim_camera(vis, robot, trajectory, frames, surface)
    if len(frames.samples) > 1:  # a single frame is a still: no clip of zero duration
        vis.set_animation(_animation(frames), play=play, repetitions=1)
    return SceneKey(
        force_scale=frames.force_scale,
        capped_force=frames.capped_force,
        desired_force=DESIRED_FORCE_NODE in frames.arrows,
        surface=None if surface is None else surface.kind,
        desired_path=desired_path,
        camera=camera,
    )
