"""The compiled run of a :class:`~defic_arm.simulator.Simulator`: its loop in C++, its set-up and its log in Python.

:meth:`Simulator.run <defic_arm.simulator.Simulator.run>` checks, prepares, resets the law and the sensor and
allocates the log as always; then, with the compiled engine, :func:`run` hands the plant, the law and the log's
arrays over (:mod:`defic_arm.native.handover`) and the whole run happens in one call, the GIL released, the
rows written in place with the layout of ``simulator._Log``. The trajectory is built by that same log, so its
names, shapes and meta are those of a Python run; the law's integrators and clock are copied back into the
Python law afterwards.

What Python draws or calls stays in Python and arrives as samples: the sensor's noise, drawn from the sensor's
own ``numpy`` Generator in the order the Python sensor draws it (same seed, same numbers), and a disturbance
given as a callable, sampled at the physics substep times in the order the Python loop calls it, a block of
ticks at a time (so that a callable that raises still stops the run at the tick where it raised). A law that
is not a shipped one still runs on the compiled plant: the loop calls it back in Python once per tick.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

import numpy as np

from defic_arm.errors import ConfigError
from defic_arm.native import _loader
from defic_arm.native import handover as ho

#: The engines a simulation can select (``simulation.engine``): ``"auto"`` runs the compiled loop when it is
#: built and everything in the run is a shipped piece, else Python; ``"compiled"`` insists (a law written in
#: Python then runs on the compiled plant, called back each tick).
ENGINES: tuple[str, ...] = ("auto", "python", "compiled")

#: Ticks per call when Python must feed samples (a disturbance given as a callable).
BLOCK_TICKS = 2000

#: Ticks between two looks at Ctrl-C (and the progress bar) during a compiled run.
POLL_TICKS = 1000

_log = logging.getLogger("defic_arm.native")
_said: set[str] = set()


def _say_once(message: str) -> None:
    if message not in _said:
        _said.add(message)
        _log.info(message)


def status() -> str:
    """Which path the closed loop takes here, in one line: the compiled module and its Pinocchio, or why not."""
    core = _loader.core()
    if core is None:
        return f"python: {_loader.reason()}"
    return f"compiled: defic_arm.native._core (Pinocchio {core.PINOCCHIO_VERSION})"


def available() -> bool:
    """Whether the compiled loop can be used here."""
    return _loader.core() is not None


def unsupported(sim: Any) -> str | None:
    """Why the compiled plant cannot run ``sim`` at all (``None`` when it can)."""
    if not available():
        return str(_loader.reason())
    if sim.contact is not None:
        why = ho.surface_unsupported(sim.contact.surface)
        if why:
            return why
    if type(sim.sensor).__name__ != "ForceSensor":
        return f"the sensor is a {type(sim.sensor).__name__}, not the shipped ForceSensor"
    return None


def standalone_plant_spec(sim: Any, who: str) -> dict[str, Any]:
    """:func:`plant_spec` of ``sim`` for ``who``, which steps the compiled plant with no Python called back.

    Raises:
        ConfigError: The compiled plant cannot run ``sim``, or a disturbance is a Python function.
    """
    why = unsupported(sim)
    if why:
        raise ConfigError(f"{who} cannot run this experiment: {why}")
    spec = plant_spec(sim)
    if spec["disturbance"]["wrench_mode"] == 2 or spec["disturbance"]["torque_mode"] == 2:
        raise ConfigError(f"{who} does not take a disturbance given as a Python function")
    return spec


def python_reason(sim: Any) -> str | None:
    """Why ``sim.run`` takes the Python loop with ``engine="auto"`` or ``"python"`` (``None``: it does not)."""
    if getattr(sim, "engine", "auto") == "python":
        return "simulation.engine"
    return unsupported(sim) or ho.law_unsupported(sim.controller)


def choose(sim: Any) -> bool:
    """Whether ``sim.run`` takes the compiled path, from its ``engine`` (said once in the log, at INFO).

    Raises:
        ConfigError: ``engine="compiled"`` where the compiled plant cannot run (why is said).
    """
    engine = getattr(sim, "engine", "auto")
    if engine == "python":
        return False
    if engine == "compiled":  # a law written in Python runs on the compiled plant, called back each tick
        why = unsupported(sim)
        if why:
            raise ConfigError(f"simulation.engine='compiled' cannot run here: {why}")
        return True
    why = python_reason(sim)
    if why:
        _say_once(f"defic_arm: the closed loop runs in Python ({why})")
        return False
    _say_once(f"defic_arm: the closed loop runs compiled ({status()})")
    return True


def plant_spec(sim: Any) -> dict[str, Any]:
    """The simulator's plant, after :meth:`~defic_arm.simulator.Simulator.prepare`, as the compiled plant's spec."""
    spec: dict[str, Any] = {
        "frame": int(sim.plant.frame_id),
        "physics_dt": float(sim.physics_dt),
        "substeps": int(sim.substeps),
        "contact": None if sim.contact is None else ho.contact_spec(sim.contact, sim.contact_damping),
        "stops": ho.stops_spec(sim._stops),
        "sensor": ho.sensor_spec(sim.sensor),
    }
    nv = sim.plant.nv
    dist: dict[str, Any] = {"wrench_mode": 0, "torque_mode": 0, "slip2": float(sim._slip**2)}
    for key, fn, size in (("wrench", sim._dist_wrench, 6), ("torque", sim._dist_torque, nv)):
        if fn is None:
            continue
        value = ho.constant_of(fn)
        if value is not None and value.shape == (size,):
            dist[f"{key}_mode"] = 1
            dist[key] = value
        else:
            dist[f"{key}_mode"] = 2
    if sim._viscous is not None:
        dist["viscous"] = np.asarray(sim._viscous, dtype=float)
    if sim._coulomb is not None:
        dist["coulomb"] = np.asarray(sim._coulomb, dtype=float)
    spec["disturbance"] = dist
    return spec


class _Samples:
    """The Python-side inputs of a block of ticks: the sensor's noise and the sampled disturbances."""

    def __init__(self, sim: Any, spec: dict[str, Any]) -> None:
        self.sim = sim
        self.noise = not spec["sensor"]["ideal"]
        dist = spec["disturbance"]
        self.wrench: Callable[[float], np.ndarray] | None = sim._dist_wrench if dist["wrench_mode"] == 2 else None
        self.torque: Callable[[float], np.ndarray] | None = sim._dist_torque if dist["torque_mode"] == 2 else None
        self.hold = int(spec["sensor"]["hold_steps"])

    @property
    def per_block(self) -> bool:
        return self.wrench is not None or self.torque is not None

    def feed(self, plant: Any, k0: int, k1: int, n_steps: int) -> int:
        """Hand the samples of ticks ``[k0, k1)`` to the plant; returns the tick up to which they are whole.

        A callable that raises ``KeyboardInterrupt`` at tick ``k`` gives ``k`` (the ticks before it run) and
        the interrupt is raised again after them by :func:`run`.
        """
        sim = self.sim
        if self.noise:
            draws = sum(1 for k in range(k0, k1) if k % self.hold == 0)
            plant.set_noise(np.ascontiguousarray(sim.sensor._rng.standard_normal((draws, 6))))
        if not self.per_block:
            return k1
        sub, h, dt = sim.substeps, sim.physics_dt, sim.control_dt
        last = min(k1, n_steps - 1)  # the last tick of the run has no physics
        rows = max(0, last - k0) * sub
        w = np.zeros((rows, 6)) if self.wrench is not None else None
        tau = np.zeros((rows, sim.plant.nv)) if self.torque is not None else None
        done = k1
        i = 0
        fw, ft = self.wrench, self.torque
        try:
            for k in range(k0, last):
                t = k * dt
                for s in range(sub):
                    if w is not None and fw is not None:
                        w[i] = fw(t + s * h)
                    if tau is not None and ft is not None:
                        tau[i] = ft(t + s * h)
                    i += 1
        except KeyboardInterrupt:
            done = k0 + i // sub
            self.interrupted = True
        plant.set_disturbance_samples(k0, w, tau)
        return done

    interrupted = False


