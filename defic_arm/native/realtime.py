"""The compiled law alone, as a real robot's 1 kHz loop calls it, and the compiled plant stepped from outside.

A robot's controller reads the joint state and the force/torque sensor, measures the time since its last
tick, and sends a torque::

    law = CompiledLaw.from_experiment(build(load_scenario("panda_wall")))
    while running:
        q, v = robot.read_state()
        wrench = robot.read_wrench()        # world-aligned, about the contact frame (defic_arm.conventions)
        now = time.perf_counter()
        tau = law(q, v, wrench, now - last)  # the measured period, jitter and all
        last = now
        robot.send_torque(tau)

:class:`CompiledLaw` is the same compiled law as the simulation's (:mod:`defic_arm.native.engine`), built once
from a shipped law after its :meth:`~defic_arm.controllers.base.Controller.reset` (which lays the task out):

- its inputs are ``q``, ``v``, the measured wrench and the measured period; every integral advances by that
  period, and the task's clock (the force profile, the path's references) is the sum of the periods;
- its torque limit is the one the law was built with (``torque_limit``), never set from outside;
- the tool's weight is subtracted on the controller's side, from the law's own kinematics (``tool_mass``,
  ``tool_com``): the raw sensor reading goes in;
- nothing passes from one call to the next through Pinocchio's ``Data``: each call computes what it needs from
  its inputs and the law's own state (its integrators and clock, :attr:`CompiledLaw.states`).

With the period equal to the control period and the wrench the simulator's measured one, it computes the
simulation's torques to the last bit (``tests/test_native_robot_loop.py``).

:class:`CompiledPlant` is the simulator's plant on its own (contact, stops, friction, sensor, ABA), stepped one
control period at a time by a torque from outside: the other side of ``examples/hardware_loop.py``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from defic_arm.controllers.base import Controller
from defic_arm.errors import ConfigError
from defic_arm.experiment import Experiment
from defic_arm.native import _loader, engine
from defic_arm.native import handover as ho
from defic_arm.sensor import GRAVITY

#: Seconds of the force profile sampled ahead when a law is built (held at its last value after that).
DEFAULT_HORIZON = 600.0


def _core() -> Any:
    core = _loader.core()
    if core is None:
        raise ConfigError(f"the compiled law needs the compiled module: {engine.status()}")
    return core


class CompiledLaw:
    """A shipped law, compiled, called as ``tau = law(q, v, wrench, period)`` (module docstring).

    Args:
        law: A shipped law (:data:`~defic_arm.native.handover.COMPILED_LAWS`); it is reset at ``(q0, v0)``.
        q0: The configuration the run starts from (the task is laid out from it).
        v0: The start velocity (zeros by default).
        horizon: Seconds of the force profile to sample [s].
        tool_mass: The tool's estimated mass [kg] beyond the sensor, whose weight the law subtracts from the
            wrench it is given (0: the reading is already compensated, or there is no tool).
        tool_com: The tool's estimated centre of mass (3,) in the sensor frame [m].
        gravity: Gravity (3,) in world axes [m/s^2].

    Raises:
        ConfigError: The compiled module is not available, or the law is not one it runs.
    """

    def __init__(
        self,
        law: Controller,
        q0: np.ndarray,
        v0: np.ndarray | None = None,
        *,
        horizon: float = DEFAULT_HORIZON,
        tool_mass: float = 0.0,
        tool_com: np.ndarray | None = None,
        gravity: np.ndarray | None = None,
    ) -> None:
        core = _core()
        why = ho.law_unsupported(law)
        if why:
            raise ConfigError(f"CompiledLaw runs the shipped laws only: {why}")
        nv = law.robot.nv
        law.reset(np.asarray(q0, dtype=float), np.zeros(nv) if v0 is None else np.asarray(v0, dtype=float))
        spec = ho.law_spec(law, round(horizon / law.dt) + 1, measured_clock=True)
        if tool_mass:
            com = np.zeros(3) if tool_com is None else tool_com
            spec["tool_compensation"] = ho.tool_compensation(
                tool_mass, com, np.array(GRAVITY if gravity is None else gravity)
            )
        self.law = law
        self.dt = law.dt
        self.nv = nv
        self.limit = None if law.limit is None else law.limit.copy()
        self._compiled = core.Law(core.Dynamics(ho.model_archive(law.robot.model)), spec)
        ho.load_state(self._compiled, ho.law_state(law))
        self._tau = np.zeros(nv)
        self._q = np.zeros(law.robot.nq)
        self._v = np.zeros(nv)
        self._w = np.zeros(6)

    @classmethod
    def from_experiment(cls, experiment: Experiment, **options: Any) -> CompiledLaw:
        """The experiment's law, from its start posture, the profile sampled over its duration and a margin.

        ``options`` go to the constructor (``tool_mass``, ``tool_com``, ``gravity``, ``horizon``).
        """
        options.setdefault("horizon", max(DEFAULT_HORIZON, experiment.duration + 1.0))
        return cls(experiment.controller, experiment.q0, **options)

    def __call__(self, q: np.ndarray, v: np.ndarray, wrench: np.ndarray, period: float) -> np.ndarray:
        """The torque (nv,) [N m] for this tick; advances the law by ``period`` [s].

        The returned array is the law's own buffer, rewritten by the next call: copy it to keep it.
        """
        self._q[:] = q
        self._v[:] = v
        self._w[:] = wrench
        self._compiled.torque_into(self._q, self._v, self._w, float(period), self._tau)
        return self._tau

    @property
    def states(self) -> dict[str, np.ndarray]:
        """Copies of the law's integrators, by the names of :meth:`Controller.states` (plus the clock ``t``)."""
        c = self._compiled
        out = {"z_force": c.z_force}
        for name, value in (("z_momentum", c.z_momentum), ("z_motion", c.z_motion), ("z_damping", c.z_damping)):
            if name in c.state_names:
                out[name] = value
        return out

    @property
    def time(self) -> float:
        """The law's clock: the sum of the periods it was given [s]."""
        return float(self._compiled.t)


