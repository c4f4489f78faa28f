"""The sweep's figures: the stability map (classes as colours, a metric as contours, curves on top) and the metric
plot (one curve per value of another parameter), on tables made by hand; and ``defic-arm sweep`` / ``plot-sweep``."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from matplotlib.figure import Figure

from defic_arm.cli import main
from defic_arm.errors import ConfigError
from defic_arm.sweep.table import rows_to_table
from defic_arm.viz.maps import CLASS_COLORS, metric_plot, stability_map


def grid_table(seeds: int = 1):
    rows = []
    for i, (k, m, s) in enumerate(itertools.product([10.0, 100.0, 1000.0], [0.5, 1.0, 1.5], range(seeds))):
        kind = "settled" if k * m < 150 else ("bouncing" if s == 0 else "diverged")
        rows.append(
            {
                "run": i,
                "controller.K_I": k,
                "nominal.mass_scale": m,
                "seed": s,
                "outcome_class": kind,
                "settling_time": 0.1 * k * m if kind == "settled" else None,
            }
        )
    return rows_to_table(rows)


def legend_labels(fig: Figure) -> list[str]:
    return [t.get_text() for t in fig.axes[0].get_legend().get_texts()]


def test_a_grid_map_colours_each_cell_by_its_class_and_draws_curves_on_top():
    fig = stability_map(
        grid_table(),
        "controller.K_I",
        "nominal.mass_scale",
        metric="settling_time",
        boundaries={"theory": ([10.0, 1000.0], [1.5, 0.5])},
    )
    ax = fig.axes[0]
    assert ax.get_xscale() == "log" and ax.get_yscale() == "linear"
    (mesh,) = ax.collections[:1]
    assert mesh.get_array().size == 9
    assert legend_labels(fig) == ["settled", "bouncing", "theory", "settling_time (contours)"]


def test_several_runs_in_a_cell_show_the_worst_class():
    fig = stability_map(grid_table(seeds=2), "controller.K_I", "nominal.mass_scale")
    assert "diverged" in legend_labels(fig) and "bouncing" not in legend_labels(fig)
    assert "the worst of up to 2 runs a cell" in fig.axes[0].get_title()


def test_scattered_samples_are_points_and_an_unknown_column_is_refused():
    rng = np.random.default_rng(0)
    rows = [
        {"a": float(x), "b": float(y), "outcome_class": "settled" if x < y else "thrown off", "m": float(x * y)}
        for x, y in rng.random((30, 2))
    ]
    fig = stability_map(rows_to_table(rows), "a", "b", metric="m")
    assert fig.axes[0].collections[0].get_offsets().shape == (30, 2)
    assert CLASS_COLORS["thrown off"]
    with pytest.raises(ConfigError, match="no column 'c'"):
        stability_map(rows_to_table(rows), "a", "c")


def test_the_metric_plot_draws_one_curve_per_value_of_the_other_parameter():
    fig = metric_plot(grid_table(seeds=2), "controller.K_I", "settling_time", by="nominal.mass_scale")
    labels = [line.get_label() for line in fig.axes[0].get_lines()]
    assert legend_labels(fig) == ["settled", "diverged"]  # the outcome markers' legend
    assert labels == ["nominal.mass_scale = 0.5", "nominal.mass_scale = 1.0", "nominal.mass_scale = 1.5"]


def test_the_command_line_sweeps_and_plots(tmp_path, capsys):
    out = tmp_path / "s"
    argv = [
        "sweep",
        "rail_1dof",
        "--grid",
        "controller.K_I=60,115",
        "--grid",
        "surface.restitution=0.3,0.6",
        "--set",
        "surface.gap=0.02",
        "--set",
        "simulation.duration=0.3",
        "--workers",
        "0",
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    assert "4 runs" in capsys.readouterr().out
    assert (out / "results.parquet").is_file() and (out / "results.csv").is_file()
    assert main(["plot-sweep", str(out), "--metric", "peak_contact_force"]) == 0
    assert (out / "map.png").is_file() and (out / "peak_contact_force.png").is_file()
    assert (
        main(["sweep", "rail_1dof", "--grid", "controller.K_I=-1", "--workers", "0", "--out", str(tmp_path / "b")]) == 2
    )
    assert "controller.K_I must be >= 0" in capsys.readouterr().err
