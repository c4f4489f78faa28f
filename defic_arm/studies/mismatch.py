"""Model mismatch on an arm: the paper's DOB claim that DEFIC behaves like its nominal model, against ``K_I``.

The plant and the controller's nominal model differ (:data:`MISMATCHES`): scaled link masses and inertias,
an unmodelled payload at the tool, the diagonal nominal inertia the paper suggests, no Coriolis model. For
each, :func:`ki_sweep` runs the Panda pressing on its wall (``robots/panda_wall.toml``, DEFIC with task-space
active damping) over a range of ``K_I`` and reports the steady force error and the settling time, in one of
two settings (:data:`SETTINGS`):

- ``"paper"``: the paper's free approach (no approach damping) and no motion task. The integral action leaves
  no steady error once it settles; what ``K_I`` buys is how fast the observer makes up for the mismatch:
  masses x0.7 need ``K_I >= 100`` to settle in 2 s, an unmodelled 1 kg payload settles at ``K_I = 25`` but
  chatters on the wall at ``K_I = 100``.
- ``"shipped"``: the scenario as shipped, approaching at 0.1 m/s with its motion subspace held. Every mismatch
  settles in under 0.8 s at every ``K_I`` from 10 to 200: a slow, damped touch leaves the observer little to
  make up for.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from defic_arm.errors import DeficArmError
from defic_arm.scenario import load_scenario

#: Each mismatch as changes to the scenario, by section (:meth:`defic_arm.scenario.Scenario.replace`).
MISMATCHES: dict[str, dict[str, dict[str, Any]]] = {
    "none": {},
    "masses x0.7": {"nominal": {"mass_scale": 0.7}},
    "masses x1.4": {"nominal": {"mass_scale": 1.4}},
    "payload 1 kg": {"robot": {"payload_mass": 1.0, "payload_com": (0.0, 0.0, 0.05)}},
    "diagonal inertia": {"controller": {"inertia": "diagonal"}},
    "no Coriolis": {"controller": {"coriolis": False}},
}


@dataclass(frozen=True)
class SweepPoint:
    """One run of a sweep.

    Attributes:
        mismatch: Key of :data:`MISMATCHES`.
        K_I: The gain [1/s].
        final_force_error: Mean normal force error over the last 10 % of the run [N].
        settling_time: When the normal force entered the 2 % band for good [s] (``None``: never).
        contact_losses: How often the tool left the surface after the first impact (chatter shows here).
        diverged: Whether the run diverged.
    """

    mismatch: str
    K_I: float
    final_force_error: float
    settling_time: float | None
    contact_losses: int
    diverged: bool


#: The two settings of :func:`ki_sweep`, as changes to ``panda_wall``.
SETTINGS: dict[str, dict[str, dict[str, Any]]] = {
    "paper": {"task": {"approach_speed": None}, "motion": {"enabled": False}},
    "shipped": {},
}


def ki_sweep(
    mismatch: str,
    gains: list[float],
    duration: float = 2.0,
    setting: str = "paper",
    *,
    workers: int | None = None,
    backend: Any = None,
) -> list[SweepPoint]:
    """Run the Panda on its wall under one mismatch for each ``K_I``, in one of :data:`SETTINGS`.

    The runs are one sweep over ``controller.K_I`` (:func:`defic_arm.sweep.sweep`): ``workers`` and ``backend``
    say where (default: one process a core, at most one a gain).
    """
    from defic_arm.sweep import sweep, table_rows

    changes: dict[str, dict[str, Any]] = {"simulation": {"duration": duration}}
    for section, values in (*SETTINGS[setting].items(), *MISMATCHES[mismatch].items()):
        changes.setdefault(section, {}).update(values)
    base = load_scenario("panda_wall").replace(**changes)
    table = sweep(
        base, {"controller.K_I": [float(K) for K in gains]}, controller="defic_ad", workers=workers, backend=backend
    )
    points = []
    for row in table_rows(table):
        if row["outcome_class"] == "error":
            raise DeficArmError(f"the run at K_I={row['controller.K_I']:g} failed: {row['message']}")
        points.append(
            SweepPoint(
                mismatch,
                float(row["controller.K_I"]),
                row["final_force_error"],
                row["settling_time"],
                row["contact_losses"],
                row["outcome"] == "diverged",
            )
        )
    return points