def _python_tick(sim: Any, log: Any) -> tuple[Callable[..., np.ndarray], list[int]]:
    """A law written in Python, called back each tick: it writes its states and aims into the row itself."""
    ctrl = sim.controller
    rows, split = log.rows, log.split
    states = tuple(ctrl.state_views().values())
    first = _first_state_column(log)
    f_des, reference = ctrl.f_des, ctrl.reference_position
    last = [0]

    def tick(k: int, q: np.ndarray, v: np.ndarray, meas: np.ndarray) -> np.ndarray:
        last[0] = k
        row = rows[k]
        if states:
            np.concatenate(states, out=row[first:split])
        tau = ctrl.torque(q, v, meas)
        row[split : split + 6] = f_des
        row[split + 6 : split + 9] = reference()
        return np.asarray(tau, dtype=float)

    return tick, last


def _first_state_column(log: Any) -> int:
    return int(log.columns["ee_vel"].stop)


def build_plant(sim: Any, q: np.ndarray, v: np.ndarray) -> Any:
    """The compiled plant of a prepared simulator, at state ``(q, v)``, its sensor reset."""
    core = _loader.core()
    assert core is not None
    plant = core.Plant(core.Dynamics(ho.model_archive(sim.plant.model)), plant_spec(sim))
    plant.set_state(np.asarray(q, dtype=float), np.asarray(v, dtype=float))
    plant.reset_sensor()
    return plant


