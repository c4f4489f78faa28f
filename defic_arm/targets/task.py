"""The task: what the robot should do at the contact, force and motion, and its references at the control rate.

A :class:`Task` names what a force-control user asks for; the law (:mod:`defic_arm.controllers`) makes the
robot do it. At the contact it sets up a **task frame** from the law's own (nominal) model of the surface:

- **the normal** ``n``, the outward normal of the surface under the tool, is force-controlled: the desired
  force is ``f_des(t) = f(t) n`` with ``f`` a :mod:`~defic_arm.targets.profiles` profile, and, if
  ``approach_speed`` is given, the normal motion is damped so that the free approach ends at that speed
  (DEFIC with active damping (12) along ``n``: terminal speed ``f / b_n``);
- **the tangent plane** follows a path (:mod:`~defic_arm.targets.paths`), or holds the touch point;
- **the tool's orientation** is held: ``"fixed"`` at its start, ``"normal"`` with its axis along ``-n``
  under the path point (the tool pointing into the surface), or ``"free"`` (damped only);
- **the rest of a redundant arm's motion** (its null space) is held at the start posture.

The motion part is optional (``motion=False`` gives the paper's law with ``f_des`` along the normal). The
surface's position need not be known exactly: the law's model is used for the normal and the path, the
path's clock starts when the measured normal force first reaches ``touch_threshold`` times the desired one
(the touch), and runs ``dwell`` seconds later. Nothing in the law switches at the touch: only the path's
clock starts.

:meth:`Task.reference` lays the task out for a start configuration (anchor, tangent frame, timed path,
desired orientations), once per run: the inner loop only reads its arrays.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from defic_arm.errors import ConfigError
from defic_arm.surfaces import Surface
from defic_arm.targets.force import ForceTarget
from defic_arm.targets.paths import (
    Frame,
    PathReference,
    PathSpec,
    SpeedProfile,
    anchor_frame,
    check_on_surface,
    time_path,
)
from defic_arm.targets.profiles import ForceProfile, as_profile
from defic_arm.validation import choice, flag, positive, unit_vector

ORIENTATIONS: tuple[str, ...] = ("fixed", "normal", "free")

#: Half-width [s] of the moving average that smooths the path's normals before the desired orientation (and its
#: angular velocity, a finite difference) is taken from them: a mesh's normals turn in small steps.
ORIENTATION_SMOOTHING = 0.025


@dataclass(frozen=True)
class Task:
    """What the law should make the robot do (module docstring).

    Either a **surface task** (``surface`` and ``force``: a normal force along the local normal, with the
    motion options), or a **fixed target** (``target``: a constant world force, wrench or joint torques, the
    paper's setting, with no motion).

    Attributes:
        surface: The law's model of the surface (its normal and the path); ``None`` for a fixed target.
        force: The normal force profile ``f(t)`` [N] (a number is a constant).
        target: A fixed :class:`~defic_arm.targets.force.ForceTarget` instead of a surface task.
        tip_radius: Radius [m] of the tool's tip sphere (the path is traced for its centre).
        approach_speed: Terminal speed [m/s] of the free approach along the normal, ``"auto"``
            (:func:`~defic_arm.controllers.motion.auto_approach_speed`: within the joints' velocity limits), or
            ``None``: no damping along the normal.
        path: The path in the tangent plane; ``None`` holds the touch point.
        speed: The speed profile along the path.
        heading: World direction (3,) of the path's first stroke (projected on the tangent plane).
        motion: Whether the motion subspace is controlled (tangent plane, orientation, posture).
        orientation: ``"fixed"``, ``"normal"`` or ``"free"``.
        tool_axis: The tool's axis (3,) in the contact frame for ``"normal"``; ``None``: the frame axis that
            points most nearly into the surface at the start.
        posture: Whether a redundant arm's null space is held at the start posture.
        touch_threshold: Fraction of the desired force at which the measured normal force counts as a touch.
        dwell: Time [s] in contact before the path starts.
        align_time: Time [s] over which the desired orientation turns from the start's to the task's (the
            tool's axis onto ``-n`` for ``"normal"``), as a raised cosine, from the start of the run.
    """

    surface: Surface | None = None
    force: ForceProfile | float | None = None
    target: ForceTarget | None = None
    tip_radius: float = 0.0
    approach_speed: float | str | None = None
    path: PathSpec | None = None
    speed: SpeedProfile = field(default_factory=lambda: SpeedProfile(0.05, 0.5))
    heading: np.ndarray | None = None
    motion: bool = True
    orientation: str = "fixed"
    tool_axis: np.ndarray | None = None
    posture: bool = True
    touch_threshold: float = 0.5
    dwell: float = 0.5
    align_time: float = 1.0

    def __post_init__(self) -> None:
        if (self.surface is None) == (self.target is None):
            raise ConfigError("a Task takes a surface (with a normal force) or a fixed target, exactly one of them")
        if self.surface is not None:
            if not isinstance(self.surface, Surface):
                raise ConfigError(f"task surface must be a defic_arm Surface, got {self.surface!r}")
            object.__setattr__(self, "force", as_profile(10.0 if self.force is None else self.force))
        elif self.force is not None or self.path is not None:
            raise ConfigError("a fixed target has no normal force profile nor path: give a surface for those")
        else:
            object.__setattr__(self, "motion", False)
        object.__setattr__(self, "tip_radius", positive("tip radius", self.tip_radius, allow_zero=True))
        if self.approach_speed is not None and not (
            isinstance(self.approach_speed, str) and self.approach_speed == "auto"
        ):
            object.__setattr__(self, "approach_speed", positive("approach_speed", self.approach_speed))
        if self.heading is not None:
            object.__setattr__(self, "heading", unit_vector("path heading", self.heading))
        object.__setattr__(self, "motion", flag("motion", self.motion))
        object.__setattr__(self, "orientation", choice("orientation", self.orientation, ORIENTATIONS))
        if self.tool_axis is not None:
            object.__setattr__(self, "tool_axis", unit_vector("tool_axis", self.tool_axis))
        object.__setattr__(self, "posture", flag("posture", self.posture))
        threshold = positive("touch_threshold", self.touch_threshold)
        if threshold > 1.0:
            raise ConfigError(f"touch_threshold is a fraction of the desired force in (0, 1], got {threshold!r}")
        object.__setattr__(self, "dwell", positive("dwell", self.dwell, allow_zero=True))
        object.__setattr__(self, "align_time", positive("align_time", self.align_time))
        if self.path is not None and not self.motion:
            raise ConfigError("a path needs the motion subspace controlled: motion must be true")
        # approach_speed without motion: the law still damps the normal (a damper along n only)

    @classmethod
    def fixed(cls, target: ForceTarget) -> Task:
        """The paper's setting: a constant world force, wrench or joint torques, no motion."""
        return cls(target=target)

    @property
    def is_fixed(self) -> bool:
        """Whether the task is a fixed target (no surface model)."""
        return self.target is not None

    @property
    def profile(self) -> ForceProfile:
        """The normal force profile (a surface task only)."""
        assert isinstance(self.force, ForceProfile)
        return self.force

    def nominal_force(self) -> float:
        """The force [N] the approach damping is sized with: the profile's largest value in its first second."""
        return float(np.max(self.profile.sample(np.linspace(0.0, 1.0, 101))))

    def reference(self, robot: Any, q0: np.ndarray, dt: float) -> TaskReference:
        """Lay the task out from the start configuration ``q0`` on the law's ``robot`` (its nominal model).

        Raises:
            ConfigError: A path that leaves the surface or the arm's reach, a heading along the normal.
        """
        assert self.surface is not None
        placement = robot.frame_placement(q0)
        start, rotation = placement.translation.copy(), placement.rotation.copy()
        frame = anchor_frame(self.surface, start, self.tip_radius, self.heading)
        path = None
        if self.path is not None:
            geometry = self.path.trace(self.surface, frame, self.tip_radius)
            check_on_surface(geometry, self.surface, self.tip_radius)
            base, reach = robot.reach()
            far = np.linalg.norm(geometry.points - base, axis=1)
            if far.max() > reach:
                i = int(np.argmax(far))
                raise ConfigError(
                    f"the path leaves the arm's reach: its point {np.round(geometry.points[i], 4).tolist()} m lies "
                    f"{far[i]:.3g} m from the base of {robot.model.name!r}, whose contact frame reaches {reach:.3g} m"
                )
            path = time_path(geometry, self.surface, self.speed, dt)
        position = frame.point[None, :] if path is None else np.vstack([frame.point, path.position])
        velocity = np.zeros((1, 3)) if path is None else np.vstack([np.zeros(3), path.velocity])
        normal = frame.normal[None, :] if path is None else np.vstack([frame.normal, path.normal])
        axis = self.tool_axis if self.tool_axis is not None else _pointing_axis(rotation, frame.normal)
        rotations = _desired_rotations(
            rotation, axis, _smoothed(normal, round(ORIENTATION_SMOOTHING / dt)), self.orientation
        )
        omegas = _angular_velocities(rotations, dt)
        align, align_omega = _alignment(rotation, rotations[0], self.align_time, dt)
        return TaskReference(
            frame=frame,
            path=path,
            position=position,
            velocity=velocity,
            normal=normal,
            rotation=rotations,
            angular_velocity=omegas,
            tool_axis=axis,
            q_posture=np.array(q0, dtype=float),
            dwell_ticks=round(self.dwell / dt),
            alignment=align,
            alignment_angular_velocity=align_omega,
        )

    def describe(self) -> dict[str, Any]:
        """Plain data (what a trajectory's meta stores)."""
        if self.target is not None:
            return {"target": self.target.kind, "value": self.target.value.tolist()}
        assert self.surface is not None
        return {
            "surface": self.surface.describe(),
            "force": self.profile.describe(),
            "tip_radius": self.tip_radius,
            "approach_speed": self.approach_speed,
            "path": None if self.path is None else self.path.describe() | self.speed.describe(),
            "motion": self.motion,
            "orientation": self.orientation,
            "posture": self.posture,
            "touch_threshold": self.touch_threshold,
            "dwell": self.dwell,
        }


@dataclass(frozen=True)
class TaskReference:
    """A task laid out for one start: the rows the law reads at each control tick.

    Row 0 is the hold at the touch point (before the path starts); row ``1 + j`` is the path's tick ``j``;
    the last row is held after the path ends.

    Attributes:
        frame: The tangent frame at the touch point.
        path: The timed path, or ``None``.
        position: (R, 3) tip-centre positions [m] on the offset surface.
        velocity: (R, 3) [m/s].
        normal: (R, 3) surface normals under them.
        rotation: (R, 3, 3) desired ``rotation_tool_to_world``.
        angular_velocity: (R, 3) [rad/s] of the desired orientation.
        tool_axis: (3,) the tool's axis in the contact frame.
        q_posture: (nq,) the posture held in the null space.
        dwell_ticks: Control ticks from the touch to the path's start.
        alignment: (A, 3, 3) the desired orientation at the run's first ``A`` ticks, from the start's to row 0's.
        alignment_angular_velocity: (A, 3) [rad/s].
    """

    frame: Frame
    path: PathReference | None
    position: np.ndarray
    velocity: np.ndarray
    normal: np.ndarray
    rotation: np.ndarray
    angular_velocity: np.ndarray
    tool_axis: np.ndarray
    q_posture: np.ndarray
    dwell_ticks: int
    alignment: np.ndarray
    alignment_angular_velocity: np.ndarray

    @property
    def rows(self) -> int:
        """Number of rows ``R``."""
        return len(self.position)


def _pointing_axis(rotation_tool_to_world: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """The axis of the tool frame (``+-x, +-y, +-z``, in tool coordinates) most nearly along ``-normal``."""
    inward = -rotation_tool_to_world.T @ normal  # -n in tool coordinates
    i = int(np.argmax(np.abs(inward)))
    axis = np.zeros(3)
    axis[i] = np.sign(inward[i]) or 1.0
    return axis


def _minimal_rotation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation (3, 3) that takes the unit ``a`` onto the unit ``b``."""
    return pin.Quaternion.FromTwoVectors(a, b).toRotationMatrix()


def _desired_rotations(rotation0: np.ndarray, tool_axis: np.ndarray, normals: np.ndarray, mode: str) -> np.ndarray:
    """``"fixed"``/``"free"``: the start orientation at every row; ``"normal"``: turned so the axis is along ``-n``.

    For ``"normal"`` the start orientation is turned by the smallest rotation that takes its axis onto ``-n``:
    the spin about the axis stays as it was at the start.
    """
    if mode != "normal":
        return np.repeat(rotation0[None], len(normals), axis=0)
    axis_world = rotation0 @ tool_axis
    return np.array([_minimal_rotation(axis_world, -n) @ rotation0 for n in normals])


def _smoothed(normals: np.ndarray, half: int) -> np.ndarray:
    """Unit normals (R, 3) averaged over ``2 half + 1`` rows (the ends repeated), row 0 (the hold) kept as it is."""
    if half < 1 or len(normals) < 3:
        return normals
    path = normals[1:]
    padded = np.vstack([np.repeat(path[:1], half, axis=0), path, np.repeat(path[-1:], half, axis=0)])
    kernel = np.ones(2 * half + 1) / (2 * half + 1)
    mean = np.column_stack([np.convolve(padded[:, i], kernel, mode="valid") for i in range(3)])
    mean /= np.linalg.norm(mean, axis=1)[:, None]
    return np.vstack([normals[:1], mean])


def _alignment(start: np.ndarray, goal: np.ndarray, duration: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The turn from ``start`` to ``goal`` (3, 3) over ``duration`` [s], a raised cosine in angle, at ticks of ``dt``.

    ``R(s) = exp(s log(goal start^T)) start`` with ``s = (1 - cos(pi t / T)) / 2``; no rows if they already agree.
    """
    turn = pin.log3(goal @ start.T)
    if np.linalg.norm(turn) < 1e-9:
        return np.zeros((0, 3, 3)), np.zeros((0, 3))
    t = np.arange(max(1, round(duration / dt))) * dt
    s = 0.5 * (1.0 - np.cos(np.pi * t / duration))
    sdot = 0.5 * np.pi / duration * np.sin(np.pi * t / duration)
    rotations = np.array([pin.exp3(si * turn) @ start for si in s])
    return rotations, sdot[:, None] * turn[None, :]


def _angular_velocities(rotations: np.ndarray, dt: float) -> np.ndarray:
    """``omega`` (R, 3) [rad/s] with ``R[i+1] = exp(omega_i dt) R[i]`` (world axes); zero at the first and last rows."""
    out = np.zeros((len(rotations), 3))
    for i in range(1, len(rotations) - 1):
        out[i] = pin.log3(rotations[i + 1] @ rotations[i].T) / dt
    return out


__all__ = ["ORIENTATIONS", "Task", "TaskReference"]
