"""Robot models: loading from example-robot-data or a URDF, locked joints, the contact frame, dynamics terms.

A :class:`Robot` wraps one Pinocchio ``Model`` and its own ``Data``. The controller's nominal model and the
simulated plant are two separate :class:`Robot` objects (see :meth:`Robot.copy` and :meth:`Robot.scaled`),
so that a mismatch between them can be set up.

Frames and units: every Jacobian and velocity here is expressed in the world-aligned frame at the contact
frame's origin (``pin.LOCAL_WORLD_ALIGNED``), linear part first: a twist is ``[v (m/s), omega (rad/s)]`` and
a wrench ``[force (N), torque (N m)]``. The sign of the contact wrench is fixed in :mod:`defic_arm.conventions`.
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache, cached_property
from pathlib import Path

import numpy as np
import pinocchio as pin

from defic_arm.errors import ConfigError, RobotLoadError, UnknownFrameError, UnknownRobotError, suggest
from defic_arm.validation import finite_vector, positive

#: Joints whose name matches this pattern are locked by ``locked_joints="auto"``: grippers and fingers, the
#: joints of a hand's digits (``thumb``, ``index``, ``middle``, ``ring``, ``little``, ``pinky`` followed by a
#: number or a joint word: ``hand_index_flex_1_joint``, ``Right_middle_q1``, ``RThumb1``; not ``middle_lumbar_Z``),
#: and the wheels and casters of a mobile base.
AUTO_LOCK_PATTERN = re.compile(
    r"finger|gripper|jaw|wheel|caster"
    r"|(?:^|_|(?<=[LR]))(?:thumb|index|middle|ring|little|pinky|mrl)(?:_?\d|_q\d|_abd|_flex|_virtual|_joint)",
    re.IGNORECASE,
)

#: Frame names that the default contact-frame rule prefers, in this order of preference: regular expressions
#: searched in the lower-cased name (``gripper$``: a name that ends with it, Baxter's ``right_gripper``).
TOOL_FRAME_HINTS = ("tcp", "tool", "end_effector", "ee", "eef", "tip", "gripper$", "hand")

#: Frames of a hand's fingers and digits, which the default contact-frame rule passes over when the deepest
#: joint also carries another frame (the palm, the wrist, the gripper's end point).
DIGIT_FRAME_PATTERN = re.compile(r"finger|(?:^|_|(?<=[LR]))(?:thumb|index|middle|ring|little|pinky)(?:_|\d|$)", re.I)

WORLD_ALIGNED = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class RobotSource:
    """Where a robot came from: enough to load it again (for the viewer or a saved trajectory).

    Attributes:
        name: The example-robot-data name, or ``""`` for a URDF path.
        urdf: Absolute path of the URDF file.
        package_dirs: Folders in which ``package://`` mesh URIs are resolved.
        srdf: Absolute path of the SRDF with the reference posture, or ``""``.
        ref_posture: Name of the SRDF group state used as reference posture.
        has_rotor_parameters: Whether the SRDF carries rotor inertias to read.
        floating_base: Whether example-robot-data gives the robot a free-flyer root joint (legged robots,
            humanoids, drones, mobile bases, some desk arms); defic_arm welds that base to the world.
    """

    name: str
    urdf: str
    package_dirs: tuple[str, ...]
    srdf: str = ""
    ref_posture: str = ""
    has_rotor_parameters: bool = False
    floating_base: bool = False


@cache
def crba_fills_both_triangles() -> bool:
    """Whether this Pinocchio build's ``pin.crba`` returns a full symmetric matrix (pin 4.1's binding does).

    The C++ algorithm fills the upper triangle only; some Python bindings copy it to the lower one. Checked
    once, on a small model, the first time it is asked.
    """
    model = pin.buildSampleModelManipulator()
    data = model.createData()
    q = np.linspace(-1.0, 1.0, model.nq)  # a fixed, generic configuration: no draw from Pinocchio's RNG
    M = pin.crba(model, data, q)
    return bool(np.array_equal(M, M.T))


_PRISMATIC = frozenset({"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"})


def is_prismatic(joint: pin.JointModel) -> bool:
    """Whether a joint is a prismatic one (planar joints, also named ``JointModelP...``, are not)."""
    return joint.shortname() in _PRISMATIC


def symmetric_crba(M: np.ndarray) -> np.ndarray:
    """``M`` as ``pin.crba`` returned it, with both triangles filled (a copy only when the binding did not)."""
    return M if crba_fills_both_triangles() else np.triu(M) + np.triu(M, 1).T


def example_robot_names() -> list[str]:
    """Return the sorted robot names that example-robot-data's loaders know."""
    from example_robot_data.robots_loader import ROBOTS

    return sorted(ROBOTS)


