"""The run's motion: which sample each frame shows, where the robot and the force arrows are, and the keyframes.

Pinocchio's ``MeshcatVisualizer`` has no animation export, so the animation is built here from the geometry
placements (``pin.forwardKinematics`` + ``pin.updateGeometryPlacements``) at the run's samples resampled to
``fps``. The animated nodes are the robot's visual geometry objects and the two force arrows; their paths are
defined here and listed, with the rest of the scene, in :mod:`defic_arm.viz.scene`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from meshcat.animation import Animation

from defic_arm.errors import ConfigError
from defic_arm.robot import Robot
from defic_arm.trajectory import Trajectory
from defic_arm.validation import positive
from defic_arm.viz.recorder import _offline_visualizer

#: Root of the robot's nodes; its visual geometry objects live under ``<ROBOT_NODE>/visuals``.
ROBOT_NODE = "robot"
MEASURED_FORCE_NODE = "forces/measured"
DESIRED_FORCE_NODE = "forces/desired"

#: Length [m] of an arrow's head (the head shrinks on shorter arrows); the radii are in :mod:`~defic_arm.viz.scene`.
ARROW_HEAD_LENGTH = 0.045

_Y_AXIS = np.array([0.0, 1.0, 0.0])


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
    f_des = np.asarray(trajectory.f_des, dtype=float)[samples, :3]
    if np.linalg.norm(f_des, axis=1).max() > 0:
        arrows[DESIRED_FORCE_NODE] = _arrow_keys(anchors, f_des, force_scale)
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
    of the scene (meshes, surface, path, camera) are drawn by :func:`~defic_arm.viz.scene.draw_scene`.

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
