"""The benchmark behind ``defic-arm bench``: the closed loop's tick, compiled and in Python, and its floors.

Beside the tick, the Pinocchio calls it makes, timed from C++ and from Python, a MuJoCo user's loop of the same
law, the cost against the number of joints, the shipped scenario's real-time factor and the throughput of
batched runs over threads.

All figures come from one process, timed side by side (medians over repeats), so their ratios hold on a shared,
noisy machine where the absolute numbers do not. Nothing here is a test.

The tick: the Panda of ``robots/panda_wall.toml`` pressing on the wall under DEFIC (paper momentum, the motion
task holding the touch point, the orientation and the posture), with the physics step equal to the control
step (1 ms; a softer wall, 5e3 N/m, allows it) so that one tick is one of each: control law, contact, ABA,
integration. The calls: those the tick makes (the law's frame Jacobian, gravity, inertia and Coriolis matrix;
the plant's joint Jacobians, frame Jacobian and placement, ABA), each timed alone in a loop on the same state.
The compiled tick is timed inside one call that runs all the ticks (the C++ loop), the Python tick through
``Simulator.run``.

MuJoCo (``pip install mujoco``, the ``bench`` extra): the same law as a MuJoCo user writes it, in Python:
``mj_step1``, ``mj_fullM``, ``mj_jac``, the inertia's derivative by finite difference, the contact wrench from
``mj_contactForce``, ``mj_step2``; the Panda's URDF loaded with its meshes stripped and a sphere on its tool
pressing a box.
"""

from __future__ import annotations

import re
import statistics
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from defic_arm import native
from defic_arm.experiment import Experiment, build
from defic_arm.robot import WORLD_ALIGNED
from defic_arm.scenario import Scenario, shipped_scenario

_TICK_SETTINGS = ["surface.stiffness=5e3", "simulation.physics_dt=1e-3", 'simulation.torque_limit="none"']

#: The robots of the cost-against-joints fit: (label, example-robot-data name or shipped scenario).
SCALING_ROBOTS = (
    ("rail", "scenario:rail_tracking"),  # touching from the start
    ("ur5", "scenario:ur5_table"),
    ("talos_arm", "talos_arm"),
    ("panda", "scenario:panda_wall"),
    ("baxter", "baxter"),
    ("talos", "talos"),
)

#: The gains of the batched runs (K_I), one run each. 16 runs of the shipped panda_wall as shipped (2 s) are long
#: enough (about 0.5 s on one thread) that the machine's noise does not set the ratio of 1 to 2 threads.
BATCH_GAINS = tuple(20.0 + 5.0 * k for k in range(16))


