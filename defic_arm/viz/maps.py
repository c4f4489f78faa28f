"""matplotlib figures of a sweep's table: a 2-D stability map, and a metric against one parameter.

Each function returns a :class:`matplotlib.figure.Figure` (made without pyplot, as :mod:`defic_arm.viz.plots`
does) from a sweep's ``pyarrow.Table`` (:mod:`defic_arm.sweep`):

- :func:`stability_map`: two parameters as axes, a category (the outcome class by default) as the cell's
  colour, a metric as contour lines, and curves to compare (a boundary from theory) drawn on top. Several runs
  in one cell (seeds, or parameters not on the axes) show their worst category (in the order of
  :data:`~defic_arm.sweep.runner.CLASS_ORDER`, or the ``order`` given) and the mean of the metric. A grid
  gives cells; scattered samples give points and a triangulated contour.
- :func:`metric_plot`: a metric against one parameter, one curve per value of another; the mean over the
  runs at a point, their range shaded; each point's marker coloured by its worst outcome class.
- :func:`plot_sweep`: both, for a sweep's folder, saved beside its table (``defic-arm plot-sweep DIR``).

Parameters that are not numbers (a law's name) are placed at equal steps and labelled. An axis is logarithmic
when asked, or by default when its values are positive and either span a factor of 100 or more or are
spaced geometrically.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.colors import BoundaryNorm, ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from defic_arm.errors import ConfigError
from defic_arm.sweep.runner import CLASS_ORDER
from defic_arm.sweep.table import column

#: The colour of each outcome class.
CLASS_COLORS: dict[str, str] = {
    "settled": "#2ca02c",
    "completed": "#1f77b4",
    "not settled": "#bcbd22",
    "no contact": "#c7c7c7",
    "bouncing": "#ff7f0e",
    "limit reached": "#9467bd",
    "thrown off": "#d62728",
    "diverged": "#404040",
    "error": "#e377c2",
}

_FALLBACK = ("#17becf", "#8c564b", "#7f7f7f", "#aec7e8", "#ffbb78", "#98df8a", "#ff9896", "#c5b0d5")


class _Axis:
    """One parameter's values placed on a plot axis: numbers as they are, anything else at equal steps."""

    def __init__(self, values: np.ndarray, log: bool | None) -> None:
        self.labels: list[str] | None = None
        if values.dtype == object:
            try:
                numeric = np.array([np.nan if v is None else float(v) for v in values], dtype=float)
            except (TypeError, ValueError):
                numeric = None
            if numeric is None:
                names = sorted({str(v) for v in values})
                self.labels = names
                numeric = np.array([names.index(str(v)) for v in values], dtype=float)
            values = numeric
        self.values = values.astype(float)
        finite = np.unique(self.values[np.isfinite(self.values)])
        self.unique = finite
        self.log = _auto_log(finite) if log is None and self.labels is None else bool(log)

    def edges(self) -> np.ndarray:
        """Cell edges around the unique values (midpoints; geometric ones on a log axis)."""
        u = np.log(self.unique) if self.log else self.unique
        if u.size == 1:
            half = 0.1 if self.log else (0.5 if self.labels is not None else max(abs(u[0]) * 0.1, 0.5))
            e = np.array([u[0] - half, u[0] + half])
        else:
            mid = (u[1:] + u[:-1]) / 2
            e = np.concatenate(([u[0] - (mid[0] - u[0])], mid, [u[-1] + (u[-1] - mid[-1])]))
        return np.exp(e) if self.log else e

    def apply(self, ax: Any, which: str, name: str) -> None:
        """Scale, label and tick the plot axis ``which`` (``"x"`` or ``"y"``)."""
        if self.log:
            getattr(ax, f"set_{which}scale")("log")
        getattr(ax, f"set_{which}label")(name)
        if self.labels is not None:
            getattr(ax, f"set_{which}ticks")(range(len(self.labels)), self.labels)


def _span(axis: _Axis, curves: list[Any]) -> tuple[float, float]:
    """The plot range of a gridded axis: its cells, widened to hold the curves' values (a margin of 5 %)."""
    lo, hi = axis.edges()[0], axis.edges()[-1]
    values = np.concatenate([np.asarray(c, dtype=float).ravel() for c in curves]) if curves else np.array([])
    values = values[np.isfinite(values) & ((values > 0) if axis.log else True)]
    if values.size == 0 or (values.min() >= lo and values.max() <= hi):
        return lo, hi
    if axis.log:
        a, b = np.log(min(lo, values.min())), np.log(max(hi, values.max()))
        pad = 0.05 * (b - a)
        return float(np.exp(a - pad)), float(np.exp(b + pad))
    a, b = min(lo, values.min()), max(hi, values.max())
    pad = 0.05 * (b - a)
    return float(a - pad), float(b + pad)