class CompiledPlant:
    """The simulator's plant (contact, stops, friction, sensor, ABA), stepped by a torque from outside.

    Built from an :class:`~defic_arm.experiment.Experiment` (its plant, contact, sensor and physics step):
    :meth:`observe` gives what the robot's sensors read at this instant, :meth:`advance` applies a torque for
    one control period (its physics substeps).
    """

    def __init__(self, experiment: Experiment) -> None:
        _core()
        sim = experiment.simulator
        engine.standalone_plant_spec(sim, "CompiledPlant")
        self.sim = sim
        self.dt = sim.control_dt
        sim.sensor.reset()  # its noise generator from its seed
        self._plant = engine.build_plant(sim, experiment.q0, np.zeros(sim.plant.nv))
        self._ticks = 0
        self._noise_left = 0

    def observe(self) -> dict[str, Any]:
        """The state and the sensor's reading now: ``q``, ``v``, ``f_ext`` (true), ``f_meas`` (read), ``ee_pos``, ..."""
        sensor = self.sim.sensor
        if not sensor.ideal and self._noise_left == 0:  # noise in blocks, drawn as the Python sensor draws it
            draws = sum(1 for k in range(self._ticks, self._ticks + 1000) if k % sensor._hold_steps == 0)
            self._plant.set_noise(np.ascontiguousarray(sensor._rng.standard_normal((draws, 6))))
            self._noise_left = 1000
        out: dict[str, Any] = self._plant.observe()
        self._noise_left = max(0, self._noise_left - 1)
        return out

    def advance(self, tau: np.ndarray) -> None:
        """One control period under the torque ``tau`` (nv,) [N m], held (its physics substeps)."""
        self._plant.advance(np.asarray(tau, dtype=float), self._ticks)
        self._ticks += 1


__all__ = ["CompiledLaw", "CompiledPlant"]
