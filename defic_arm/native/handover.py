"""The handover: the package's Python objects turned into the plain data that the compiled loop is built from.

The model goes over as data, Pinocchio's own binary archive of the (reduced) ``pin.Model``
(:func:`model_archive`); no boost.python object crosses into the extension. Everything else goes over as
dicts of numbers and numpy arrays, read from the objects as they stand after their set-up
(:meth:`~defic_arm.simulator.Simulator.prepare`, :meth:`~defic_arm.controllers.base.Controller.reset`): the
contact's damping, the stops' stiffness, the task's reference tables. Each reader says which objects it can
hand over (:func:`law_unsupported`, :func:`surface_unsupported`): the shipped classes, not subclasses of them
(a subclass may change what a method computes).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from defic_arm.contact import CompliantContact
from defic_arm.controllers.base import Controller
from defic_arm.controllers.defic import DEFIC, DEFICAuxiliary
from defic_arm.controllers.defic_ad import DEFICActiveDamping
from defic_arm.controllers.fic import FIC, FICActiveDamping
from defic_arm.controllers.motion import MotionImpedance
from defic_arm.controllers.none import NoControl
from defic_arm.limits import JointStops
from defic_arm.sensor import ForceSensor, tool_gravity_wrench
from defic_arm.surfaces import Box, Cylinder, Mesh, Plane, Sphere, Surface
from defic_arm.surfaces import mesh as mesh_module
from defic_arm.surfaces.cylinder import _orthogonal
from defic_arm.targets.profiles import Constant, ForceProfile

#: The shipped laws the compiled loop runs, by class, and the kind it runs them as.
COMPILED_LAWS: dict[type[Controller], str] = {
    NoControl: "none",
    FIC: "fic",
    FICActiveDamping: "fic",
    DEFIC: "defic",
    DEFICAuxiliary: "defic",
    DEFICActiveDamping: "defic_ad",
}

#: The methods whose replacement on an instance makes a law not the shipped one.
_LAW_METHODS = ("torque", "_reference", "_momentum", "_motion_torque", "_desired_wrench", "_on_force", "reset")

_SURFACES = (Plane, Sphere, Cylinder, Box, Mesh)


def model_archive(model: pin.Model) -> bytes:
    """Pinocchio's binary archive of ``model`` (exact doubles), what ``Model::loadFromBinary`` reads in C++."""
    buffer = pin.serialization.StreamBuffer()
    model.saveToBinary(buffer)
    return bytes(buffer.tobytes())


def law_unsupported(law: Controller) -> str | None:
    """Why the compiled loop cannot run ``law`` itself (``None`` when it can): then Python runs it each tick."""
    if type(law) not in COMPILED_LAWS:
        return f"the law {type(law).__name__} is not one of the shipped ones"
    replaced = sorted(set(vars(law)) & set(_LAW_METHODS))
    if replaced:
        return f"the law's {', '.join(replaced)} was replaced on the instance"
    motion = getattr(law, "motion", None)
    if motion is not None and type(motion) is not MotionImpedance:
        return f"the law's motion task is a {type(motion).__name__}, not the shipped MotionImpedance"
    surface = law.task.surface
    if law._profile is not None and surface is not None:
        why = surface_unsupported(surface)
        if why:
            return f"the law's surface model: {why}"
    return None


def surface_unsupported(surface: Surface) -> str | None:
    """Why the compiled loop cannot query ``surface`` (``None`` when it can)."""
    if type(surface) not in _SURFACES:
        return (
            f"the surface {type(surface).__name__} is not one of the shipped kinds (plane, sphere, cylinder, box, mesh)"
        )
    return None


def surface_spec(surface: Surface) -> dict[str, Any]:
    """A shipped surface as the numbers its query uses (:mod:`defic_arm.surfaces`)."""
    kind = type(surface)
    s: Any = surface
    if kind is Plane:
        return {"kind": "plane", "normal": np.array(s._n, dtype=float), "offset": float(s._offset)}
    if kind is Sphere:
        return {"kind": "sphere", "center": np.array(s._c, dtype=float), "radius": float(s.radius)}
    if kind is Cylinder:
        return {
            "kind": "cylinder",
            "point": np.array(s._c, dtype=float),
            "axis": np.array(s._a, dtype=float),
            "radius": float(s.radius),
            "orthogonal": np.array(_orthogonal(s.axis), dtype=float),
        }
    if kind is Box:
        return {
            "kind": "box",
            "center": np.array(s.center, dtype=float),
            "rotation": np.array(s.rotation, dtype=float),
            "half": np.array(s._half, dtype=float),
        }
    if kind is Mesh:
        return {
            "kind": "mesh",
            "vertices": np.ascontiguousarray(s.vertices, dtype=float),
            "triangles": np.ascontiguousarray(s.triangles, dtype=np.int64),
            "triangle_normals": np.ascontiguousarray(s.triangle_normals, dtype=float),
            "vertex_normals": np.ascontiguousarray(s.vertex_normals, dtype=float),
            "edge_normals": np.ascontiguousarray(np.asarray(s._edge_normals, dtype=float).reshape(-1, 9)),
            "corner_normals": np.ascontiguousarray(s._corner_normals, dtype=float),
            "smooth": bool(s.smooth),
            "point_radius": float(mesh_module._POINT_RADIUS),
        }
    raise TypeError(surface_unsupported(surface))


