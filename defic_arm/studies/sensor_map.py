"""The highest stable ``K_I`` of DEFIC on the rail against one sensor value, as a map over that value and the gain.

:mod:`~defic_arm.studies.sensor_stability` bisects for the limit one sensor at a time; this study runs the
whole plane instead: a sweep (:mod:`defic_arm.sweep`) over a sensor value (``sensor.delay``,
``sensor.cutoff_hz``, ``sensor.noise_std``, ``sensor.rate_hz``, any ``sensor`` key) and ``controller.K_I``,
each run judged in its worker by the same criterion (:class:`~defic_arm.studies.sensor_stability.StabilityCriterion`:
the contact force within 20 % of ``f_des`` over the last 0.2 s of a 0.6 s run from touching the wall). The
map shows each run's verdict (``stable``, ``unstable``, ``diverged``); beside the simulated edge (the highest
gain of the grid below its lowest unstable one, :attr:`GainMap.highest`) it draws the linear predictions of
:func:`~defic_arm.studies.sensor_stability.theory` for each value: the sampled loop's small-signal limit, and
for a noisy sensor the gain at which three standard deviations of the noise-driven force error fill the band.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from defic_arm.errors import ConfigError
from defic_arm.sensor import SensorSpec
from defic_arm.studies.sensor_stability import StabilityCriterion, Theory, study_scenario, theory
from defic_arm.sweep.spec import check_key

#: The gains of a map by default: 16 from 20 to 4000, geometrically (a factor 1.42 apart).
GAINS: tuple[float, ...] = tuple(float(f"{g:.4g}") for g in np.geomspace(20.0, 4000.0, 16))

#: Verdict colours for the map.
VERDICT_COLORS = {"stable": "#2ca02c", "unstable": "#ff7f0e", "diverged": "#404040"}


@dataclass(frozen=True)
class GainMap:
    """A map of the rail's stability over a sensor value and ``K_I``.

    Attributes:
        parameter: The sensor key swept (``"sensor.delay"``).
        values: Its values.
        gains: The gains.
        table: The sweep's table (a ``pyarrow.Table``, with the criterion's columns ``stable``, ``max_error``,
            ``diverged_at``, ``verdict``).
        highest: For each value, the highest gain of the grid below the lowest unstable one (``None``: the
            lowest gain is already unstable).
        theory: For each value, the linear predictions.
        criterion: The stability criterion.
    """

    parameter: str
    values: tuple[float, ...]
    gains: tuple[float, ...]
    table: Any = field(repr=False)
    highest: tuple[float | None, ...]
    theory: tuple[Theory, ...]
    criterion: StabilityCriterion

    def figure(self, *, figure: Any = None) -> Any:
        """The map: verdicts as colours, the simulated edge and the linear limits as curves."""
        from defic_arm.viz.maps import stability_map

        xs = np.array(self.values, dtype=float)
        curves: dict[str, tuple[Any, Any]] = {
            "sampled linear model (small signal)": (xs, [t.sampled for t in self.theory]),
        }
        noise = [t.noise for t in self.theory]
        if any(n is not None for n in noise):
            curves["noise: 3 sigma fill the band"] = (xs, [np.nan if n is None else n for n in noise])
        curves["simulated: highest stable gain of the grid"] = (xs, [np.nan if h is None else h for h in self.highest])
        return stability_map(
            self.table,
            self.parameter,
            "controller.K_I",
            color="verdict",
            order=tuple(VERDICT_COLORS),
            colors=VERDICT_COLORS,
            boundaries=curves,
            log_y=True,
            title=f"DEFIC on the rail: stability against {self.parameter} and K_I",
            figure=figure,
        )


def gain_map(
    parameter: str,
    values: Sequence[float],
    gains: Sequence[float] = GAINS,
    *,
    criterion: StabilityCriterion | None = None,
    workers: int | None = None,
    scheduler: Any = None,
    backend: Any = None,
    out: Any = None,
    progress: bool = False,
) -> GainMap:
    """Run the map (module docstring): one sweep over ``parameter`` x ``K_I``, judged by ``criterion``.

    ``criterion``: default :class:`~defic_arm.studies.sensor_stability.StabilityCriterion`'s.

    ``workers``, ``scheduler``, ``backend``, ``out``, ``progress``: as for :func:`defic_arm.sweep.sweep`.

    Raises:
        ConfigError: ``parameter`` is not a sensor key, or a bad value.
    """
    from defic_arm.sweep import column, sweep

    criterion = criterion or StabilityCriterion()
    section, name = check_key(parameter)
    if section != "sensor" or name == "seed":
        raise ConfigError(f"a gain map sweeps a sensor value (sensor.delay, sensor.cutoff_hz, ...), got {parameter!r}")
    values = tuple(float(v) for v in values)
    gains = tuple(sorted(float(g) for g in gains))
    table = sweep(
        study_scenario(criterion),
        {parameter: list(values), "controller.K_I": list(gains)},
        measure=criterion.judge,
        workers=workers,
        scheduler=scheduler,
        backend=backend,
        out=out,
        progress=progress,
    )
    x, K, verdict = column(table, parameter), column(table, "controller.K_I"), column(table, "verdict")
    highest: list[float | None] = []
    for v in values:
        at = np.isclose(x, v, rtol=1e-12, atol=0.0)
        order = np.argsort(K[at])
        stable = [verdict[at][i] == "stable" for i in order]
        first_bad = stable.index(False) if False in stable else len(stable)
        highest.append(float(K[at][order][first_bad - 1]) if first_bad > 0 else None)
    changes: list[dict[str, Any]] = [{name: v} for v in values]
    theories = tuple(theory(dataclasses.replace(SensorSpec(), **c), criterion) for c in changes)
    return GainMap(parameter, values, gains, table, tuple(highest), theories, criterion)


__all__ = ["GAINS", "VERDICT_COLORS", "GainMap", "gain_map"]
