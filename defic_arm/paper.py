"""The paper's 1-DOF experiments (Table I, Fig. 5, Fig. 6) and the closed-form numbers they must show.

All runs use ``robots/rail_1dof.toml`` (Table I on a compliant wall) through the same n-DOF code as the arms.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

from defic_arm.errors import ConfigError, SimulationDivergedError
from defic_arm.experiment import build
from defic_arm.files import check_output_folder
from defic_arm.scenario import Scenario, shipped_scenario
from defic_arm.trajectory import Trajectory


@dataclass(frozen=True)
class TableI:
    """The paper's simulation parameters (Table I) and the rail's gap (Fig. 4)."""

    m_hat: float = 5.0  # [kg]
    b_hat: float = 25.0  # [N s/m]
    K_I: float = 115.0  # [1/s]
    f_des: float = -5.0  # [N], along +x (toward the wall)
    restitution: float = 0.597
    dT: float = 1e-3  # [s]
    gap: float = 0.28  # [m]


@dataclass(frozen=True)
class ClosedForm:
    """What the laws predict on the rail, from Table I alone (see NOTES section 4)."""

    defic_acceleration: float  # [m/s^2], -f_des / m_hat
    defic_impact_time: float  # [s], sqrt(2 gap / a)
    defic_impact_speed: float  # [m/s], a * t
    ad_terminal_velocity: float  # [m/s], |f_des| / b_hat
    ad_time_constant: float  # [s], m_hat / b_hat
    ad_impact_time: float  # [s], gap / v_T + tau: x(t) = v_T (t - tau (1 - exp(-t / tau))) = gap, exp(-t/tau) ~ 0
    fic_force_slope: float  # [N/s], K_I |f_des|: f = |f_des| + K_I |f_des| t in free motion
    fic_impact_time: float  # [s], root of x(t) = gap with x = t^2/2 |f_des|/m + K_I |f_des| t^3 / (6 m)
    fic_impact_speed: float  # [m/s]
    dob_cutoff: float  # [rad/s], K_I: Q(s) = K_I / (s + K_I), (9)


def closed_form(p: TableI = TableI()) -> ClosedForm:
    """The closed-form predictions for Table I."""
    a = -p.f_des / p.m_hat
    t_hit = math.sqrt(2.0 * p.gap / a)
    f0, slope = abs(p.f_des), p.K_I * abs(p.f_des)
    # FIC free motion: m x'' = f0 + slope t  ->  x = f0 t^2 / (2m) + slope t^3 / (6m)
    lo, hi = 0.0, 10.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        x = f0 * mid**2 / (2 * p.m_hat) + slope * mid**3 / (6 * p.m_hat)
        lo, hi = (mid, hi) if x < p.gap else (lo, mid)
    t_fic = 0.5 * (lo + hi)
    v_fic = (f0 * t_fic + slope * t_fic**2 / 2) / p.m_hat
    return ClosedForm(
        defic_acceleration=a,
        defic_impact_time=t_hit,
        defic_impact_speed=a * t_hit,
        ad_terminal_velocity=abs(p.f_des) / p.b_hat,
        ad_time_constant=p.m_hat / p.b_hat,
        ad_impact_time=p.gap * p.b_hat / abs(p.f_des) + p.m_hat / p.b_hat,
        fic_force_slope=slope,
        fic_impact_time=t_fic,
        fic_impact_speed=v_fic,
        dob_cutoff=p.K_I,
    )


#: The curves of each figure, by controller registry name.
FIGURES: dict[int, tuple[str, ...]] = {5: ("fic", "defic"), 6: ("defic", "defic_ad")}


def rail_scenario(overrides: list[str] | None = None) -> Scenario:
    """``robots/rail_1dof.toml`` with optional ``section.key=value`` overrides."""
    return Scenario.from_file(shipped_scenario("rail_1dof"), overrides)


def run_rail(controller: str, overrides: list[str] | None = None) -> Trajectory:
    """Run one law on the rail.

    A run that diverges (FIC, thrown off the wall) returns its partial trajectory with
    ``meta["diverged_at"]`` [s] and ``meta["diverged"]`` (the message).
    """
    experiment = build(rail_scenario(overrides), controller=controller)
    try:
        return experiment.run()
    except SimulationDivergedError as err:
        traj = err.trajectory
        traj.meta.update(diverged_at=err.time, diverged=str(err))
        return traj


def run_figure(figure: int, overrides: list[str] | None = None) -> dict[str, Trajectory]:
    """The curves of Fig. 5 (FIC vs DEFIC) or Fig. 6 (DEFIC without and with active damping)."""
    if figure not in FIGURES:
        raise ConfigError(f"the paper has figures {', '.join(map(str, FIGURES))} to reproduce, not {figure!r}")
    return {name: run_rail(name, overrides) for name in FIGURES[figure]}


def write_figure(
    figure: int,
    out: str | os.PathLike[str],
    overrides: list[str] | None = None,
    curves: dict[str, Trajectory] | None = None,
) -> list[Path]:
    """Write ``OUT/<controller>.npz`` for each curve of a figure and ``OUT/fig<N>.png``; return the paths.

    The curves are run (with ``overrides``) unless given.
    """
    from defic_arm.viz.plots import plot_paper_figure, save_figure

    out = check_output_folder(out)
    curves = curves if curves is not None else run_figure(figure, overrides)
    paths = [traj.save(out / f"{name}.npz") for name, traj in curves.items()]
    paths.append(save_figure(plot_paper_figure(curves, title=_TITLES[figure]), out / f"fig{figure}.png"))
    return paths


_TITLES = {
    5: "Fig. 5: force integral control (2) vs DEFIC (4)",
    6: "Fig. 6: DEFIC (4) without and with active damping (12)",
}


def comparison(curves: dict[str, Trajectory], p: TableI = TableI()) -> list[tuple[str, float, float | None]]:
    """Table I's predictions beside the simulation, for the laws among ``curves``: ``(quantity, closed form, run)``."""
    from defic_arm.analysis import free_acceleration, summarize

    cf = closed_form(p)
    rows: list[tuple[str, float, float | None]] = []
    if "defic" in curves:
        d = curves["defic"]
        s = summarize(d)
        accel = free_acceleration(d, 0.1, 0.7)
        rows += [
            (
                "DEFIC free-motion acceleration [m/s^2]",
                cf.defic_acceleration,
                float(accel.mean()) if accel.size else None,
            ),
            ("DEFIC impact time [s]", cf.defic_impact_time, s.impact_time),
            ("DEFIC impact speed [m/s]", cf.defic_impact_speed, s.impact_speed),
            ("DEFIC final contact force [N]", abs(p.f_des), s.final_force),
        ]
    if "defic_ad" in curves:
        s = summarize(curves["defic_ad"])
        rows += [
            ("DEFIC + active damping impact speed (terminal velocity) [m/s]", cf.ad_terminal_velocity, s.impact_speed),
            ("DEFIC + active damping impact time [s]", cf.ad_impact_time, s.impact_time),
            ("DEFIC + active damping final contact force [N]", abs(p.f_des), s.final_force),
        ]
    if "fic" in curves:
        s = summarize(curves["fic"])
        rows += [
            ("FIC impact time [s]", cf.fic_impact_time, s.impact_time),
            ("FIC impact speed [m/s]", cf.fic_impact_speed, s.impact_speed),
        ]
    return rows


def report(figure: int, curves: dict[str, Trajectory]) -> str:
    """The closed-form numbers beside the simulated ones, as an aligned table (what ``defic-arm paper`` prints)."""
    rows = comparison(curves)
    width = max(len(r[0]) for r in rows)
    p = TableI()
    table = (
        f"m = m_hat = {p.m_hat:g} kg, K_I = {p.K_I:g} 1/s, f_des = {p.f_des:g} N, gap {p.gap:g} m, "
        f"dT = {p.dT * 1e3:g} ms"
    )
    lines = [_TITLES[figure], f"Table I ({table}): closed form beside simulation", ""]
    lines.append(f"{'quantity':<{width}}  {'closed form':>11}  {'simulated':>9}")
    for name, analytic, simulated in rows:
        sim = "-" if simulated is None else f"{simulated:9.4f}"
        lines.append(f"{name:<{width}}  {analytic:11.4f}  {sim:>9}")
    for name, traj in curves.items():
        if "diverged_at" in traj.meta:
            lines.append(f"{name}: thrown off the wall, the run stopped at {traj.meta['diverged_at']:.3f} s")
    return "\n".join(lines)