def _auto_log(unique: np.ndarray) -> bool:
    if unique.size < 3 or unique[0] <= 0:
        return False
    if unique[-1] / unique[0] >= 100:
        return True
    steps = np.diff(np.log(unique))
    return bool(np.ptp(steps) < 1e-6 * np.mean(steps)) and bool(
        np.ptp(np.diff(unique)) > 1e-6 * np.mean(np.diff(unique))
    )


def _categories(table: Any, name: str) -> np.ndarray:
    return np.array(["none" if v is None else str(v) for v in column(table, name)], dtype=object)


def _rank(order: Sequence[str], present: Sequence[str]) -> list[str]:
    known = [c for c in order if c in present]
    return known + sorted(c for c in present if c not in known)


def _colors(categories: Sequence[str], colors: Mapping[str, str] | None) -> list[str]:
    palette = dict(CLASS_COLORS) | dict(colors or {})
    extra = iter(_FALLBACK * 4)
    return [palette.get(c) or next(extra) for c in categories]


def stability_map(
    table: Any,
    x: str,
    y: str,
    *,
    color: str = "outcome_class",
    metric: str | None = None,
    levels: int | Sequence[float] | None = None,
    order: Sequence[str] = CLASS_ORDER,
    colors: Mapping[str, str] | None = None,
    boundaries: Mapping[str, tuple[Any, Any]] | None = None,
    log_x: bool | None = None,
    log_y: bool | None = None,
    title: str | None = None,
    figure: Figure | None = None,
) -> Figure:
    """A 2-D map of a sweep (module docstring).

    Args:
        table: The sweep's table.
        x: The column on the horizontal axis (a parameter).
        y: The column on the vertical axis.
        color: A category column shown as the cell's colour (``outcome_class``, or a study's own verdict).
        metric: A numeric column drawn as contour lines (its mean in each cell), or ``None``.
        levels: The contour levels (a count or the values).
        order: The categories from the most benign to the worst: a cell of several runs shows its worst.
        colors: Colours of categories beyond :data:`CLASS_COLORS`'.
        boundaries: Curves drawn on the map, ``{label: (xs, ys)}`` (e.g. a stability limit from theory).
        log_x: Log scale on x (default: automatic, module docstring).
        log_y: Log scale on y.
        title: The title (default: what is shown).
        figure: A figure to draw into.

    Raises:
        ConfigError: An unknown column, or an empty table.
    """
    if table.num_rows == 0:
        raise ConfigError("the sweep's table is empty: nothing to map")
    ax_x, ax_y = _Axis(column(table, x), log_x), _Axis(column(table, y), log_y)
    cats = _categories(table, color)
    ranked = _rank(order, sorted(set(cats)))
    rank = {c: i for i, c in enumerate(ranked)}
    z = column(table, metric) if metric is not None else None
    cells: dict[tuple[float, float], list[int]] = {}
    for i, (xv, yv) in enumerate(zip(ax_x.values, ax_y.values, strict=True)):
        if np.isfinite(xv) and np.isfinite(yv):
            cells.setdefault((float(xv), float(yv)), []).append(i)
    if not cells:
        raise ConfigError(f"no run of the sweep has values of both {x} and {y}")
    fig = figure or Figure(figsize=(8, 6), layout="constrained")
    ax = fig.subplots()
    shown = sorted({max(rank[cats[i]] for i in rows) for rows in cells.values()})
    palette = _colors([ranked[k] for k in shown], colors)
    index = {k: j for j, k in enumerate(shown)}
    gridded = len(cells) == ax_x.unique.size * ax_y.unique.size and min(ax_x.unique.size, ax_y.unique.size) >= 1
    per_cell = max(len(rows) for rows in cells.values())
    if gridded:
        C = np.full((ax_y.unique.size, ax_x.unique.size), np.nan)
        Z = np.full_like(C, np.nan)
        for (xv, yv), rows in cells.items():
            j, i = int(np.searchsorted(ax_x.unique, xv)), int(np.searchsorted(ax_y.unique, yv))
            C[i, j] = index[max(rank[cats[r]] for r in rows)]
            if z is not None:
                vals = z[rows]
                vals = vals[np.isfinite(vals)]
                Z[i, j] = vals.mean() if vals.size else np.nan
        cmap = ListedColormap(palette)
        norm = BoundaryNorm(np.arange(len(shown) + 1) - 0.5, len(shown))
        ax.pcolormesh(ax_x.edges(), ax_y.edges(), np.ma.masked_invalid(C), cmap=cmap, norm=norm, shading="flat")
        if z is not None and min(Z.shape) >= 2 and np.isfinite(Z).sum() >= 4:
            cs = ax.contour(
                ax_x.unique, ax_y.unique, np.ma.masked_invalid(Z), levels=levels, colors="k", linewidths=0.8
            )
            ax.clabel(cs, fontsize=7, fmt="%.3g")
    else:
        px = np.array([k[0] for k in cells])
        py = np.array([k[1] for k in cells])
        pc = [palette[index[max(rank[cats[r]] for r in rows)]] for rows in cells.values()]
        ax.scatter(px, py, c=pc, s=36, edgecolors="k", linewidths=0.3)
        if z is not None:
            pz = np.array([np.nanmean(z[rows]) if np.isfinite(z[rows]).any() else np.nan for rows in cells.values()])
            ok = np.isfinite(pz)
            if ok.sum() >= 3:
                tx = np.log(px[ok]) if ax_x.log else px[ok]
                ty = np.log(py[ok]) if ax_y.log else py[ok]
                try:
                    from matplotlib.tri import Triangulation

                    tri = Triangulation(tx, ty)
                    tri.x, tri.y = px[ok], py[ok]
                    tcs = ax.tricontour(tri, pz[ok], levels=levels, colors="k", linewidths=0.8)  # type: ignore[arg-type]
                    ax.clabel(tcs, fontsize=7, fmt="%.3g")
                except (ValueError, RuntimeError):  # collinear points: no triangulation
                    pass
    handles: list[Any] = [Patch(color=palette[index[k]], label=ranked[k]) for k in shown]
    for n, (label, (bx, by)) in enumerate((boundaries or {}).items()):
        style = ("-", "--", "-.", ":")[n % 4]
        ax.plot(np.asarray(bx, float), np.asarray(by, float), style, color="w", lw=3.0, alpha=0.9)
        (line,) = ax.plot(np.asarray(bx, float), np.asarray(by, float), style, color="k", lw=1.6, label=label)
        handles.append(line)
    if z is not None:
        handles.append(Line2D([], [], color="k", lw=0.8, label=f"{metric} (contours)"))
    ax_x.apply(ax, "x", x)
    ax_y.apply(ax, "y", y)
    if gridded:  # the cells, and the curves drawn over them
        ax.set_xlim(*_span(ax_x, [c[0] for c in (boundaries or {}).values()]))
        ax.set_ylim(*_span(ax_y, [c[1] for c in (boundaries or {}).values()]))
    ax.legend(handles=handles, fontsize=8, loc="best", framealpha=0.85)
    note = f" (the worst of up to {per_cell} runs a cell)" if per_cell > 1 else ""
    ax.set_title(title if title is not None else f"{color} over {x} and {y}{note}", fontsize=10)
    return fig


