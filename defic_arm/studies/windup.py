"""Torque limits and integrator windup on the rail.

The case: DEFIC with active damping (12) on the paper's rail, its actuator limited to 10 N. For the first
second an unmeasured 10 N pull away from the wall holds the cart (the actuator, saturated, just balances
it); then it lets go. Without anti-windup the force integral keeps integrating ``f_des`` while the cart is
held (``z_F`` reaches about ``-5 N s``), and after the release the saturated actuator drives the cart at
twice the nominal acceleration until that integral unwinds: the approach overshoots the designed terminal
velocity ``|f_des| / b_hat = 0.2 m/s``, reaching 0.71 m/s, and the impact is harder. With back-calculation
(:class:`defic_arm.controllers.base.Controller`, ``anti_windup``) the state stays consistent with the applied
torque, and the cart approaches at the designed speed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from defic_arm.analysis import Summary, summarize
from defic_arm.experiment import build
from defic_arm.paper import rail_scenario
from defic_arm.simulator import Disturbance, Simulator
from defic_arm.trajectory import Trajectory

LIMIT = 10.0  # [N] actuator limit
HOLD = 10.0  # [N] unmeasured pull away from the wall while held
RELEASE = 1.0  # [s]


@dataclass(frozen=True)
class WindupRun:
    """One run of the windup case.

    Attributes:
        anti_windup: Whether back-calculation was on.
        trajectory: The log.
        summary: Its metrics.
        z_force_at_release: The force integral when the hold ends [N s].
        approach_speed_max: Highest speed toward the wall before the impact [m/s].
    """

    anti_windup: bool
    trajectory: Trajectory
    summary: Summary
    z_force_at_release: float
    approach_speed_max: float


def _held(t: float) -> np.ndarray:
    return np.array([-HOLD, 0.0, 0.0]) if t < RELEASE else np.zeros(3)


def windup_run(anti_windup: bool, duration: float = 4.0) -> WindupRun:
    """Run the case with or without anti-windup."""
    scenario = rail_scenario().replace(
        simulation={"max_speed": 50.0, "torque_limit": LIMIT, "anti_windup": anti_windup}
    )
    ex = build(scenario, controller="defic_ad")
    sim = Simulator(
        ex.plant,
        ex.controller,
        ex.simulator.contact,
        physics_dt=ex.simulator.physics_dt,
        disturbance=Disturbance(wrench=_held),
        max_speed=50.0,
    )
    traj = sim.run(duration, meta={"study": "windup", "anti_windup": anti_windup})
    summary = summarize(traj)
    k = int(np.searchsorted(traj.t, RELEASE - 1e-9))
    before = traj.t < (summary.impact_time if summary.impact_time is not None else traj.t[-1])
    return WindupRun(
        anti_windup=anti_windup,
        trajectory=traj,
        summary=summary,
        z_force_at_release=float(traj.states["z_force"][k, 0]),
        approach_speed_max=float(traj.v[before, 0].max()),
    )