def contact_spec(contact: CompliantContact, damping: float) -> dict[str, Any]:
    """The compliant contact (:mod:`defic_arm.contact`) with the damping its run uses."""
    return {
        "surface": surface_spec(contact.surface),
        "stiffness": float(contact.stiffness),
        "damping": float(damping),
        "friction": float(contact.friction),
        "radius": float(contact.radius),
        "slip_velocity": float(contact.slip_velocity),
    }


def stops_spec(stops: JointStops | None) -> dict[str, Any] | None:
    """The plant's joint stops (:mod:`defic_arm.limits`), or ``None``."""
    if stops is None:
        return None
    lim = stops.limits
    return {
        "q_index": [int(i) for i in lim.q_index],
        "v_index": [int(i) for i in lim.v_index],
        "lower": np.asarray(lim.lower, dtype=float),
        "upper": np.asarray(lim.upper, dtype=float),
        "stiffness": np.asarray(stops.stiffness, dtype=float),
        "damping": np.asarray(stops.damping, dtype=float),
    }


def sensor_spec(sensor: ForceSensor) -> dict[str, Any]:
    """The sensor model (:mod:`defic_arm.sensor`); its noise is drawn in Python and passed as samples."""
    s: Any = sensor
    return {
        "ideal": bool(s.ideal),
        "std": np.asarray(s._std, dtype=float),
        "bias": np.asarray(s._bias, dtype=float),
        "alpha": float(s._alpha),
        "delay_steps": int(s._delay_steps),
        "hold_steps": int(s._hold_steps),
        "tool": bool(s._tool),
        "tool_mass": float(s._tool_mass),
        "tool_com": np.asarray(s._tool_com, dtype=float),
        "gravity": np.asarray(s._gravity, dtype=float),
        "compensate": bool(s._compensate),
        "est_mass": float(s._est_mass),
        "est_com": np.asarray(s._est_com, dtype=float),
    }


def constant_of(function: Any) -> np.ndarray | None:
    """The value of a disturbance that :mod:`defic_arm.simulator` made from a constant, else ``None``.

    ``_constant_or_function`` wraps a constant as ``lambda t: full``; anything else is sampled.
    """
    code = getattr(function, "__code__", None)
    if code is None or code.co_freevars != ("full",) or function.__closure__ is None:
        return None
    value = function.__closure__[0].cell_contents
    return np.asarray(value, dtype=float) if isinstance(value, np.ndarray) else None


def profile_samples(profile: ForceProfile, k0: int, n: int, dt: float) -> np.ndarray:
    """``profile.value(k dt)`` at the control instants ``k = k0 .. k0 + n - 1``, as the law evaluates it."""
    if type(profile) is Constant:
        return np.full(n, float(profile.value(0.0)))
    return np.array([profile.value(k * dt) for k in range(k0, k0 + n)], dtype=float)


def motion_spec(motion: MotionImpedance) -> dict[str, Any]:
    """The motion task as laid out by its last :meth:`~MotionImpedance.reset` (its reference tables as arrays)."""
    m: Any = motion
    ref = m.reference
    if ref is None:
        raise ValueError("the motion task has not been laid out: reset the law first")
    g = m.gains
    out: dict[str, Any] = {
        "full": bool(m.full),
        "hold_orientation": bool(m.hold_orientation),
        "rows": int(m.rows),
        "kp": np.asarray(m._kp, dtype=float),
        "kd": np.asarray(m._kd, dtype=float),
        "max_acceleration": float(g.max_acceleration),
        "max_angular_acceleration": float(g.max_angular_acceleration),
        "K_i": None if m.K_i is None else np.asarray(m.K_i, dtype=float),
        "integral_limit": float(m._limit),
        "leak": float(m._leak),
        "integral_time": float(g.translation_integral),
        "b_n": float(m.b_n),
        "use_posture": bool(m._use_posture),
        "threshold": float(m._threshold),
        "dwell_ticks": int(ref.dwell_ticks),
        "position": np.ascontiguousarray(ref.position, dtype=float),
        "velocity": np.ascontiguousarray(ref.velocity, dtype=float),
        "angular_velocity": np.ascontiguousarray(ref.angular_velocity, dtype=float),
        "rotation": np.ascontiguousarray(ref.rotation, dtype=float).reshape(-1, 3, 3),
        "alignment": np.ascontiguousarray(ref.alignment, dtype=float).reshape(-1, 3, 3),
        "alignment_angular_velocity": np.ascontiguousarray(ref.alignment_angular_velocity, dtype=float).reshape(-1, 3),
    }
    if m._use_posture:
        out["K_N"] = np.asarray(m.K_N, dtype=float)
        out["D_N"] = np.asarray(m.D_N, dtype=float)
        out["q_posture"] = np.asarray(ref.q_posture, dtype=float)
    return out