def resolve_source(name_or_urdf: str | os.PathLike[str], package_dirs: Sequence[str] = ()) -> RobotSource:
    """Resolve an example-robot-data name or a URDF path to a :class:`RobotSource`.

    ``package://`` mesh URIs of a URDF given by path are looked up in ``package_dirs``, then in the folders of
    the ``ROS_PACKAGE_PATH`` environment variable (the ROS convention), then beside the URDF.

    Raises:
        UnknownRobotError: ``name_or_urdf`` is neither a known robot name nor a path ending in ``.urdf``.
        RobotLoadError: The URDF file does not exist.
    """
    text = os.fspath(name_or_urdf)
    if text.lower().endswith(".urdf") or os.sep in text:
        path = Path(text).expanduser().resolve()
        if not path.is_file():
            raise RobotLoadError(f"URDF file not found: {str(path)!r}")
        ros = [d for d in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if d]
        dirs = tuple(str(Path(d).expanduser().resolve()) for d in (*package_dirs, *ros))
        return RobotSource(name="", urdf=str(path), package_dirs=(*dirs, str(path.parent), str(path.parent.parent)))
    from example_robot_data.robots_loader import ROBOTS, getModelPath

    if text not in ROBOTS:
        raise UnknownRobotError(
            f"unknown robot {text!r}{suggest(text, ROBOTS)}; valid names: {', '.join(sorted(ROBOTS))}, "
            "or a path to a .urdf file"
        )
    loader = ROBOTS[text]
    if not loader.urdf_filename:
        raise RobotLoadError(f"robot {text!r} is described by an SDF file, which defic_arm does not load")
    rel = os.path.join(loader.path, loader.urdf_subpath, loader.urdf_filename)
    model_dir = getModelPath(rel)
    srdf = os.path.join(model_dir, loader.path, loader.srdf_subpath, loader.srdf_filename)
    return RobotSource(
        name=text,
        urdf=os.path.join(model_dir, rel),
        package_dirs=(os.path.normpath(os.path.join(model_dir, "../..")), model_dir),
        srdf=srdf if loader.srdf_filename else "",
        ref_posture=loader.ref_posture,
        has_rotor_parameters=loader.has_rotor_parameters,
        floating_base=bool(loader.free_flyer),
    )


def _build_full_model(source: RobotSource) -> pin.Model:
    try:
        model = pin.buildModelFromUrdf(source.urdf)
    except (RuntimeError, ValueError) as err:
        raise RobotLoadError(f"malformed URDF {source.urdf!r}: {err}") from err
    _rename_clashing_joints(model)
    return model


def _rename_clashing_joints(model: pin.Model) -> None:
    """Rename a joint that has a link's name to ``<name>_joint`` (SO-100's ``gripper``).

    Pinocchio cannot lock such a joint (``buildReducedModel`` finds two frames of that name).
    """
    bodies = {f.name for f in model.frames if f.type == pin.FrameType.BODY}
    for j in range(1, model.njoints):
        name = model.names[j]
        if name in bodies:
            for f in model.frames:
                if f.type == pin.FrameType.JOINT and f.name == name:
                    f.name = f"{name}_joint"
            model.names[j] = f"{name}_joint"


def _reference_configuration(model: pin.Model, source: RobotSource) -> np.ndarray:
    if source.srdf and os.path.isfile(source.srdf):
        from example_robot_data.robots_loader import readParamsFromSrdf

        try:
            return np.array(
                readParamsFromSrdf(model, source.srdf, False, source.has_rotor_parameters, source.ref_posture)
            )
        except (RuntimeError, ValueError):
            pass  # an SRDF without that group state: fall back to the neutral configuration
    return pin.neutral(model)


def _joint_ids(model: pin.Model, names: Sequence[str]) -> list[int]:
    valid = [n for n in model.names[1:]]
    ids = []
    for n in names:
        if not model.existJointName(n):
            raise UnknownFrameError(f"unknown joint {n!r}{suggest(n, valid)}; joints: {', '.join(valid)}")
        ids.append(model.getJointId(n))
    return ids