def build_law(law: Any, n_ticks: int, **options: Any) -> Any:
    """The compiled law of a (reset) shipped Python law, in the same state."""
    core = _loader.core()
    assert core is not None
    compiled = core.Law(core.Dynamics(ho.model_archive(law.robot.model)), ho.law_spec(law, n_ticks, **options))
    ho.load_state(compiled, ho.law_state(law))
    return compiled


def run(
    sim: Any,
    log: Any,
    q: np.ndarray,
    v: np.ndarray,
    n_steps: int,
    *,
    meta: dict[str, Any] | None = None,
    progress: bool = False,
) -> Any:
    """The loop of :meth:`Simulator.run <defic_arm.simulator.Simulator.run>`, compiled; returns its Trajectory.

    Called by ``Simulator.run`` after its set-up (the law and the sensor reset, ``log`` allocated), with the
    start state ``(q, v)``.

    Raises:
        SimulationDivergedError: As the Python loop, with the same message and partial trajectory.
        SimulationInterruptedError: Ctrl-C (looked at every :data:`POLL_TICKS` ticks), or a callable input
            that raised ``KeyboardInterrupt``.
    """
    from defic_arm.simulator import diverged_error  # the one message of both loops (it imports this module)

    core = _loader.core()
    assert core is not None
    ctrl = sim.controller
    plant = build_plant(sim, q, v)
    spec = plant_spec(sim)
    samples = _Samples(sim, spec)
    compiled = ho.law_unsupported(ctrl) is None
    law: Any
    last = [0]
    if compiled:
        law = build_law(ctrl, n_steps)
    else:
        law, last = _python_tick(sim, log)
    dt = sim.control_dt
    axis = np.asarray(ctrl.tool_axis(), dtype=float)
    max_speed2 = min(sim.max_speed, 1e150) ** 2
    first = _first_state_column(log)
    bar = _progress_bar(n_steps, progress)
    done_ticks = [0]

    def update(k: int) -> None:
        if bar is not None:
            bar.update(k - done_ticks[0])
            done_ticks[0] = k

    k = 0
    try:
        while True:
            k1 = min(n_steps, k + BLOCK_TICKS) if samples.per_block else n_steps
            whole = samples.feed(plant, k, k1, n_steps)
            try:
                status, kk, error = core.run_block(
                    plant,
                    law,
                    log.rows,
                    log.tau,
                    first,
                    log.split,
                    n_steps,
                    dt,
                    axis,
                    max_speed2,
                    k,
                    whole,
                    POLL_TICKS,
                    update if bar is not None else None,
                )
            except KeyboardInterrupt as err:  # raised by a law written in Python
                _interrupted(sim, log, last[0], meta, err)
            if status == core.RUN_FINISHED:
                break
            if status == core.RUN_DIVERGED:
                _store(law, ctrl, compiled)
                raise diverged_error(sim, log, kk, np.asarray(plant.v), meta)
            if status == core.RUN_INTERRUPTED:
                _store(law, ctrl, compiled)
                _interrupted(sim, log, kk, meta, KeyboardInterrupt())
            if status == core.RUN_ERROR:  # pragma: no cover - run_block raises rather than report
                raise RuntimeError(error)
            k = kk
            if samples.interrupted:
                _store(law, ctrl, compiled)
                _interrupted(sim, log, k, meta, KeyboardInterrupt())
    finally:
        if bar is not None:
            bar.close()
    _store(law, ctrl, compiled)
    return log.trajectory(n_steps, sim, meta)


def _store(law: Any, ctrl: Any, compiled: bool) -> None:
    if compiled:
        ho.store_state(law, ctrl)


def _interrupted(sim: Any, log: Any, k: int, meta: dict[str, Any] | None, err: BaseException) -> None:
    from defic_arm.simulator import interrupted_error

    raise interrupted_error(sim, log, k, meta) from err


def _progress_bar(total: int, enabled: bool) -> Any:
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="tick", desc="simulating (compiled)", leave=False)
