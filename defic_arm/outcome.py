"""The outcome of a run: one word for what happened, set from the run itself and the URDF's limits.

===================  ======================================================================================
outcome              when (checked in this order)
===================  ======================================================================================
``diverged``         the state became non-finite or faster than ``simulation.max_speed`` (the run stopped)
``interrupted``      the run was stopped by the user (Ctrl-C)
``limit reached``    a joint went beyond a URDF position limit (into the plant's stop) or above its velocity
                     limit at some sample
``lost contact``     the tool touched the surface, and is off it for the whole last quarter of the run (thrown off)
``settled``          the normal force within 2 % of the desired one from its settling time to the end
``bouncing``         not settled, and in contact at some time of the last quarter of the run, which it left and
                     touched again (or is off the surface between two touches at the end)
``not settled``      in contact at the end, the normal force outside 2 % of the desired one there
``no contact``       a surface task whose tool never touched the surface
``completed``        a run with no surface (free motion): nothing to settle
===================  ======================================================================================

The exit status of ``defic-arm simulate`` follows it (:data:`EXIT_STATUS`): 0 for the outcomes of a run
that did what the physics says (settled, not settled, bouncing, completed), non-zero for a run that a user
must look at.
"""

from __future__ import annotations

import numpy as np

from defic_arm.analysis import Summary
from defic_arm.trajectory import Trajectory

OUTCOMES: tuple[str, ...] = (
    "diverged",
    "interrupted",
    "limit reached",
    "lost contact",
    "settled",
    "bouncing",
    "not settled",
    "no contact",
    "completed",
)

#: Exit status of ``defic-arm simulate`` by outcome.
EXIT_STATUS: dict[str, int] = {
    "diverged": 1,
    "interrupted": 130,
    "limit reached": 3,
    "lost contact": 4,
    "no contact": 5,
    "bouncing": 0,
    "not settled": 0,
    "settled": 0,
    "completed": 0,
}


def classify(traj: Trajectory, summary: Summary) -> str:
    """The outcome of a run (module docstring)."""
    if "diverged_at" in traj.meta:
        return "diverged"
    if "interrupted_at" in traj.meta:
        return "interrupted"
    if summary.time_at_position_limit > 0 or summary.time_over_velocity_limit > 0:
        return "limit reached"
    if not traj.has_surface or summary.f_des_normal <= 0:
        return "completed"
    touching = traj.f_normal > 0
    if summary.impact_time is None:
        return "no contact"
    late = traj.t >= traj.t[0] + 0.75 * (traj.t[-1] - traj.t[0])
    late_touch = touching[late]
    if not touching[-1]:
        return "bouncing" if late_touch.any() else "lost contact"
    if summary.settling_time is not None:
        return "settled"
    if late_touch.size > 1 and np.any(late_touch[:-1] & ~late_touch[1:]):
        return "bouncing"
    return "not settled"


__all__ = ["EXIT_STATUS", "OUTCOMES", "classify"]