def _auto_locked(model: pin.Model) -> list[str]:
    """Joints matching :data:`AUTO_LOCK_PATTERN`, unless that is every joint (a robot named "finger")."""
    names = [n for n in model.names[1:] if AUTO_LOCK_PATTERN.search(n)]
    return [] if len(names) == model.njoints - 1 else names


def default_contact_frame(model: pin.Model) -> str:
    """Name the frame the package uses as tool/contact frame when none is given.

    The rule: take the frames attached to the deepest joint of the tree (most joints between it and the root;
    the last such joint in the model's order), body and operational frames before joint frames; among them
    pass over the frames of fingers (:data:`DIGIT_FRAME_PATTERN`) unless nothing else is left; among the rest
    prefer a name matching one of :data:`TOOL_FRAME_HINTS` (in that order), else the frame farthest from that
    joint. This skips frames like Baxter's ``sonar_ring`` that close the model's frame list but hang off the
    torso, and a finger tip of a hand whose digits are locked (TIAGo's, Baxter's gripper).
    """
    depth = [0] * model.njoints
    for j in range(1, model.njoints):
        depth[j] = depth[model.parents[j]] + 1
    deepest = max(range(model.njoints), key=lambda j: (depth[j], j))
    attached = [f for f in model.frames if f.parentJoint == deepest and f.name != "universe"]
    bodies = [f for f in attached if f.type in (pin.FrameType.BODY, pin.FrameType.OP_FRAME)]
    candidates = bodies or attached
    if not candidates:
        raise RobotLoadError("the model has no frame to use as contact frame")
    candidates = [f for f in candidates if not DIGIT_FRAME_PATTERN.search(f.name)] or candidates
    for hint in TOOL_FRAME_HINTS:
        hits = [f for f in candidates if re.search(hint, f.name.lower())]
        if hits:
            return max(hits, key=lambda f: np.linalg.norm(f.placement.translation)).name
    return max(candidates, key=lambda f: np.linalg.norm(f.placement.translation)).name


