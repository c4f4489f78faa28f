"""The run's figures: matplotlib Figures whose every axis has a unit, whose legends cover no curve, whose joints
carry their URDF names, that hold 48 joints, keep N and N m apart, and zoom on the paper's -5 N regulation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.transforms import Bbox

from defic_arm.experiment import build
from defic_arm.paper import run_figure
from defic_arm.scenario import load_scenario
from defic_arm.trajectory import Trajectory
from defic_arm.viz.plots import (
    NAMED_JOINTS,
    joint_columns,
    plot_joint_efforts,
    plot_normal_force,
    plot_paper_figure,
    plot_run,
    save_figure,
)


def synthetic_run(
    nv: int, *, prismatic: tuple[int, ...] = (), torque: float = 5.0, limit: float = 80.0, n: int = 400
) -> Trajectory:
    """A run of ``nv`` joints pressing 10 N on a table, its joints' kinds in the meta, torques ``torque`` [N m]."""
    rng = np.random.default_rng(7)
    t = np.arange(n) * 1e-3
    touch = n // 4
    f_normal = np.where(np.arange(n) >= touch, 10.0 + 30.0 * np.exp(-(t - t[touch]) / 0.01), 0.0)
    f = np.zeros((n, 6))
    f[:, 2] = f_normal
    f_des = np.zeros((n, 6))
    f_des[:, 2] = 10.0
    phase = rng.uniform(0, 2 * np.pi, nv)
    names = [f"joint_{chr(97 + j % 26)}{j}" for j in range(nv)]
    return Trajectory(
        t=t,
        q=np.zeros((n, nv)),
        v=0.1 * np.sin(20 * t[:, None] + phase),
        tau=torque * np.cos(10 * t[:, None] + phase),
        f_ext=f,
        f_meas=f,
        ee_pos=np.column_stack([0.4 + 0 * t, 0 * t, 0.3 - 0.01 * np.minimum(t, t[touch])]),
        ee_vel=np.zeros((n, 3)),
        f_des=f_des,
        ref_pos=np.full((n, 3), np.nan),
        normal=np.tile([0.0, 0.0, 1.0], (n, 1)),
        ee_axis=np.tile([0.0, 0.0, 1.0], (n, 1)),
        meta={
            "robot": "synthetic",
            "controller": "defic",
            "joints": [
                {
                    "name": name,
                    "nq": 1,
                    "nv": 1,
                    "idx_q": j,
                    "idx_v": j,
                    "kind": "prismatic" if j in prismatic else "revolute",
                }
                for j, name in enumerate(names)
            ],
            "joint_names": names,
            "torque_limit": [limit] * nv,
            "velocity_limit": [2.0] * nv,
            "surface": {"kind": "plane", "point": [0.0, 0.0, 0.29], "normal": [0.0, 0.0, 1.0]},
        },
    )


@pytest.fixture(scope="module")
def panda_run() -> Trajectory:
    """The shipped Panda wall scenario, 1 s: the impact at 0.51 s, then 10 N."""
    return build(load_scenario("panda_wall", ["simulation.duration=1.0"])).run()


@pytest.fixture(scope="module")
def fig5() -> Figure:
    return plot_paper_figure(run_figure(5), title="Fig. 5")


def _drawn(fig: Figure) -> Figure:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig).draw()  # lays the figure out (constrained layout) and places every legend
    return fig


def _legends(fig: Figure) -> list:
    return [*fig.legends, *(ax.get_legend() for ax in fig.axes if ax.get_legend() is not None)]


def _plot_areas(fig: Figure) -> list[Bbox]:
    return [ax.get_window_extent() for ax in fig.axes]


def _assert_legends_cover_no_plot_area(fig: Figure) -> None:
    renderer = fig.canvas.get_renderer()
    for legend in _legends(fig):
        box = legend.get_window_extent(renderer)
        for area in _plot_areas(fig):
            overlap = Bbox.intersection(box, area)
            assert overlap is None or overlap.width < 1 or overlap.height < 1, (
                [t.get_text() for t in legend.get_texts()],
                box,
                area,
            )
        figure_box = fig.bbox
        assert box.x0 >= figure_box.x0 - 1 and box.x1 <= figure_box.x1 + 1, "the legend leaves the figure"
        assert box.y0 >= figure_box.y0 - 1 and box.y1 <= figure_box.y1 + 1, "the legend leaves the figure"


def _all_text(fig: Figure) -> str:
    texts = [t.get_text() for t in fig.findobj(lambda a: hasattr(a, "get_text"))]
    return " | ".join(texts)


# ---------------------------------------------------------------------------------------------- plot_run
def test_plot_run_returns_a_figure_and_draws_into_one_given() -> None:
    fig = plot_run(synthetic_run(3))
    assert isinstance(fig, Figure) and len(fig.axes) >= 4
    given = Figure(figsize=(10, 7))
    assert plot_run(synthetic_run(3), figure=given) is given


def test_panel_functions_draw_into_an_axes_of_yours() -> None:
    fig = Figure()
    ax1, ax2 = fig.subplots(1, 2)
    assert plot_normal_force(ax1, synthetic_run(2)) is ax1
    ax, drawn = plot_joint_efforts(ax2, synthetic_run(2))
    assert ax is ax2 and drawn is False
    assert ax1.get_ylabel() == "normal contact force [N]"