@dataclass(frozen=True)
class BenchReport:
    """Medians [us] of one run of the benchmark (module docstring).

    Attributes:
        status: Which loop runs here (:func:`defic_arm.native.status`).
        tick_us: The Python tick (the reference loop), contact active, logging included.
        calls_us: Each Pinocchio call of the tick, timed from Python.
        calls_total_us: Their sum: the floor of a tick written in Python.
        ratio: ``tick_us / calls_total_us``.
        compiled_tick_us: The compiled tick (``nan`` without the compiled module).
        cpp_calls_us: Each Pinocchio call of the tick, timed from C++.
        cpp_calls_total_us: Their sum: the floor a compiled tick cannot go below.
        compiled_ratio: ``compiled_tick_us / cpp_calls_total_us`` (target: <= 1.5).
        speedup: ``tick_us / compiled_tick_us``.
        mujoco_tick_us: The MuJoCo user's loop of the same law (``None`` without mujoco).
        mujoco_ratio: ``mujoco_tick_us / compiled_tick_us`` (target: >= 2).
        shipped_period_us: One 1 ms control period of the shipped panda_wall (5 physics steps), Python.
        realtime_factor: Simulated time per wall-clock time of the shipped panda_wall, Python.
        compiled_shipped_period_us: The same, compiled.
        compiled_realtime_factor: The same, compiled (target: >= 100).
        scaling: Per robot: ``nv``, the compiled and the Python tick [us].
        scaling_slope: Slope of ``log(tick)`` against ``log(nv)``: compiled, Python.
        batch: Batched runs of panda_wall: runs, physics steps, robot-steps per second on 1 and 2 threads (the
            best of the repeats of each: a shared machine takes its second core from us at times) and their
            ratio (target >= 1.8).
    """

    status: str
    tick_us: float
    calls_us: dict[str, float]
    calls_total_us: float
    ratio: float
    shipped_period_us: float
    realtime_factor: float
    compiled_tick_us: float = float("nan")
    cpp_calls_us: dict[str, float] = field(default_factory=dict)
    cpp_calls_total_us: float = float("nan")
    compiled_ratio: float = float("nan")
    speedup: float = float("nan")
    mujoco_tick_us: float | None = None
    mujoco_ratio: float | None = None
    compiled_shipped_period_us: float = float("nan")
    compiled_realtime_factor: float = float("nan")
    scaling: list[dict[str, Any]] = field(default_factory=list)
    scaling_slope: dict[str, float] = field(default_factory=dict)
    batch: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """Plain data."""
        return asdict(self)

    def table(self) -> str:
        """A readable report."""
        lines = [f"loop: {self.status}", "Pinocchio calls of one tick (median, us):  from Python   from C++"]
        for name, us in self.calls_us.items():
            cpp = self.cpp_calls_us.get(name, float("nan"))
            lines.append(f"  {name:<28} {us:10.2f} {cpp:10.2f}")
        lines += [
            f"  {'sum':<28} {self.calls_total_us:10.2f} {self.cpp_calls_total_us:10.2f}",
            "closed-loop tick (control + contact + ABA + integration, logging):",
            f"  Python   {self.tick_us:8.2f} us  = {self.ratio:5.2f} x its calls from Python",
            f"  compiled {self.compiled_tick_us:8.2f} us  = {self.compiled_ratio:5.2f} x its calls from C++ "
            "(target <= 1.5)",
            f"  compiled is {self.speedup:.1f} x faster than Python",
        ]
        if self.mujoco_tick_us is not None:
            lines.append(
                f"  MuJoCo user's loop (Python, mj_step1/2, mj_fullM, mj_jac, finite-difference Mdot) "
                f"{self.mujoco_tick_us:.2f} us: compiled is {self.mujoco_ratio:.2f} x faster (target >= 2)"
            )
        else:
            lines.append("  MuJoCo user's loop: mujoco not installed (pip install mujoco, the bench extra)")
        lines += [
            "shipped panda_wall (5 physics steps per 1 ms control period):",
            f"  Python   {self.shipped_period_us:8.1f} us per period, real-time factor {self.realtime_factor:7.1f} x",
            f"  compiled {self.compiled_shipped_period_us:8.1f} us per period, real-time factor "
            f"{self.compiled_realtime_factor:7.1f} x (target >= 100)",
        ]
        if self.scaling:
            lines.append("cost against the number of joints (tick in contact, physics step = control step, us):")
            for row in self.scaling:
                lines.append(
                    f"  {row['robot']:<10} nv={row['nv']:<3} compiled {row['compiled_us']:8.2f}   "
                    f"Python {row['python_us']:8.1f}"
                )
            s = self.scaling_slope
            nan = float("nan")
            lines.append(
                f"  log-log slope: compiled {s.get('compiled', nan):.2f} ({s.get('compiled_arms', nan):.2f} over the "
                f"arms alone: the rail has no motion task), Python {s.get('python', nan):.2f} "
                f"({s.get('python_arms', nan):.2f})"
            )
        if self.batch:
            b = self.batch
            lines.append(
                f"batched runs ({b['runs']} runs of panda_wall, {b['seconds']:g} s each, K_I from "
                f"{min(BATCH_GAINS):g} to {max(BATCH_GAINS):g}): {b['steps_per_second_1']:.3g} robot-steps/s on 1 "
                f"thread, {b['steps_per_second_2']:.3g} on 2: {b['speedup_2']:.2f} x (target >= 1.8)"
            )
        return "\n".join(lines)


def _median_us(fn: Callable[[], Any], n: int, repeats: int) -> float:
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(n):
            fn()
        samples.append((time.perf_counter() - start) / n * 1e6)
    return statistics.median(samples)


def _python_tick_us(ex: Experiment, q: np.ndarray, v: np.ndarray, ticks: int, repeats: int) -> float:
    sim = ex.simulator
    engine, sim.engine = sim.engine, "python"
    try:
        samples = []
        for _ in range(repeats):
            start = time.perf_counter()
            traj = sim.run(ticks * sim.control_dt, q, v)
            samples.append((time.perf_counter() - start) / len(traj) * 1e6)
    finally:
        sim.engine = engine
    return statistics.median(samples)


