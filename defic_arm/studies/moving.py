"""Force while moving: the shipped motion scenarios measured against the numbers they must reach.

:func:`report` runs, with no configuration beyond the shipped files:

- every path scenario (``panda_polish``, ``ur5_wipe``, ``xarm7_sphere``, ``panda_mesh``): over the working
  phase (from 1 s after the first contact) the normal-force RMS error, the path RMS and peak error, the tool
  axis's largest angle to the normal, the contact losses, the limits, and how long after the path's end every
  joint is below :data:`~defic_arm.analysis.REST_SPEED`;
- ``panda_wall`` for :data:`WALL_DURATION`: the largest joint speed after :data:`WALL_REST_AFTER`, and the limits;
- the impact of the controlled approach against the paper's free one (``task.approach_speed = "none"``);
- the rail's tracking response against the sampled loop's and the continuous transfer function, up to the
  cut-off ``K_I / 2 pi`` (:mod:`defic_arm.studies.tracking`).

Each :class:`Check` states its target, so that ``python -m defic_arm.studies.moving`` prints one table of
measured values beside the targets.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from defic_arm.analysis import summarize
from defic_arm.experiment import build
from defic_arm.scenario import load_scenario
from defic_arm.studies import tracking

#: The scenarios that slide the tool along a path while pressing.
PATH_SCENARIOS = ("panda_polish", "ur5_wipe", "xarm7_sphere", "panda_mesh")

#: How long the long ``panda_wall`` run lasts [s], and after when its joints must be at rest [s].
WALL_DURATION = 60.0
WALL_REST_AFTER = 3.0


@dataclass(frozen=True)
class Check:
    """One measured number and its target.

    Attributes:
        scenario: Where it was measured.
        quantity: What was measured, with its unit.
        value: The measurement.
        target: The bound it must meet, as text (``"<= 0.03"``).
        met: Whether it meets it.
    """

    scenario: str
    quantity: str
    value: float
    target: str
    met: bool

    def row(self) -> str:
        """The check as one aligned line."""
        mark = "ok" if self.met else "MISSED"
        return f"{self.scenario:<14} {self.quantity:<50} {self.value:>12.4g}  {self.target:<10} {mark}"


def _at_most(scenario: str, quantity: str, value: float | None, bound: float) -> Check:
    v = math.nan if value is None else float(value)
    return Check(scenario, quantity, v, f"<= {bound:g}", bool(v <= bound))


def _measured(scenario: str, quantity: str, value: float | None) -> Check:
    """A number reported beside the checks, with no target of its own."""
    return Check(scenario, quantity, math.nan if value is None else float(value), "(reported)", True)


def path_checks(name: str) -> list[Check]:
    """The working-phase measures of one path scenario (module docstring)."""
    ex = build(load_scenario(name))
    traj = ex.run()
    s = summarize(traj, ex.plant)
    return [
        _at_most(name, "normal-force RMS error / f_des", s.force_rms_error_rel, 0.03),
        _at_most(name, "path RMS error [m]", s.path_rms_error, 1e-3),
        _measured(name, "path peak error [m]", s.path_peak_error),
        _at_most(name, "tool axis to normal, largest [deg]", s.orientation_max_error, 2.0),
        _at_most(name, "contact losses while working", s.work_contact_losses, 0),
        _at_most(name, "time at a position limit [s]", s.time_at_position_limit, 0.0),
        _at_most(name, "largest joint speed / its limit", s.max_velocity_ratio, 1.0),
        _at_most(name, "joints at rest after the path's end [s]", s.rest_after_path, 1.0),
    ]


def wall_checks() -> list[Check]:
    """The long ``panda_wall`` run: at rest after :data:`WALL_REST_AFTER`, inside its limits throughout."""
    ex = build(load_scenario("panda_wall").replace(simulation={"duration": WALL_DURATION}))
    traj = ex.run()
    s = summarize(traj, ex.plant)
    late = np.abs(traj.v[traj.t >= WALL_REST_AFTER]).max()
    name = f"panda_wall {WALL_DURATION:g}s"
    return [
        _at_most(name, f"largest joint speed after {WALL_REST_AFTER:g} s [rad/s]", late, 1e-4),
        _at_most(name, "time at a position limit [s]", s.time_at_position_limit, 0.0),
        _at_most(name, "largest joint speed / its limit", s.max_velocity_ratio, 1.0),
    ]


def impact_checks(name: str = "panda_wall") -> list[Check]:
    """The peak contact force of the controlled approach, and of the paper's free one (no approach damping)."""
    scenario = load_scenario(name)
    peaks = {}
    for label, s in (("controlled", scenario), ("free", scenario.replace(task={"approach_speed": "none"}))):
        ex = build(s)
        summary = summarize(ex.run(), ex.plant)
        peaks[label] = (summary.peak_contact_force, summary.impact_speed)
    (controlled, v_c), (free, v_f) = peaks["controlled"], peaks["free"]
    return [
        _measured(name, f"peak contact force, approach at {v_c:.3g} m/s [N]", controlled),
        _measured(name, f"peak contact force, free approach at {v_f:.3g} m/s [N]", free),
        _at_most(name, "controlled / free peak contact force", controlled / free, 1.0),
    ]


def tracking_checks() -> list[Check]:
    """The rail's measured tracking response against the sampled loop's and ``G``, up to the cut-off."""
    points = tracking.measure(frequencies=(0.5, 1.0, 2.0, 5.0, 10.0, 15.0, 18.3))
    sampled = max(abs(p.magnitude_error_sampled or 0.0) for p in points)
    continuous = max(abs(p.magnitude_error) for p in points)
    return [
        _at_most("rail_tracking", "|measured| vs sampled |H|, 0.5-18.3 Hz", sampled, 0.05),
        _measured("rail_tracking", "|measured| vs continuous |G|, 0.5-18.3 Hz", continuous),
    ]


def report() -> list[Check]:
    """Every check of the module docstring, in order."""
    checks = [c for name in PATH_SCENARIOS for c in path_checks(name)]
    return checks + wall_checks() + impact_checks() + tracking_checks()


def main() -> int:
    """Print the table; the exit status is 1 if a target is missed."""
    checks = report()
    for c in checks:
        print(c.row())
    return 0 if all(c.met for c in checks) else 1


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())


__all__ = ["PATH_SCENARIOS", "Check", "impact_checks", "path_checks", "report", "tracking_checks", "wall_checks"]
