"""The Panda on its wall: a stability map over the wall's stiffness and ``K_I``.

The case: ``robots/panda_wall.toml`` (the Panda pressing 10 N on a wall in front of its tool, DEFIC (16) with
its motion subspace held, approaching at 0.1 m/s), the wall's stiffness ``surface.stiffness`` and the gain
``controller.K_I`` swept, each run's physics step chosen for its stiffness (``simulation.physics_dt =
"auto"``, :mod:`defic_arm.scenario`). ``setting="paper"`` runs it as the paper would: a free approach and no
motion task (:data:`defic_arm.studies.mismatch.SETTINGS`).

What it shows as shipped (``stiffness_map()``; the notebook ``notebooks/10_stability_maps.ipynb`` asserts it on
a small grid): the damped approach and the motion task make the gain nearly irrelevant over more than two
decades: every gain from 10 to 2000 per second settles on walls of 1e4 to 1e6 N/m, within 0.53 to 0.67 s. At
5000 per second the arm is driven into its joint limits on every wall; on the 1e7 N/m wall the contact
chatters from 1000 per second on (53 contact losses in 2 s) and settles up to 200.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from defic_arm.errors import ConfigError
from defic_arm.scenario import Scenario, load_scenario
from defic_arm.validation import positive

#: Wall stiffnesses of the map by default [N/m].
STIFFNESSES: tuple[float, ...] = (1e4, 1e5, 1e6, 1e7)

#: Gains of the map by default [1/s].
GAINS: tuple[float, ...] = (10.0, 50.0, 200.0, 1000.0, 2000.0, 5000.0)


def base_scenario(setting: str = "shipped", duration: float = 2.0) -> Scenario:
    """``panda_wall`` in one of :data:`~defic_arm.studies.mismatch.SETTINGS`, its physics step automatic."""
    from defic_arm.studies.mismatch import SETTINGS

    if setting not in SETTINGS:
        raise ConfigError(f"setting {setting!r} is not one of {', '.join(SETTINGS)}")
    changes: dict[str, dict[str, Any]] = {
        "simulation": {"duration": positive("duration", duration), "physics_dt": "auto"}
    }
    for section, values in SETTINGS[setting].items():
        changes.setdefault(section, {}).update(values)
    return load_scenario("panda_wall").replace(**changes)


@dataclass(frozen=True)
class StiffnessMap:
    """The Panda's map over (wall stiffness, K_I).

    Attributes:
        stiffnesses: The walls' stiffnesses [N/m].
        gains: The gains [1/s].
        table: The sweep's table.
        highest: For each stiffness, the highest gain that settles with every lower one (``None``: none).
        setting: ``"shipped"`` or ``"paper"``.
    """

    stiffnesses: tuple[float, ...]
    gains: tuple[float, ...]
    table: Any = field(repr=False)
    highest: tuple[float | None, ...]
    setting: str

    def figure(self, *, metric: str | None = "settling_time", figure: Any = None) -> Any:
        """The map: outcome classes, ``metric`` as contours, the simulated edge as a curve."""
        from defic_arm.viz.maps import stability_map

        edge = [np.nan if h is None else h for h in self.highest]
        return stability_map(
            self.table,
            "surface.stiffness",
            "controller.K_I",
            metric=metric,
            boundaries={"highest K_I that settles": (np.array(self.stiffnesses), edge)},
            log_x=True,
            log_y=True,
            title=f"The Panda pressing 10 N on its wall ({self.setting}): outcome after the run",
            figure=figure,
        )


def stiffness_map(
    stiffnesses: Sequence[float] = STIFFNESSES,
    gains: Sequence[float] = GAINS,
    *,
    setting: str = "shipped",
    duration: float = 2.0,
    workers: int | None = None,
    scheduler: Any = None,
    backend: Any = None,
    out: Any = None,
    progress: bool = False,
) -> StiffnessMap:
    """Run the map (module docstring). ``workers`` ... ``progress``: as for :func:`defic_arm.sweep.sweep`."""
    from defic_arm.sweep import sweep
    from defic_arm.sweep.table import highest_settled

    stiffnesses = tuple(sorted(float(k) for k in stiffnesses))
    gains = tuple(sorted(float(g) for g in gains))
    table = sweep(
        base_scenario(setting, duration),
        {"surface.stiffness": list(stiffnesses), "controller.K_I": list(gains)},
        workers=workers,
        scheduler=scheduler,
        backend=backend,
        out=out,
        progress=progress,
    )
    highest = highest_settled(table, "surface.stiffness", stiffnesses)
    return StiffnessMap(stiffnesses, gains, table, highest, setting)


__all__ = ["GAINS", "STIFFNESSES", "StiffnessMap", "base_scenario", "stiffness_map"]