def metric_plot(
    table: Any,
    x: str,
    metric: str,
    *,
    by: str | None = None,
    log_x: bool | None = None,
    log_y: bool = False,
    title: str | None = None,
    figure: Figure | None = None,
) -> Figure:
    """A metric against one parameter, one curve per value of ``by`` (module docstring).

    Raises:
        ConfigError: An unknown column, or an empty table.
    """
    if table.num_rows == 0:
        raise ConfigError("the sweep's table is empty: nothing to plot")
    ax_x = _Axis(column(table, x), log_x)
    z = column(table, metric)
    groups = _categories(table, by) if by is not None else np.full(table.num_rows, "", dtype=object)
    by_axis = _Axis(column(table, by), None) if by is not None else None
    classes = _categories(table, "outcome_class") if "outcome_class" in table.column_names else None
    rank = {c: i for i, c in enumerate(CLASS_ORDER)}
    fig = figure or Figure(figsize=(8, 5), layout="constrained")
    ax = fig.subplots()
    keys = sorted(set(groups), key=lambda g: _sort_key(g, groups, by_axis))
    seen_classes: set[str] = set()
    for g in keys:
        rows = np.nonzero(groups == g)[0]
        xs = np.unique(ax_x.values[rows][np.isfinite(ax_x.values[rows])])
        mean, lo, hi, worst = [], [], [], []
        for xv in xs:
            at = rows[ax_x.values[rows] == xv]
            vals = z[at][np.isfinite(z[at])]
            mean.append(vals.mean() if vals.size else np.nan)
            lo.append(vals.min() if vals.size else np.nan)
            hi.append(vals.max() if vals.size else np.nan)
            if classes is not None:
                worst.append(max((classes[r] for r in at), key=lambda c: rank.get(c, len(rank))))
        label = f"{by} = {g}" if by is not None else metric
        (line,) = ax.plot(xs, mean, "-", lw=1.2, label=label)
        if np.any(np.array(hi) > np.array(lo)):
            ax.fill_between(xs, lo, hi, color=line.get_color(), alpha=0.15, lw=0)
        if classes is not None:
            faces = _colors(worst, None)
            ax.scatter(xs, mean, c=faces, edgecolors=line.get_color(), s=28, zorder=3, linewidths=0.8)
            seen_classes |= set(worst)
    ax_x.apply(ax, "x", x)
    if log_y:
        ax.set_yscale("log")
    ax.set_ylabel(metric)
    ax.grid(True, alpha=0.3)
    first = ax.legend(fontsize=8, loc="best")
    if seen_classes:
        ranked = _rank(CLASS_ORDER, sorted(seen_classes))
        markers = [
            Line2D([], [], ls="", marker="o", markerfacecolor=c, markeredgecolor="k", label=n)
            for n, c in zip(ranked, _colors(ranked, None), strict=True)
        ]
        ax.add_artist(first)
        ax.legend(handles=markers, fontsize=7, loc="lower right", title="outcome", title_fontsize=7)
    ax.set_title(title if title is not None else f"{metric} against {x}" + (f", by {by}" if by else ""), fontsize=10)
    return fig