def law_spec(law: Controller, n_ticks: int, *, measured_clock: bool = False) -> dict[str, Any]:
    """A shipped law (after its :meth:`~Controller.reset`), ``n_ticks`` samples of its force profile from its clock on.

    Raises:
        TypeError: The law is not one the compiled loop runs (:func:`law_unsupported`).
    """
    why = law_unsupported(law)
    if why:
        raise TypeError(why)
    c: Any = law
    kind = COMPILED_LAWS[type(law)]
    spec: dict[str, Any] = {
        "kind": kind,
        "frame": int(law.robot.frame_id),
        "dt": float(law.dt),
        "K_I": float(law.K_I),
        "gain": float(c._integral_gain),
        "limit": None if law.limit is None else np.asarray(law.limit, dtype=float),
        "anti_windup": bool(law.anti_windup),
        "f_des": np.array(law.f_des, dtype=float),
        "measured_clock": bool(measured_clock),
    }
    if c._tau_des_const:
        spec["tau_des"] = np.asarray(law.task.target.value, dtype=float)  # type: ignore[union-attr]
    if c._profile is not None:
        spec["profile"] = profile_samples(c._profile, int(c._k), max(1, n_ticks), law.dt)
        spec["surface"] = surface_spec(c._surface)
    if kind == "fic":
        K_V = c.K_V
        if np.ndim(K_V) == 0:
            if float(K_V) != 0.0:
                spec["K_V"] = np.array([[float(K_V)]])
        else:
            spec["K_V"] = np.asarray(K_V, dtype=float)
    if kind in ("defic", "defic_ad"):
        spec["exact"] = bool(c._exact)
        spec["diagonal"] = bool(c._diagonal)
        spec["use_h"] = bool(c._use_h)
        if c.motion is not None:
            spec["motion"] = motion_spec(c.motion)
    if kind == "defic_ad":
        spec["ad_joint"] = c.damping == "joint"
        if spec["ad_joint"]:
            B = c._B
            spec["B"] = np.asarray(B * np.eye(law.robot.nv) if np.ndim(B) == 0 else B, dtype=float)
            spec["q0"] = np.asarray(c._q0, dtype=float)
        else:
            spec["B_x"] = np.asarray(c._B_x, dtype=float)
    return spec


def law_state(law: Controller) -> dict[str, Any]:
    """The law's integrators and clock as the Python object holds them (what the compiled law starts from)."""
    c: Any = law
    nv = law.robot.nv
    zeros = np.zeros(nv)
    motion = getattr(c, "motion", None)
    out: dict[str, Any] = {
        "z_force": np.array(c._z_force, dtype=float),
        "z_momentum": np.array(getattr(c, "_z_h", zeros), dtype=float),
        "z_motion": np.array(getattr(c, "_z_motion", zeros), dtype=float),
        "z_damping": np.array(getattr(c, "_z_B", zeros), dtype=float),
        "k": int(c._k),
        "t": float(c._k * law.dt),
        "f_des": np.array(law.f_des, dtype=float),
        "normal": np.array(law.normal, dtype=float),
    }
    if motion is not None:
        out["z_path"] = np.array(motion.z_path, dtype=float)
        out["touch"] = -1 if motion.touch is None else int(motion.touch)
        out["path_start"] = -1 if motion.path_start is None else int(motion.path_start)
        out["last_row"] = motion.row(int(c._k) - 1) if int(c._k) > 0 else -1
    return out


def load_state(compiled: Any, state: dict[str, Any]) -> None:
    """Set a compiled law's integrators and clock from :func:`law_state`'s dict."""
    for name, value in state.items():
        setattr(compiled, name, value)


def store_state(compiled: Any, law: Controller) -> None:
    """Copy a compiled law's final integrators and clock back into the Python law.

    The Python law then reads as after a Python run: its ``states``, ``timeline()``, ``f_des`` and ``normal``.
    """
    c: Any = law
    c._z_force[:] = compiled.z_force
    if hasattr(c, "_z_h"):
        c._z_h[:] = compiled.z_momentum
    if hasattr(c, "_z_motion"):
        c._z_motion[:] = compiled.z_motion
    if hasattr(c, "_z_B"):
        c._z_B[:] = compiled.z_damping
    c._k = int(compiled.k)
    law.f_des[:] = compiled.f_des
    if c._profile is not None:
        law.normal = np.array(compiled.normal, dtype=float)
    motion = getattr(c, "motion", None)
    if motion is not None:
        motion.z_path[:] = compiled.z_path
        motion.touch = None if compiled.touch < 0 else int(compiled.touch)
        motion.path_start = None if compiled.path_start < 0 else int(compiled.path_start)


def tool_compensation(mass: float, com: np.ndarray, gravity: np.ndarray) -> dict[str, Any]:
    """The tool's estimated weight that a law subtracts from its input wrench itself (a robot's loop)."""
    # the formula is sensor.py's tool_gravity_wrench; checked here once so that a bad value fails in Python
    tool_gravity_wrench(float(mass), np.asarray(com, dtype=float), np.eye(3), np.asarray(gravity, dtype=float))
    return {"mass": float(mass), "com": np.asarray(com, dtype=float), "gravity": np.asarray(gravity, dtype=float)}