def _compiled_tick_us(ex: Experiment, q: np.ndarray, v: np.ndarray, ticks: int, repeats: int) -> float:
    """The compiled loop's cost per tick, timed around the one call that runs all the ticks."""
    from defic_arm.native import _loader, engine
    from defic_arm.simulator import _Log

    core: Any = _loader.core()
    sim, ctrl = ex.simulator, ex.controller
    n = ticks + 1
    samples = []
    for _ in range(repeats):
        sim.prepare(q)
        ctrl.reset(q, v)
        sim.sensor.reset()
        log = _Log(n, sim.plant.nq, sim.plant.nv, tuple(ctrl.state_views()))
        plant = engine.build_plant(sim, q, v)
        law = engine.build_law(ctrl, n)
        axis = np.asarray(ctrl.tool_axis(), dtype=float)
        first = int(log.columns["ee_vel"].stop)
        start = time.perf_counter()
        core.run_block(plant, law, log.rows, log.tau, first, log.split, n, sim.control_dt, axis, 1e300, 0, n, 0, None)
        samples.append((time.perf_counter() - start) / n * 1e6)
    return statistics.median(samples)


def _settled(ex: Experiment) -> tuple[np.ndarray, np.ndarray]:
    """A state in contact: the end of a run of the experiment."""
    traj = ex.run()
    if traj.f_normal[-1] <= 0:
        raise RuntimeError("the benchmark's robot is not in contact after settling")  # pragma: no cover
    return traj.q[-1].copy(), traj.v[-1].copy()


def _python_calls(ex: Experiment, q: np.ndarray, v: np.ndarray, ticks: int, repeats: int) -> dict[str, float]:
    plant, nominal = ex.plant, ex.controller.robot
    pm, pd, nm, nd = plant.model, plant.data, nominal.model, nominal.data
    fid = plant.frame_id
    tau = np.zeros(plant.nv)
    calls: dict[str, Callable[[], Any]] = {
        "computeFrameJacobian": lambda: pin.computeFrameJacobian(nm, nd, q, fid, WORLD_ALIGNED),
        "computeGeneralizedGravity": lambda: pin.computeGeneralizedGravity(nm, nd, q),
        "crba": lambda: pin.crba(nm, nd, q),
        "computeCoriolisMatrix": lambda: pin.computeCoriolisMatrix(nm, nd, q, v),
        "computeJointJacobians": lambda: pin.computeJointJacobians(pm, pd, q),
        "getFrameJacobian": lambda: pin.getFrameJacobian(pm, pd, fid, WORLD_ALIGNED),
        "updateFramePlacement": lambda: pin.updateFramePlacement(pm, pd, fid),
        "aba": lambda: pin.aba(pm, pd, q, v, tau),
    }
    return {name: _median_us(fn, ticks, repeats) for name, fn in calls.items()}


def _cpp_calls(ex: Experiment, q: np.ndarray, v: np.ndarray, repeats: int) -> dict[str, float]:
    from defic_arm.native import _loader
    from defic_arm.native.handover import model_archive

    core: Any = _loader.core()
    tau = np.zeros(ex.plant.nv)
    plant = core.Dynamics(model_archive(ex.plant.model))
    nominal = core.Dynamics(model_archive(ex.controller.robot.model))
    fid = ex.plant.frame_id
    runs_p = [plant.time_calls(q, v, tau, fid) for _ in range(max(1, repeats))]
    runs_n = [nominal.time_calls(q, v, tau, fid) for _ in range(max(1, repeats))]

    def best(runs: list[dict[str, float]], name: str) -> float:
        return float(statistics.median(r[name] for r in runs))

    return {
        "computeFrameJacobian": best(runs_n, "computeFrameJacobian"),
        "computeGeneralizedGravity": best(runs_n, "computeGeneralizedGravity"),
        "crba": best(runs_n, "crba"),
        "computeCoriolisMatrix": best(runs_n, "computeCoriolisMatrix"),
        "computeJointJacobians": best(runs_p, "computeJointJacobians"),
        "getFrameJacobian": best(runs_p, "getFrameJacobian"),
        "updateFramePlacement": best(runs_p, "updateFramePlacement"),
        "aba": best(runs_p, "aba"),
    }