class Robot:
    """A fixed-base manipulator: a Pinocchio model, its data, and a contact (sensor/tool) frame.

    Build one with :meth:`Robot.load` (an example-robot-data name or a URDF path). The dynamics methods
    return fresh arrays and are meant for analysis and tests; the controllers and the simulator read
    ``model`` and ``data`` directly in their inner loops.

    Attributes:
        model: The Pinocchio model (locked joints removed).
        data: The model's data, owned by this object alone.
        frame_name: Name of the contact frame.
        frame_id: Its index in ``model.frames``.
        q_ref: Reference configuration (nq,): the SRDF posture, or neutral.
        source: Where the model came from, to load it again.
        locked_joints: Names of the joints removed from the full URDF model.
    """

    def __init__(
        self,
        model: pin.Model,
        frame: str,
        *,
        q_ref: np.ndarray | None = None,
        source: RobotSource | None = None,
        locked_joints: tuple[str, ...] = (),
        q_locked: np.ndarray | None = None,
    ) -> None:
        if not model.existFrame(frame):
            names = [f.name for f in model.frames]
            raise UnknownFrameError(f"unknown frame {frame!r}{suggest(frame, names)}; frames: {', '.join(names)}")
        if model.nv == 0:
            raise RobotLoadError("the model has no actuated joint left")
        self.model = model
        self.data = model.createData()
        self.frame_name = frame
        self.frame_id = model.getFrameId(frame)
        self.q_ref = pin.neutral(model) if q_ref is None else np.array(q_ref, dtype=float)
        self.source = source
        self.locked_joints = tuple(locked_joints)
        self._q_locked = q_locked

    # ------------------------------------------------------------------ construction
    @classmethod
    def load(
        cls,
        name_or_urdf: str | os.PathLike[str],
        *,
        frame: str | None = None,
        locked_joints: Sequence[str] | str = "auto",
        package_dirs: Sequence[str] = (),
    ) -> Robot:
        """Load a fixed-base manipulator by example-robot-data name or URDF path.

        Args:
            name_or_urdf: A name of :func:`example_robot_names` (``"panda"``) or a path to a ``.urdf``.
            frame: Contact frame; ``None`` applies :func:`default_contact_frame`.
            locked_joints: Joint names to lock at the reference posture, or ``"auto"`` to lock those whose
                name matches :data:`AUTO_LOCK_PATTERN` (fingers, grippers), unless that would lock every joint.
            package_dirs: Folders where a URDF's ``package://`` meshes are found (:func:`resolve_source`).

        Raises:
            UnknownRobotError: Unknown name (close matches are suggested).
            RobotLoadError: Missing or malformed URDF, or nothing left to actuate.
            UnknownFrameError: Unknown frame or joint (the valid ones are listed).
        """
        if frame is not None and not isinstance(frame, str):
            raise ConfigError(f"frame must be a frame name, got {frame!r}")
        if not isinstance(locked_joints, str) and not (
            isinstance(locked_joints, (list, tuple)) and all(isinstance(n, str) for n in locked_joints)
        ):
            raise ConfigError(f'locked_joints must be "auto" or a list of joint names, got {locked_joints!r}')
        if name_or_urdf is None or not isinstance(name_or_urdf, (str, os.PathLike)):
            raise ConfigError(f"a robot is an example-robot-data name or a URDF path, got {name_or_urdf!r}")
        source = resolve_source(name_or_urdf, package_dirs)
        full = _build_full_model(source)
        q_full = _reference_configuration(full, source)
        names = _auto_locked(full) if locked_joints == "auto" else list(locked_joints)
        if isinstance(locked_joints, str) and locked_joints != "auto":
            names = [locked_joints]
        ids = _joint_ids(full, names)
        try:
            model = pin.buildReducedModel(full, ids, q_full) if ids else full
        except (RuntimeError, ValueError) as err:
            raise RobotLoadError(f"cannot lock joints {names} of {source.urdf!r}: {err}") from err
        q_ref = wrap_into_limits(model, _reduce_configuration(full, model, q_full))
        model.name = source.name or Path(source.urdf).stem
        return cls(
            model,
            frame or default_contact_frame(model),
            q_ref=q_ref,
            source=source,
            locked_joints=tuple(names),
            q_locked=q_full,
        )

    def copy(self) -> Robot:
        """Return an independent robot (own model and data): the usual way to make a nominal model."""
        return Robot(
            pin.Model(self.model),
            self.frame_name,
            q_ref=self.q_ref.copy(),
            source=self.source,
            locked_joints=self.locked_joints,
            q_locked=self._q_locked,
        )

    def scaled(self, mass_scale: float) -> Robot:
        """Return a copy whose every link mass and rotational inertia is multiplied by ``mass_scale``."""
        mass_scale = positive("mass_scale", mass_scale)
        other = self.copy()
        for i in range(1, other.model.njoints):
            inertia = other.model.inertias[i]
            other.model.inertias[i] = pin.Inertia(
                mass_scale * inertia.mass, inertia.lever.copy(), mass_scale * inertia.inertia
            )
        other.data = other.model.createData()
        return other

    def with_payload(self, mass: float, com: np.ndarray | None = None) -> Robot:
        """Return a copy carrying a point mass ``mass`` [kg] at ``com`` (3,) [m] in the contact frame.

        The mass is added to the body of the contact frame's parent joint; its rotational inertia about its own
        centre is zero (a point payload).
        """
        mass = positive("payload mass", mass, allow_zero=True)
        com = np.zeros(3) if com is None else finite_vector("payload com", com, 3)
        other = self.copy()
        frame = other.model.frames[other.frame_id]
        point = pin.Inertia(float(mass), com, np.zeros((3, 3)))
        joint = frame.parentJoint
        other.model.inertias[joint] = other.model.inertias[joint] + frame.placement.act(point)
        other.data = other.model.createData()
        return other

    # ------------------------------------------------------------------ geometry (for the viewer)
    @cached_property
    def visual_model(self) -> pin.GeometryModel:
        """The visual geometry of the reduced model (loaded on first use; needs the URDF's meshes)."""
        if self.source is None:
            raise RobotLoadError("this robot was built from a bare model: it has no visual geometry")
        full = _build_full_model(self.source)
        try:
            geom = pin.buildGeomFromUrdf(
                full, self.source.urdf, pin.GeometryType.VISUAL, package_dirs=list(self.source.package_dirs)
            )
        except (RuntimeError, ValueError) as err:
            raise RobotLoadError(
                f"cannot load the meshes of {self.source.urdf!r}: {err} Searched: "
                f"{', '.join(self.source.package_dirs) or 'no folder'}; give the folder holding the package with "
                "--package-dir, robot.package_dirs or ROS_PACKAGE_PATH"
            ) from err
        if not self.locked_joints:
            return geom
        ids = _joint_ids(full, self.locked_joints)
        q_full = self._q_locked if self._q_locked is not None else pin.neutral(full)
        try:
            _, geoms = pin.buildReducedModel(full, [geom], ids, q_full)
        except (RuntimeError, ValueError) as err:
            raise RobotLoadError(
                f"cannot lock joints {list(self.locked_joints)} in the meshes of {self.source.urdf!r}: {err}"
            ) from err
        return geoms[0]

    def check_meshes(self) -> None:
        """Find the visual meshes now (``package://`` URIs included): a missing one is reported before a run.

        Raises:
            RobotLoadError: A mesh cannot be found (the folders searched are ``source.package_dirs``).
        """
        self.visual_model  # noqa: B018 -- loading it is the check; it is cached for the viewer

    # ------------------------------------------------------------------ shape and names
    @property
    def welded_base(self) -> bool:
        """Whether the robot's floating base (example-robot-data's free flyer) is welded to the world here."""
        return self.source is not None and self.source.floating_base

    @property
    def nq(self) -> int:
        """Size of a configuration vector."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Size of a velocity, acceleration or torque vector."""
        return int(self.model.nv)

    @property
    def joint_names(self) -> list[str]:
        """Names of the model's joints (universe excluded)."""
        return list(self.model.names[1:])

    @property
    def frame_names(self) -> list[str]:
        """Names of every frame of the model."""
        return [f.name for f in self.model.frames]

    @property
    def effort_limit(self) -> np.ndarray:
        """URDF effort limits (nv,) [N m or N]; 0, inf and 1.8e308 mean "not given" (returned as inf)."""
        lim = np.array(self.model.effortLimit, dtype=float)
        lim[(lim <= 0) | (lim > 1e300)] = np.inf
        return lim

    def check_configuration(self, q: np.ndarray, name: str = "q") -> np.ndarray:
        """Return ``q`` as a float array (nq,) after checking size and finiteness."""
        return finite_vector(name, q, self.nq)

    def check_velocity(self, v: np.ndarray, name: str = "v") -> np.ndarray:
        """Return ``v`` as a float array (nv,) after checking size and finiteness."""
        return finite_vector(name, v, self.nv)

    # ------------------------------------------------------------------ dynamics terms
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia ``M(q)`` (nv, nv), both triangles filled whatever ``pin.crba`` fills."""
        return symmetric_crba(pin.crba(self.model, self.data, q)).copy()

    def coriolis_matrix(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Christoffel-consistent Coriolis matrix ``C(q, v)`` (nv, nv), for which ``Mdot = C + C^T``."""
        return pin.computeCoriolisMatrix(self.model, self.data, q, v).copy()

    def mass_matrix_derivative(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Time derivative of the inertia along the motion, ``Mdot(q, v) = C + C^T`` (nv, nv)."""
        C = self.coriolis_matrix(q, v)
        return C + C.T

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Generalized gravity ``g(q)`` (nv,) [N m]: the torque that holds the robot still."""
        return pin.computeGeneralizedGravity(self.model, self.data, q).copy()

    def frame_placement(self, q: np.ndarray) -> pin.SE3:
        """Pose of the contact frame in the world, ``transform_frame_to_world``."""
        pin.forwardKinematics(self.model, self.data, q)
        return pin.SE3(pin.updateFramePlacement(self.model, self.data, self.frame_id))

    def frame_position(self, q: np.ndarray) -> np.ndarray:
        """Position (3,) [m] of the contact frame's origin in the world."""
        return self.frame_placement(q).translation.copy()

    def frame_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Jacobian (6, nv) of the contact frame, world-aligned, linear rows first."""
        J = pin.computeFrameJacobian(self.model, self.data, q, self.frame_id, WORLD_ALIGNED)
        return J.reshape(6, -1).copy()  # eigenpy returns (6,) when nv == 1

    def frame_velocity(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Twist (6,) of the contact frame, world-aligned: ``[v (m/s), omega (rad/s)]``."""
        pin.forwardKinematics(self.model, self.data, q, v)
        return pin.getFrameVelocity(self.model, self.data, self.frame_id, WORLD_ALIGNED).vector.copy()

    def apparent_mass(self, q: np.ndarray, direction: np.ndarray) -> float:
        """Mass [kg] that the robot shows at the contact frame along a unit ``direction`` (3,).

        .. math:: m_n = \\left(n^T J_v M^{-1} J_v^T n\\right)^{-1}
        """
        J = self.frame_jacobian(q)[:3]
        Minv = np.linalg.inv(self.mass_matrix(q))
        inv_mass = float(direction @ J @ Minv @ J.T @ direction)
        if inv_mass <= 1e-12:
            raise ConfigError(
                f"no joint moves frame {self.frame_name!r} along {np.round(direction, 3).tolist()} "
                "at this configuration (singular direction)"
            )
        return 1.0 / inv_mass

    def reach(self) -> tuple[np.ndarray, float]:
        """A ball that holds every position the contact frame can take: centre (3,) [m] and radius [m].

        The centre is the first joint's origin (the base), the radius the sum of the distances between
        successive joints on the chain to the contact frame, plus the frame's own offset and the travel of
        prismatic joints (infinite if unlimited): an upper bound.
        """
        frame = self.model.frames[self.frame_id]
        chain = []
        j = frame.parentJoint
        while j > 0:
            chain.append(j)
            j = self.model.parents[j]
        radius = float(np.linalg.norm(frame.placement.translation))
        radius += sum(float(np.linalg.norm(self.model.jointPlacements[j].translation)) for j in chain[:-1])
        for j in chain:  # a prismatic joint adds its travel
            joint = self.model.joints[j]
            if is_prismatic(joint):
                lo = self.model.lowerPositionLimit[joint.idx_q]
                hi = self.model.upperPositionLimit[joint.idx_q]
                radius += float(max(abs(lo), abs(hi)))
        base = self.model.jointPlacements[chain[-1]].translation.copy() if chain else np.zeros(3)
        return base, radius

    def kinetic_energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """Kinetic energy ``1/2 v^T M v`` [J]."""
        return float(pin.computeKineticEnergy(self.model, self.data, q, v))

    def potential_energy(self, q: np.ndarray) -> float:
        """Gravitational potential energy [J]."""
        return float(pin.computePotentialEnergy(self.model, self.data, q))

    def __repr__(self) -> str:
        return f"Robot({self.model.name!r}, nq={self.nq}, nv={self.nv}, frame={self.frame_name!r})"


def wrap_into_limits(model: pin.Model, q: np.ndarray) -> np.ndarray:
    """``q`` with each revolute joint's angle moved by whole turns into its URDF limits where that is possible.

    An SRDF may give an angle outside the URDF's range that is the same posture a turn away (Kinova's
    ``-pi/2`` for a joint limited to ``[0.33, 5.95]``).
    """
    q = np.array(q, dtype=float)
    for j in range(1, model.njoints):
        joint = model.joints[j]
        if joint.nq != 1 or is_prismatic(joint):
            continue
        i = joint.idx_q
        lo, hi = model.lowerPositionLimit[i], model.upperPositionLimit[i]
        if not (np.isfinite(lo) and np.isfinite(hi)) or lo <= q[i] <= hi:
            continue
        turns = np.ceil((lo - q[i]) / (2 * np.pi)) if q[i] < lo else -np.ceil((q[i] - hi) / (2 * np.pi))
        if lo <= q[i] + 2 * np.pi * turns <= hi:
            q[i] += 2 * np.pi * turns
    return q


def _reduce_configuration(full: pin.Model, reduced: pin.Model, q_full: np.ndarray) -> np.ndarray:
    """Pick the entries of a full-model configuration that belong to the reduced model's joints."""
    q = pin.neutral(reduced)
    for j in range(1, reduced.njoints):
        jf = full.getJointId(reduced.names[j])
        src, dst = full.joints[jf], reduced.joints[j]
        q[dst.idx_q : dst.idx_q + dst.nq] = q_full[src.idx_q : src.idx_q + src.nq]
    return q


def describe_robots(names: Sequence[str] | None = None) -> list[str]:
    """One line per example-robot-data robot: its size, base and default contact frame, or why it cannot serve.

    ``base=welded`` marks a robot that example-robot-data describes with a floating base (legged robots,
    humanoids, drones, mobile bases): defic_arm loads it with that base welded to the world, as a fixed-base
    tree, which suits an arm mounted on it but not a robot that stands or flies.
    """
    rows = []
    for name in names or example_robot_names():
        try:
            robot = Robot.load(name)
        except Exception as err:
            rows.append(f"{name:<28} cannot serve: {err}".splitlines()[0][:160])
            continue
        base = "welded" if robot.welded_base else "fixed"
        locked = f", locked: {', '.join(robot.locked_joints)}" if robot.locked_joints else ""
        rows.append(f"{name:<28} nq={robot.nq:<3} nv={robot.nv:<3} base={base:<6} frame={robot.frame_name}{locked}")
    return rows
