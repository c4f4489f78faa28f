"""The rail's stability map over (m / m_hat, K_I) on the stiff wall, the sampled linear model's boundary beside it.

The case: the paper's rail (``robots/rail_1dof.toml``, Table I: DEFIC (4), ``m_hat = 5 kg``, ``f_des = -5 N``,
the 1e7 N/m wall of restitution 0.597 reached from 0.28 m), with a true mass that differs from the nominal
one. A ratio ``m / m_hat`` above one is a heavier cart (``robot.payload_mass = m_hat (r - 1)``: the law keeps
Table I's model), below one a heavier model (``nominal.mass_scale = 1 / r``: the cart keeps its 5 kg). Each
run is classed by its outcome after ``duration`` seconds (:mod:`defic_arm.sweep.runner`).

Two boundaries:

- **simulated**: for each ratio, the highest gain of the grid that settles with every gain below it settling
  too (:attr:`MassMap.simulated`);
- **linear**: the gain at which the sampled linear model of the loop *while the cart presses on the wall*
  (:mod:`~defic_arm.studies.rail_model`, with that ratio's masses and wall damping) reaches spectral radius
  one (:func:`~defic_arm.studies.sensor_stability.sampled_limit`): the small-signal limit.

What the map shows (``mass_map()``; the notebook ``notebooks/10_stability_maps.ipynb`` asserts it on a small
grid): free motion is DEFIC's nominal one whatever the mass (1 m/s^2), and the pressed loop stays linearly
stable up to several hundred per second at every ratio (959 at ``m / m_hat = 1``, 618 at 1.6, 499 at 2). But
each impact leaves the momentum term short by ``(m - m_hat) dv``: a cart heavier than its model is pushed off
harder than it came, and each bounce is faster than the last (:func:`bounces`, ``m = 8 kg``, ``K_I = 115``:
impacts at 0.748, 1.129, 1.60 m/s, the actuator pushing away at -387, -532 N ...). A model heavier than the
cart settles at every gain up to 460 to 680 per second; one lighter than the cart by a tenth or more hardly
ever does: the boundary that matters is ``m / m_hat = 1``, far below the linear one.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from defic_arm.errors import ConfigError
from defic_arm.experiment import build
from defic_arm.paper import rail_scenario
from defic_arm.scenario import Scenario
from defic_arm.sensor import SensorSpec
from defic_arm.studies.rail_model import rail_loop
from defic_arm.studies.sensor_stability import sampled_limit
from defic_arm.validation import positive

#: Mass ratios ``m / m_hat`` of the map by default.
RATIOS: tuple[float, ...] = (0.5, 0.625, 0.8, 1.0, 1.1, 1.25, 1.6, 2.0)

#: Gains of the map by default: 12 from 20 to 1500 [1/s], geometrically.
GAINS: tuple[float, ...] = tuple(float(f"{g:.4g}") for g in np.geomspace(20.0, 1500.0, 12))

#: The name of the ratio's column in :attr:`MassMap.table`.
RATIO_COLUMN = "m_over_m_hat"


def ratio_values(ratio: float, m_hat: float = 5.0) -> dict[str, float]:
    """The scenario values that make ``m / m_hat = ratio`` on the rail (module docstring)."""
    ratio = positive("m / m_hat", ratio)
    if ratio >= 1.0:
        return {"robot.payload_mass": float(f"{m_hat * (ratio - 1.0):.12g}"), "nominal.mass_scale": 1.0}
    return {"robot.payload_mass": 0.0, "nominal.mass_scale": float(f"{1.0 / ratio:.12g}")}


def base_scenario(duration: float) -> Scenario:
    """Table I's rail, its runs ``duration`` seconds long."""
    return rail_scenario().replace(simulation={"duration": positive("duration", duration)})


def linear_limit(ratio: float, sensor: SensorSpec | None = None) -> float:
    """The sampled linear model's highest stable gain at this mass ratio, pressing on the wall [1/s]."""
    values = ratio_values(ratio)
    scenario = rail_scenario().replace(
        robot={"payload_mass": values["robot.payload_mass"]}, nominal={"mass_scale": values["nominal.mass_scale"]}
    )
    return sampled_limit(sensor or SensorSpec(), rail_loop(build(scenario)))