def mujoco_tick_us(ticks: int = 3000, repeats: int = 5) -> float | None:
    """The MuJoCo user's DEFIC loop on the Panda [us per tick], or ``None`` without mujoco (module docstring)."""
    try:
        import mujoco
    except ImportError:
        return None
    from defic_arm.robot import Robot

    robot = Robot.load("panda")
    assert robot.source is not None
    text = open(robot.source.urdf, encoding="utf-8").read()
    text = re.sub(r"<visual>.*?</visual>", "", text, flags=re.S)  # meshes stripped: the dynamics stay
    text = re.sub(r"<collision>.*?</collision>", "", text, flags=re.S)
    text = re.sub(r'(<joint name="panda_finger_joint\d" type=)"prismatic"', r'\1"fixed"', text)  # fingers locked
    spec = mujoco.MjSpec.from_string(text)
    spec.option.timestep = 1e-3
    spec.compiler.fusestatic = False
    tcp = next(b for b in spec.bodies if b.name == "panda_hand_tcp")
    tcp.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.01, 0, 0], pos=[0, 0, 0])
    model0 = spec.compile()
    data0 = mujoco.MjData(model0)
    data0.qpos[:] = robot.q_ref
    mujoco.mj_forward(model0, data0)
    bid = model0.body("panda_hand_tcp").id
    wall_x = float(data0.xpos[bid][0]) + 0.05
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.01, 1.0, 1.0], pos=[wall_x + 0.01, 0.0, 0.5])
    model = spec.compile()
    data = mujoco.MjData(model)
    nv, dt, K_I = model.nv, model.opt.timestep, 50.0
    f_des = np.array([-10.0, 0.0, 0.0, 0.0, 0.0, 0.0])  # pressing +x on the wall: f_ext should reach -10 N x
    jacp, jacr = np.zeros((3, nv)), np.zeros((3, nv))
    M, M_prev = np.zeros((nv, nv)), np.zeros((nv, nv))
    f6 = np.zeros(6)

    def full_inertia(out: np.ndarray) -> None:  # mj_fullM's signature changed with MuJoCo 4
        try:
            mujoco.mj_fullM(model, data, out)
        except TypeError:
            mujoco.mj_fullM(model, out, data.qM)

    def run(n: int) -> float:
        data.qpos[:] = robot.q_ref
        data.qvel[:] = 0.0
        mujoco.mj_forward(model, data)
        z_force, z_h = np.zeros(nv), np.zeros(nv)
        full_inertia(M_prev)
        start = time.perf_counter()
        for _ in range(n):
            mujoco.mj_step1(model, data)  # positions, velocities, inertia, contacts
            full_inertia(M)
            mujoco.mj_jac(model, data, jacp, jacr, data.xpos[bid], bid)
            J = np.vstack((jacp, jacr))
            wrench = np.zeros(6)
            for i in range(data.ncon):  # the contact wrench on the robot, world axes
                mujoco.mj_contactForce(model, data, i, f6)
                frame = data.contact[i].frame.reshape(3, 3)
                wrench[:3] -= frame.T @ f6[:3]
            qd = data.qvel
            Mdot = (M - M_prev) / dt
            M_prev[:] = M
            tau_des = J.T @ f_des
            tau_ref = tau_des + K_I * z_force + K_I * (M @ qd - z_h)
            z_force += dt * (tau_des - J.T @ wrench)
            z_h += 0.5 * dt * (Mdot @ qd)
            data.qfrc_applied[:] = -tau_ref + data.qfrc_bias  # gravity (and Coriolis) compensated
            mujoco.mj_step2(model, data)
        return (time.perf_counter() - start) / n * 1e6

    return statistics.median(run(ticks) for _ in range(repeats))


