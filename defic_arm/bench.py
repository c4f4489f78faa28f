"""The benchmark behind ``defic-arm bench``: the cost of one closed-loop tick beside the Pinocchio calls it makes.

All figures come from one process, timed side by side (medians over repeats), so their ratios hold on a
shared, noisy machine where the absolute numbers do not. Nothing here is a test.

The tick: the Panda of ``robots/panda_wall.toml`` pressing on the wall under DEFIC (paper momentum), with the
physics step equal to the control step (1 ms; a softer wall, 5e3 N/m, allows it) so that one tick is one of
each: control law, contact, ABA, integration. The calls: those the tick makes, each timed alone in a loop on
the same state.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from defic_arm.experiment import build
from defic_arm.robot import WORLD_ALIGNED
from defic_arm.scenario import Scenario, shipped_scenario

_TICK_SETTINGS = ["surface.stiffness=5e3", "simulation.physics_dt=1e-3", 'simulation.torque_limit="none"']


@dataclass(frozen=True)
class BenchReport:
    """Medians [us] of one run of the benchmark.

    Attributes:
        tick_us: One closed-loop tick, contact active, logging included.
        calls_us: Each Pinocchio call the tick makes, timed alone.
        calls_total_us: Their sum: the floor a tick cannot go below.
        ratio: ``tick_us / calls_total_us`` (target: <= 1.5).
        shipped_period_us: One 1 ms control period of the shipped scenario (5 physics steps of 0.2 ms).
        realtime_factor: Simulated time per wall-clock time for the shipped scenario at 1 kHz control.
    """

    tick_us: float
    calls_us: dict[str, float]
    calls_total_us: float
    ratio: float
    shipped_period_us: float
    realtime_factor: float

    def to_dict(self) -> dict[str, Any]:
        """Plain data."""
        return asdict(self)

    def table(self) -> str:
        """A readable report."""
        lines = ["Pinocchio calls of one tick (median, us):"]
        lines += [f"  {name:<28} {us:7.2f}" for name, us in self.calls_us.items()]
        lines += [
            f"  {'sum':<28} {self.calls_total_us:7.2f}",
            f"closed-loop tick (control + contact + ABA + integration): {self.tick_us:.2f} us",
            f"ratio tick / calls: {self.ratio:.2f} (target <= 1.5)",
            f"shipped panda_wall scenario: {self.shipped_period_us:.1f} us per 1 ms control period "
            f"(5 physics steps), real-time factor {self.realtime_factor:.1f}x at 1 kHz",
        ]
        return "\n".join(lines)


def _median_us(fn: Callable[[], Any], n: int, repeats: int) -> float:
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(n):
            fn()
        samples.append((time.perf_counter() - start) / n * 1e6)
    return statistics.median(samples)


def run_benchmark(ticks: int = 3000, repeats: int = 5) -> BenchReport:
    """Run the benchmark (about ``repeats * ticks * 60 us`` of work)."""
    ex = build(Scenario.from_file(shipped_scenario("panda_wall"), _TICK_SETTINGS))
    settle = ex.run()  # press on the wall first: the timed ticks start in contact
    q, v = settle.q[-1].copy(), settle.v[-1].copy()
    if settle.f_normal[-1] <= 0:
        raise RuntimeError("the benchmark's Panda is not in contact after settling")  # pragma: no cover
    duration = ticks * ex.simulator.control_dt
    tick_samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        traj = ex.simulator.run(duration, q, v)
        tick_samples.append((time.perf_counter() - start) / len(traj) * 1e6)
        assert traj.f_normal.min() > 0, "contact must stay active during the timed ticks"
    tick_us = statistics.median(tick_samples)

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
    calls_us = {name: _median_us(fn, ticks, repeats) for name, fn in calls.items()}
    total = sum(calls_us.values())

    shipped = build(Scenario.from_file(shipped_scenario("panda_wall")))
    period_samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        traj = shipped.simulator.run(duration, shipped.q0)
        period_samples.append((time.perf_counter() - start) / len(traj) * 1e6)
    period_us = statistics.median(period_samples)
    return BenchReport(
        tick_us=tick_us,
        calls_us=calls_us,
        calls_total_us=total,
        ratio=tick_us / total,
        shipped_period_us=period_us,
        realtime_factor=shipped.simulator.control_dt * 1e6 / period_us,
    )
