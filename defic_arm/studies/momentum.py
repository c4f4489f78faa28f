"""The paper's momentum term against the exact one, on every shipped arm scenario (NOTES section 3).

For each scenario :func:`compare` runs DEFIC with ``momentum="paper"`` (``1/2 int(Mdot qd)``) and
``momentum="exact"`` (``int(C^T qd)``) and reports the residual of the closed loop (17) during the approach
and in contact, with the contact force error (:func:`defic_arm.analysis.residual_phases`).
"""

from __future__ import annotations

from dataclasses import dataclass

from defic_arm.analysis import ResidualPhases, residual_phases, summarize
from defic_arm.experiment import build
from defic_arm.scenario import load_scenario

#: The shipped scenarios of arms.
ARM_SCENARIOS = ("panda_wall", "ur5_table", "kinova_table", "xarm7_table")


@dataclass(frozen=True)
class MomentumRow:
    """One scenario under one momentum form.

    Attributes:
        scenario: Its name.
        momentum: ``"paper"`` or ``"exact"``.
        residual: The residual of (17) and the force error, by phase.
        final_force_error: The summary's final normal force error [N].
    """

    scenario: str
    momentum: str
    residual: ResidualPhases
    final_force_error: float


def compare(scenarios: tuple[str, ...] = ARM_SCENARIOS, law: str = "defic") -> list[MomentumRow]:
    """Run each scenario with both momentum forms and measure them.

    ``law`` is plain DEFIC by default, without the motion task and the approach damping: the closed loop of
    ``defic_ad`` is (17) plus its damping ``B qd``, and a motion task adds its own terms, which would show in the
    residual of (17).
    """
    rows = []
    for name in scenarios:
        for momentum in ("paper", "exact"):
            scenario = load_scenario(name).replace(
                controller={"momentum": momentum}, motion={"enabled": False}, task={"approach_speed": None}
            )  # the paper's closed loop (17): no motion task, no approach damping in it
            ex = build(scenario, controller=law)
            traj = ex.run()
            rows.append(MomentumRow(name, momentum, residual_phases(ex.plant, traj), summarize(traj).final_force_error))
    return rows