def _sort_key(g: str, groups: np.ndarray, axis: _Axis | None) -> tuple[float, str]:
    if axis is None:
        return (0.0, g)
    at = np.nonzero(groups == g)[0]
    value = axis.values[at[0]] if at.size else np.nan
    return (float(value) if np.isfinite(value) else np.inf, g)


#: Metrics :func:`plot_sweep` draws by default: the first one with a value.
DEFAULT_METRICS = ("settling_time", "final_force_error", "peak_contact_force")


def plot_sweep(
    folder: str | os.PathLike[str],
    *,
    x: str | None = None,
    y: str | None = None,
    metric: str | None = None,
    by: str | None = None,
    formats: Sequence[str] = ("png",),
) -> list[Path]:
    """Draw a sweep folder's table: ``map.FORMAT`` (two parameters or more) and ``METRIC.FORMAT``; return the files.

    Defaults: the sweep's first two parameters as ``x`` and ``y`` (``by`` = ``y``), the first metric of
    :data:`DEFAULT_METRICS` with a value.

    Raises:
        DeficArmError: The folder holds no sweep. ConfigError: An unknown column.
    """
    from defic_arm.sweep.store import load_record, load_table
    from defic_arm.viz.plots import save_figure

    folder = Path(folder)
    table = load_table(folder)
    params = list(load_record(folder).get("parameters") or [])
    if not params:
        params = [c for c in table.column_names if "." in c and not c.startswith("residual_17_rms")]
    x = x or (params[0] if params else "seed")
    if y is None and len(params) > 1:
        y = next(p for p in params if p != x)
    if metric is None:
        metric = next(
            (m for m in DEFAULT_METRICS if m in table.column_names and np.isfinite(column(table, m)).any()),
            DEFAULT_METRICS[-1],
        )
    files: list[Path] = []
    figures = []
    if y is not None:
        figures.append(("map", stability_map(table, x, y, metric=metric)))
    figures.append((metric, metric_plot(table, x, metric, by=by if by is not None else y)))
    for name, fig in figures:
        for fmt in formats:
            files.append(save_figure(fig, folder / f"{name}.{fmt}"))
    return files


__all__ = ["CLASS_COLORS", "DEFAULT_METRICS", "metric_plot", "plot_sweep", "stability_map"]
