"""The run's motion: which sample each frame shows, where the robot and the force arrows are, and the keyframes.

Pinocchio's ``MeshcatVisualizer`` has no animation export, so the animation is built here from the geometry
placements (``pin.forwardKinematics`` + ``pin.updateGeometryPlacements``) at the run's samples resampled to
``fps``. The animated nodes are the robot's visual geometry objects and the two force arrows; their paths are
defined here and listed, with the rest of the scene, in :mod:`defic_arm.viz.scene`. The arrows' scale and
the camera are chosen in :mod:`defic_arm.viz.framing`.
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
from defic_arm.viz.framing import ARROW_CAP, Extent, auto_force_scale, geometry_extent, points, reference_force
from defic_arm.viz.recorder import _offline_visualizer

#: Root of the robot's nodes; its visual geometry objects live under ``<ROBOT_NODE>/visuals``.
ROBOT_NODE = "robot"
MEASURED_FORCE_NODE = "forces/measured"
DESIRED_FORCE_NODE = "forces/desired"

#: An arrow's head length, as a share of the reference force's arrow (the head shrinks on shorter arrows).
ARROW_HEAD_RATIO = 0.25
#: Shortest head [m], so that a zero force scale still draws valid (vanishing) arrows.
_MIN_HEAD_LENGTH = 1e-4

_Y_AXIS = np.array([0.0, 1.0, 0.0])


@dataclass(frozen=True)
class _ArrowKeys:
    """One force arrow at every animation frame (F frames)."""

    transform_arrow_to_world: np.ndarray  # (F, 4, 4), the arrow's +y axis along the force
    shaft_length: np.ndarray  # (F,) [m]
    head_scale: np.ndarray  # (F,) in [0, 1]: arrows shorter than the head shrink, width included
    head_length: float  # [m] of a full head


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


def _arrow_keys(
    tip_world: np.ndarray,
    force_world: np.ndarray,
    force_scale: float,
    *,
    head_length: float,
    max_length: float = np.inf,
) -> _ArrowKeys:
    """Arrow poses and lengths for forces (F, 3) [N] whose tips are at the points (F, 3) [m].

    The arrow ends at the point it acts on, as a push drawn on a free-body diagram: a contact force on the
    robot starts behind the surface and ends at the tool, instead of disappearing into the robot's links.
    Its length is ``force_scale`` times the force, at most ``max_length`` [m].
    """
    lengths = np.minimum(np.linalg.norm(force_world, axis=1) * force_scale, max_length)  # (F,) [m]
    transforms = np.tile(np.eye(4), (len(lengths), 1, 1))
    rotation = np.eye(3)
    for i, (length, force) in enumerate(zip(lengths, force_world, strict=True)):
        if length > 1e-9:  # a zero force keeps the previous direction: the arrow just shrinks to nothing
            rotation = _rotation_y_to(force / np.linalg.norm(force))
        transforms[i, :3, :3] = rotation
        transforms[i, :3, 3] = tip_world[i] - length * rotation[:, 1]
    head = np.minimum(lengths, head_length)
    return _ArrowKeys(transforms, lengths - head, head / head_length, head_length)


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
    force_scale: float  # [m/N] arrow length per newton
    reference_force: float  # [N] the force the scale was chosen for
    max_arrow_length: float  # [m] no arrow is longer (ARROW_CAP times the reference force's arrow)
    extent: Extent  # the robot at every frame and the tool's path

    @property
    def arrow_length(self) -> float:
        """Length [m] of the reference force's arrow: the arrows' width follows it."""
        return self.force_scale * self.reference_force

    @property
    def capped_force(self) -> float:
        """The force [N] above which arrows stop growing."""
        return self.max_arrow_length / self.force_scale if self.force_scale > 0 else np.inf


def _frames(robot: Robot, trajectory: Trajectory, fps: float, force_scale: float | None) -> _Frames:
    """Validate the inputs and compute every frame's placements and arrows (``force_scale=None``: automatic)."""
    fps = positive("fps", fps)
    if force_scale is not None:
        force_scale = positive("force_scale", force_scale, allow_zero=True)
    _check_inputs(robot, trajectory)
    samples = frame_samples(trajectory.t, fps)
    visual_model = robot.visual_model
    placements = _geometry_placements(robot, visual_model, trajectory.q[samples])
    extent = geometry_extent(visual_model, placements) + points(trajectory.ee_pos)
    f_des = np.asarray(trajectory.f_des, dtype=float)
    force = reference_force(f_des, trajectory.f_ext)
    scale = auto_force_scale(extent.radius, force) if force_scale is None else force_scale
    reference_length = scale * force
    head_length = max(ARROW_HEAD_RATIO * reference_length, _MIN_HEAD_LENGTH)
    max_length = ARROW_CAP * reference_length if reference_length > 0 else np.inf
    anchors = trajectory.ee_pos[samples]
    keys = {"head_length": head_length, "max_length": max_length}
    arrows = {MEASURED_FORCE_NODE: _arrow_keys(anchors, trajectory.f_ext[samples, :3], scale, **keys)}
    if np.linalg.norm(f_des[samples, :3], axis=1).max() > 0:
        arrows[DESIRED_FORCE_NODE] = _arrow_keys(anchors, f_des[samples, :3], scale, **keys)
    return _Frames(
        fps=fps,
        samples=samples,
        geometry_nodes=tuple(_geometry_node(obj.name) for obj in visual_model.geometryObjects),
        placements=placements,
        arrows=arrows,
        force_scale=scale,
        reference_force=force,
        max_arrow_length=max_length,
        extent=extent,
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


def build_animation(
    robot: Robot, trajectory: Trajectory, *, fps: float = 30, force_scale: float | None = None
) -> Animation:
    """Build the meshcat animation of a run: robot geometry and force arrows, one keyframe per frame.

    Frame ``i`` shows the sample at or just before ``t[0] + i / fps`` (see :func:`frame_samples`), played
    in real time (meshcat's ``timeScale`` control slows it down). The tracks set the pose of every visual
    geometry object (``robot/visuals/<name>``) and the pose and length of the force arrows; the static parts
    of the scene (meshes, surface, path, camera) are drawn by :func:`~defic_arm.viz.scene.draw_scene`.

    Args:
        robot: The robot of the run (its ``nq`` must match ``trajectory.q``).
        trajectory: The run's log.
        fps: Frames per second of the animation.
        force_scale: Arrow length per unit force [m/N]; ``None`` picks one for the scene's size
            (:func:`~defic_arm.viz.framing.auto_force_scale`). Arrows stop growing at
            :data:`~defic_arm.viz.framing.ARROW_CAP` times the reference force's arrow.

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