def _scaling(ticks: int, repeats: int) -> tuple[list[dict[str, Any]], dict[str, float]]:
    rows: list[dict[str, Any]] = []
    for label, source in SCALING_ROBOTS:
        try:
            if source.startswith("scenario:"):
                sc = Scenario.from_file(shipped_scenario(source.split(":", 1)[1]), _TICK_SETTINGS)
            else:
                sc = Scenario.for_robot(source, overrides=_TICK_SETTINGS)
            ex = build(sc.with_overrides(["simulation.duration=1.5"]))
            q, v = _settled(ex)
        except Exception as err:  # a robot that cannot serve here is left out, and said
            rows.append(
                {
                    "robot": label,
                    "nv": -1,
                    "compiled_us": float("nan"),
                    "python_us": float("nan"),
                    "error": str(err).splitlines()[0][:120],
                }
            )
            continue
        compiled = _compiled_tick_us(ex, q, v, ticks, repeats) if native.available() else float("nan")
        python = _python_tick_us(ex, q, v, max(50, ticks // 10), max(1, repeats // 2))
        rows.append({"robot": label, "nv": ex.plant.nv, "compiled_us": compiled, "python_us": python})
    good = [r for r in rows if r["nv"] > 0]
    slopes = {}
    for key, name in (("compiled_us", "compiled"), ("python_us", "python")):
        arms = [r for r in good if r["nv"] > 1]  # the rail has no motion task
        for suffix, rows_used in (("", good), ("_arms", arms)):
            pts = [(np.log(r["nv"]), np.log(r[key])) for r in rows_used if np.isfinite(r[key])]
            if len(pts) >= 2:
                x, y = np.array(pts).T
                slopes[name + suffix] = float(np.polyfit(x, y, 1)[0])
    return rows, slopes


def _batch(repeats: int) -> dict[str, Any]:
    from defic_arm.native.batch import run_batch

    ex = build(Scenario.from_file(shipped_scenario("panda_wall")))
    gains = [{"K_I": k} for k in BATCH_GAINS]
    out: dict[str, Any] = {"runs": len(gains), "seconds": ex.duration}
    for threads in (1, 2):
        # the best of the repeats, on 1 thread as on 2: a shared machine's second core is taken from us at times
        rates = [run_batch(ex, gains, threads=threads, pause=0.3) for _ in range(max(3, repeats))]
        out[f"steps_per_second_{threads}"] = max(r.steps_per_second for r in rates)
        out["physics_steps"] = rates[0].physics_steps
    out["speedup_2"] = out["steps_per_second_2"] / out["steps_per_second_1"]
    return out


def run_benchmark(ticks: int = 3000, repeats: int = 5, *, extended: bool = True) -> BenchReport:
    """Run the benchmark (about half a minute at the defaults).

    ``extended=False`` leaves out the MuJoCo loop, the cost against the number of joints and the batched runs.
    """
    ex = build(Scenario.from_file(shipped_scenario("panda_wall"), _TICK_SETTINGS))
    q, v = _settled(ex)  # press on the wall first: the timed ticks start in contact
    tick_us = _python_tick_us(ex, q, v, ticks, repeats)
    calls_us = _python_calls(ex, q, v, ticks, repeats)
    total = sum(calls_us.values())

    shipped = build(Scenario.from_file(shipped_scenario("panda_wall")))
    period_us = _python_tick_us(shipped, shipped.q0, np.zeros(shipped.plant.nv), ticks, repeats)
    report: dict[str, Any] = {
        "status": native.status(),
        "tick_us": tick_us,
        "calls_us": calls_us,
        "calls_total_us": total,
        "ratio": tick_us / total,
        "shipped_period_us": period_us,
        "realtime_factor": shipped.simulator.control_dt * 1e6 / period_us,
    }
    if native.available():
        compiled = _compiled_tick_us(ex, q, v, ticks, repeats)
        cpp = _cpp_calls(ex, q, v, repeats)
        cpp_total = sum(cpp.values())
        c_period = _compiled_tick_us(shipped, shipped.q0, np.zeros(shipped.plant.nv), ticks, repeats)
        report |= {
            "compiled_tick_us": compiled,
            "cpp_calls_us": cpp,
            "cpp_calls_total_us": cpp_total,
            "compiled_ratio": compiled / cpp_total,
            "speedup": tick_us / compiled,
            "compiled_shipped_period_us": c_period,
            "compiled_realtime_factor": shipped.simulator.control_dt * 1e6 / c_period,
        }
    if extended:
        mj = mujoco_tick_us(ticks, repeats)
        if mj is not None:
            report["mujoco_tick_us"] = mj
            report["mujoco_ratio"] = mj / report.get("compiled_tick_us", float("nan"))
        report["scaling"], report["scaling_slope"] = _scaling(ticks, repeats)
        if native.available():
            report["batch"] = _batch(repeats)
    return BenchReport(**report)