@dataclass(frozen=True)
class MassMap:
    """The rail's map over (m / m_hat, K_I).

    Attributes:
        ratios: The mass ratios.
        gains: The gains.
        table: The sweep's table, with the ratio's column :data:`RATIO_COLUMN` added.
        simulated: For each ratio, the highest gain that settles with every lower one (``None``: the lowest
            does not).
        linear: For each ratio, the sampled linear model's limit [1/s].
        duration: The runs' length [s].
    """

    ratios: tuple[float, ...]
    gains: tuple[float, ...]
    table: Any = field(repr=False)
    simulated: tuple[float | None, ...]
    linear: tuple[float, ...]
    duration: float

    def outcome(self, ratio: float, K_I: float) -> str:
        """The outcome class of one run of the map."""
        from defic_arm.sweep import column

        r, K, c = (
            column(self.table, RATIO_COLUMN),
            column(self.table, "controller.K_I"),
            column(self.table, "outcome_class"),
        )
        at = np.nonzero(np.isclose(r, ratio) & np.isclose(K, K_I))[0]
        if at.size == 0:
            raise ConfigError(f"the map has no run at m / m_hat = {ratio:g}, K_I = {K_I:g}")
        return str(c[at[0]])

    def figure(self, *, metric: str | None = "contact_losses", figure: Any = None) -> Any:
        """The map: outcome classes, ``metric`` as contours, the simulated and the linear boundaries."""
        from defic_arm.viz.maps import stability_map

        xs = np.array(self.ratios)
        return stability_map(
            self.table,
            RATIO_COLUMN,
            "controller.K_I",
            metric=metric,
            boundaries={
                "sampled linear model, pressed on the wall": (xs, self.linear),
                "simulated: highest K_I that settles": (xs, [np.nan if s is None else s for s in self.simulated]),
            },
            log_y=True,
            title=f"DEFIC on the rail (Table I, 1e7 N/m wall): outcome after {self.duration:g} s",
            figure=figure,
        )


def mass_map(
    ratios: Sequence[float] = RATIOS,
    gains: Sequence[float] = GAINS,
    *,
    duration: float = 5.0,
    workers: int | None = None,
    scheduler: Any = None,
    backend: Any = None,
    out: Any = None,
    progress: bool = False,
) -> MassMap:
    """Run the map (module docstring): a sweep of the ratios' points against a grid of ``K_I``.

    ``workers``, ``scheduler``, ``backend``, ``out``, ``progress``: as for :func:`defic_arm.sweep.sweep`.
    """
    import pyarrow as pa

    from defic_arm.sweep import column, sweep
    from defic_arm.sweep.table import highest_settled

    ratios = tuple(float(r) for r in ratios)
    gains = tuple(sorted(float(g) for g in gains))
    base = base_scenario(duration)
    m_hat = rail_loop(build(base)).mass_hat
    table = sweep(
        base,
        {"controller.K_I": list(gains)},
        points=[ratio_values(r, m_hat) for r in ratios],
        workers=workers,
        scheduler=scheduler,
        backend=backend,
        out=out,
        progress=progress,
    )
    payload, scale = column(table, "robot.payload_mass"), column(table, "nominal.mass_scale")
    ratio = np.round((m_hat + payload) / (m_hat * scale), 9)
    table = table.append_column(RATIO_COLUMN, pa.array(ratio.tolist(), type=pa.float64()))
    simulated = highest_settled(table, RATIO_COLUMN, ratios)
    linear = tuple(linear_limit(r) for r in ratios)
    return MassMap(ratios, gains, table, simulated, linear, duration)


#: How long after an impact the actuator's push is looked at [s].
PUSH_WINDOW = 0.05


@dataclass(frozen=True)
class Impact:
    """One impact of the cart on the wall.

    Attributes:
        time: When the contact began [s].
        speed: The cart's speed toward the wall just before [m/s].
        actuator_force: The actuator's strongest push away from the wall (< 0) in the :data:`PUSH_WINDOW` after the
            contact began [N]: the answer of the force integral and the momentum term to the impact.
    """

    time: float
    speed: float
    actuator_force: float


def bounces(ratio: float = 1.6, K_I: float = 115.0, duration: float = 8.0) -> list[Impact]:
    """The impacts of one run at this mass ratio and gain (the note of the module docstring)."""
    from defic_arm.errors import SimulationDivergedError

    values = ratio_values(ratio)
    scenario = base_scenario(duration).replace(
        robot={"payload_mass": values["robot.payload_mass"]},
        nominal={"mass_scale": values["nominal.mass_scale"]},
        controller={"K_I": float(K_I)},
    )
    experiment = build(scenario)
    try:
        traj = experiment.run()
    except SimulationDivergedError as err:
        traj = err.trajectory
    touching = traj.f_normal > 0
    starts = np.nonzero(touching[1:] & ~touching[:-1])[0] + 1
    window = max(1, round(PUSH_WINDOW / traj.dt))
    return [Impact(float(traj.t[k]), float(traj.v[k - 1, 0]), float(traj.tau[k : k + window, 0].min())) for k in starts]


__all__ = [
    "GAINS",
    "PUSH_WINDOW",
    "RATIOS",
    "RATIO_COLUMN",
    "Impact",
    "MassMap",
    "base_scenario",
    "bounces",
    "linear_limit",
    "mass_map",
    "ratio_values",
]
