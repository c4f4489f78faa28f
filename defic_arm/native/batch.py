"""Many independent runs of one experiment in one call, spread over threads: the sweep's inner loop.

Each run gets its own law (the experiment's law rebuilt with other gains), its own compiled plant and law (own
Pinocchio ``Model`` and ``Data``: nothing is shared between threads) and its own log; the C++ runs them over
``threads`` ``std::thread``\\ s with the GIL released, and each log becomes a
:class:`~defic_arm.trajectory.Trajectory` exactly as a single compiled run's (the same meta, the gains its own).
"""

from __future__ import annotations

import copy
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from defic_arm.controllers import make_controller
from defic_arm.errors import ConfigError, DeficArmError, SimulationDivergedError
from defic_arm.experiment import Experiment
from defic_arm.native import _loader, engine
from defic_arm.native import handover as ho
from defic_arm.sensor import ForceSensor
from defic_arm.simulator import _Log
from defic_arm.trajectory import Trajectory


@dataclass(frozen=True)
class BatchResult:
    """What :func:`run_batch` gives.

    Attributes:
        trajectories: One per run, in the order of the gains (a diverged run's is its partial trajectory).
        errors: Per run, ``None`` or the error that ended it.
        seconds: Wall-clock time of the compiled runs alone [s] (not the set-up in Python).
        physics_steps: Plant steps done by all runs together.
        threads: Threads used.
    """

    trajectories: list[Trajectory]
    errors: list[DeficArmError | None]
    seconds: float
    physics_steps: int
    threads: int

    @property
    def steps_per_second(self) -> float:
        """Robot-steps (plant steps) per wall-clock second over all runs."""
        return self.physics_steps / self.seconds if self.seconds > 0 else float("nan")


def _law_for(ex: Experiment, gains: Mapping[str, Any]) -> Any:
    sc = ex.scenario
    name = ex.controller.name
    built = dict(sc.controller.gains_for(name))
    built.update(gains)
    return make_controller(
        name,
        ex.controller.robot,
        ex.controller.task,
        ex.simulator.control_dt,
        motion=sc.motion.gains,
        torque_limit=sc.simulation.torque_limit,
        anti_windup=sc.simulation.anti_windup,
        **built,
    )


def run_batch(
    experiment: Experiment,
    gains: Sequence[Mapping[str, Any]],
    *,
    threads: int = 2,
    duration: float | None = None,
    pause: float = 0.0,
) -> BatchResult:
    """Run ``experiment`` once per entry of ``gains`` (each merged into its ``[controller]`` gains).

    ``pause`` [s] waits between the set-up in Python and the compiled runs: numpy's BLAS threads, woken by the
    set-up, spin for a while and would take a core from the runs (a benchmark waits them out).

    Raises:
        ConfigError: The compiled loop is not available, the law or the plant is not one it runs, or a
            disturbance is given as a Python function (sample it into a constant, or run the runs one by one).
    """
    core = _loader.core()
    if core is None:
        raise ConfigError(f"run_batch needs the compiled loop: {engine.status()}")
    base = experiment.simulator
    engine.standalone_plant_spec(base, "run_batch")
    duration = experiment.duration if duration is None else float(duration)
    n_steps = round(duration / base.control_dt) + 1
    q0, v0 = experiment.q0, np.zeros(base.plant.nv)
    jobs, sims, logs, laws, compiled = [], [], [], [], []
    meta_base = {
        "scenario": experiment.scenario.to_dict(),
        "scenario_name": experiment.scenario.name,
        "start_posture": experiment.start,
    }
    for g in gains:
        law = _law_for(experiment, g)
        why = ho.law_unsupported(law)
        if why:
            raise ConfigError(f"run_batch cannot compile the law: {why}")
        sim = copy.copy(base)
        sim.controller = law
        sim.sensor = ForceSensor(base.sensor.spec, base.control_dt)
        law.reset(q0, v0)
        sim.sensor.reset()
        log = _Log(n_steps, base.plant.nq, base.plant.nv, tuple(law.state_views()))
        log.rows.fill(0.0)  # the pages mapped now, not by the first write of a thread (faults serialize)
        log.tau.fill(0.0)
        plant = engine.build_plant(sim, q0, v0)
        if not sim.sensor.ideal:
            draws = sum(1 for k in range(n_steps) if k % sim.sensor._hold_steps == 0)
            plant.set_noise(np.ascontiguousarray(sim.sensor._rng.standard_normal((draws, 6))))
        cl = engine.build_law(law, n_steps)
        axis = np.asarray(law.tool_axis(), dtype=float)
        jobs.append(
            (
                plant,
                cl,
                log.rows,
                log.tau,
                int(log.columns["ee_vel"].stop),
                log.split,
                n_steps,
                base.control_dt,
                axis,
                min(base.max_speed, 1e150) ** 2,
            )
        )
        sims.append(sim)
        logs.append(log)
        laws.append(law)
        compiled.append(cl)
    if pause > 0:
        time.sleep(pause)
    start = time.perf_counter()
    results = core.run_jobs(jobs, threads)
    seconds = time.perf_counter() - start
    trajectories: list[Trajectory] = []
    errors: list[DeficArmError | None] = []
    steps = 0
    for (status, k, error), sim, log, law, cl in zip(results, sims, logs, laws, compiled, strict=True):
        ho.store_state(cl, law)
        meta = meta_base | {"batch_gains": law.gains}
        if status == core.RUN_ERROR:
            raise RuntimeError(f"a batch run failed in the compiled loop: {error}")
        if status == core.RUN_DIVERGED:
            traj = log.trajectory(k + 1, sim, meta)
            errors.append(
                SimulationDivergedError(
                    f"run diverged at control step {k}", time=k * sim.control_dt, step=k, trajectory=traj
                )
            )
            steps += (k + 1) * sim.substeps
        else:
            traj = log.trajectory(n_steps, sim, meta)
            errors.append(None)
            steps += (n_steps - 1) * sim.substeps
        trajectories.append(traj)
    return BatchResult(trajectories, errors, seconds, steps, int(threads))


__all__ = ["BatchResult", "run_batch"]