@pytest.mark.parametrize("nv", [1, 7, 48])
def test_every_axis_has_a_unit(nv: int) -> None:
    fig = _drawn(plot_run(synthetic_run(nv, prismatic=(0,) if nv > 1 else ())))
    for ax in fig.axes:
        assert "[" in ax.get_ylabel() and ax.get_ylabel().endswith("]"), ax.get_ylabel()
        if ax.xaxis.get_visible() and any(t.get_visible() and t.get_text() for t in ax.get_xticklabels()):
            assert ax.get_xlabel() == "time [s]", ax.get_xlabel()


def test_panda_run_names_its_joints_by_urdf_and_its_legends_cover_no_curve(panda_run: Trajectory) -> None:
    fig = _drawn(plot_run(panda_run))
    _assert_legends_cover_no_plot_area(fig)
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert [f"panda_joint{i}" for i in range(1, 8)] == labels[:7]
    text = _all_text(fig)
    for internal in ("joint 0", "|z_force|", "f_ext . n", "measured by the plant", "(dashed: limits)"):
        assert internal not in text, internal
    assert "off-scale" in text  # the impact's 27 N peak is named, not drawn at full height


def test_48_joints_name_the_few_nearest_a_limit_and_the_legend_fits() -> None:
    traj = synthetic_run(48)
    traj.tau[:, 17] *= 15.0  # joint 17 comes near its 80 N m limit
    fig = _drawn(plot_run(traj))
    _assert_legends_cover_no_plot_area(fig)
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    named = [label for label in labels if label.startswith("joint_")]
    assert len(named) == NAMED_JOINTS and traj.meta["joint_names"][17] in named
    assert f"{48 - NAMED_JOINTS} other joints" in labels


def test_torques_and_forces_never_share_an_axis() -> None:
    """A prismatic joint's force [N] gets an axis of its own beside the revolute joints' torques [N m]."""
    traj = synthetic_run(5, prismatic=(0,))
    fig = _drawn(plot_run(traj))
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert "joint torque [N m]" in labels and "joint force [N]" in labels
    assert not any("N m or N" in label or "rad/s or m/s" in label for label in labels)
    _assert_legends_cover_no_plot_area(fig)


def test_joint_kinds_come_from_the_urdf_when_the_log_does_not_say() -> None:
    """The rail's slider is prismatic in its URDF: its effort is a force, its axis in N."""
    traj = build(load_scenario("rail_1dof", ["simulation.duration=0.05"])).run()
    for joint in traj.meta["joints"]:
        joint.pop("kind", None)
    (column,) = joint_columns(traj)
    assert column.name == "slider" and column.prismatic and column.effort_unit == "N"
    labels = [ax.get_ylabel() for ax in plot_run(traj).axes]
    assert "joint force [N]" in labels and "joint torque [N m]" not in labels


def test_torque_limits_are_drawn_only_when_on_scale() -> None:
    far = _drawn(plot_run(synthetic_run(3, torque=5.0, limit=80.0)))
    assert "torque limit" not in _all_text(far)
    near = _drawn(plot_run(synthetic_run(3, torque=75.0, limit=80.0)))
    assert "torque limit" in _all_text(near)
    effort_ax = next(ax for ax in near.axes if ax.get_ylabel() == "joint torque [N m]")
    dashed = [line for line in effort_ax.get_lines() if line.get_linestyle() == "--"]
    assert {round(float(line.get_ydata()[0]), 6) for line in dashed} == {-80.0, 80.0}


# ---------------------------------------------------------------------------------------------- the paper
def test_paper_figure_zooms_on_the_regulation_at_f_des(fig5: Figure) -> None:
    """The whole run's force axis spans the impacts (kN); the zoom spans f_des = -5 N within a few newtons."""
    fig = _drawn(fig5)
    by_label = {ax.get_ylabel(): ax for ax in fig.axes}
    whole = by_label["contact force\nf_ext [N]"]
    zoom = next(ax for label, ax in by_label.items() if "zoom" in label)
    lo, hi = whole.get_ylim()
    assert hi - lo > 1000.0
    lo, hi = zoom.get_ylim()
    assert lo < -5.0 < hi and hi - lo < 20.0
    settling = [ax for ax in fig.axes if ax.get_title().startswith("settled within 2 %")]
    assert len(settling) == 1
    t0, t1 = settling[0].get_xlim()
    assert t1 - t0 < 0.5 and 1.5 < t0 < 2.5  # DEFIC settles near 2.1 s
    _assert_legends_cover_no_plot_area(fig)
    text = _all_text(fig)
    assert "thrown off the wall" in text and "f_des = -5 N" in text


def test_paper_figure_has_a_unit_on_every_axis(fig5: Figure) -> None:
    for ax in fig5.axes:
        label = ax.get_ylabel()
        if ax.get_yticklabels() and any(t.get_text() for t in ax.get_yticklabels()):
            assert "[" in label, label


# ---------------------------------------------------------------------------------------------- saving
@pytest.mark.parametrize("fmt", ["png", "pdf", "svg"])
def test_save_figure_writes_each_format(tmp_path: Path, fmt: str) -> None:
    path = save_figure(plot_run(synthetic_run(2)), tmp_path / f"run.{fmt}")
    head = path.read_bytes()[:64]
    assert {"png": b"\x89PNG", "pdf": b"%PDF", "svg": b"<?xml"}[fmt] in head
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"run.{fmt}"]  # atomic: no temporary file left


def test_raster_figures_are_300_dpi(tmp_path: Path) -> None:
    from PIL import Image

    path = save_figure(plot_run(synthetic_run(2)), tmp_path / "run.png")
    with Image.open(path) as image:
        assert image.info["dpi"] == pytest.approx((300, 300), abs=0.5)
        assert image.size[0] == 12 * 300  # the 12 in wide figure
