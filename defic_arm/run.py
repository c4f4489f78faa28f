"""Running a scenario to files (what ``defic-arm simulate`` and ``defic-arm demo`` do).

A run folder holds the files of one run, written atomically and stamped with one run id: ``run.npz`` (the
trajectory), ``summary.json`` (the summary, its units and the outcome), ``run.png`` (and ``run.pdf`` or
``run.svg`` if asked), ``run.html`` (the meshcat page, if asked) and ``run.csv`` (if asked). Files of an
earlier run in the folder that this run does not write again are removed, so nothing stale is left beside
the new run. Two runs into one folder at once are refused (:class:`~defic_arm.files.FolderLock`). Whether the
folder can be written is checked before the simulation. A run that diverges or is interrupted (Ctrl-C)
still writes what it computed, marked in ``summary.json``.
"""

from __future__ import annotations

import os
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from defic_arm.analysis import UNITS, Summary, residual_phases, summarize
from defic_arm.errors import SimulationDivergedError, SimulationInterruptedError, TrajectoryFormatError
from defic_arm.experiment import Experiment, build
from defic_arm.files import FolderLock, check_output_folder, remove_stale, write_json
from defic_arm.outcome import EXIT_STATUS, classify
from defic_arm.robot import Robot
from defic_arm.scenario import Scenario, load_scenario
from defic_arm.trajectory import Trajectory

#: Every file a run may write into its folder.
RUN_FILES = ("run.npz", "summary.json", "run.png", "run.pdf", "run.svg", "run.html", "run.csv")

#: Figure formats the run's plot can be saved in.
FIGURE_FORMATS = ("png", "pdf", "svg")


@dataclass(frozen=True)
class RunResult:
    """What a scenario run did and wrote.

    Attributes:
        experiment: What ran (plant, controller, simulator), e.g. for :func:`defic_arm.viz.show`.
        trajectory: The log (partial if the run diverged or was interrupted).
        summary: Its metrics.
        outcome: One of :data:`defic_arm.outcome.OUTCOMES`.
        files: The files written.
        run_id: The id stamped into every file of the run.
        message: Why the run stopped early, or ``None``.
    """

    experiment: Experiment
    trajectory: Trajectory
    summary: Summary
    outcome: str
    files: tuple[Path, ...]
    run_id: str
    message: str | None = None

    @property
    def loop(self) -> str:
        """Which implementation of the closed loop ran: ``"compiled"``, or ``"python"`` and why not compiled."""
        from defic_arm.native import engine

        if self.trajectory.meta.get("loop") == "compiled":
            return "compiled"
        why = engine.python_reason(self.experiment.simulator)
        return f"python ({why})" if why else "python"

    @property
    def exit_status(self) -> int:
        """The exit status of ``defic-arm simulate`` for this outcome (:data:`defic_arm.outcome.EXIT_STATUS`)."""
        return EXIT_STATUS[self.outcome]

    def table(self) -> str:
        """The summary as an aligned table with units, the outcome last."""
        rows = []
        for key, value in self.summary.to_dict().items():
            if value is None or value == [] or value == ():
                continue
            if isinstance(value, float):
                value = f"{value:.4g}"
            elif isinstance(value, list):
                value = ", ".join(map(str, value))
            unit = UNITS.get(key, "")
            rows.append((key, f"{value} {unit}".strip()))
        rows.append(("outcome", self.outcome))
        rows.append(("loop", self.loop))
        if self.experiment.plant.welded_base:
            rows.append(("base", "welded to the world (example-robot-data gives this robot a floating base)"))
        width = max(len(k) for k, _ in rows)
        lines = [f"{k:<{width}}  {v}" for k, v in rows]
        if self.message:
            lines.append(f"{'':<{width}}  {self.message}")
        return "\n".join(lines)


def run_record(experiment: Experiment, traj: Trajectory, message: str | None = None) -> dict[str, Any]:
    """The summary of a run as plain data: every metric, the outcome, and the residual of (17) by phase."""
    summary = summarize(traj, experiment.plant)
    outcome = classify(traj, summary)
    record: dict[str, Any] = summary.to_dict() | {"outcome": outcome, "message": message}
    if traj.has_surface and experiment.controller.task.target is None and len(traj) > 1:
        # the paper's closed loop (17), on the plant's own dynamics: see analysis.closed_loop_residual
        record["residual_17_rms"] = residual_phases(experiment.plant, traj).to_dict()
    return record


def run_scenario(
    scenario: str | os.PathLike[str] | Scenario,
    out: str | os.PathLike[str],
    *,
    controller: str | None = None,
    overrides: list[str] | None = None,
    html: bool = False,
    csv: bool = False,
    plots: bool = True,
    formats: tuple[str, ...] = ("png",),
    progress: bool = False,
) -> RunResult:
    """Build and run a scenario, and write its files into the folder ``out`` (module docstring).

    Raises:
        ConfigError: A bad scenario, before any work.
        DeficArmError: ``out`` cannot be written (checked before the simulation), or another run holds it.
    """
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario, overrides)
    elif overrides:
        scenario = scenario.with_overrides(overrides)
    bad = [f for f in formats if f not in FIGURE_FORMATS]
    if bad:
        raise TrajectoryFormatError(f"figure format {bad[0]!r} is not one of {', '.join(FIGURE_FORMATS)}")
    folder = check_output_folder(out)
    experiment = build(scenario, controller=controller)
    if html:
        experiment.plant.check_meshes()
    run_id = uuid.uuid4().hex
    with FolderLock(folder):
        message = None
        try:
            traj = experiment.run(progress=progress, meta={"run_id": run_id})
        except (SimulationDivergedError, SimulationInterruptedError) as err:
            traj, message = err.trajectory, str(err)
            if isinstance(err, SimulationDivergedError):
                traj.meta.update(diverged_at=err.time, diverged=message)
        record = run_record(experiment, traj, message)
        outcome = record["outcome"]
        names = ["run.npz", "summary.json"]
        names += [f"run.{f}" for f in formats] if plots and len(traj) > 1 else []
        names += ["run.csv"] if csv else []
        names += ["run.html"] if html and outcome != "diverged" else []
        remove_stale(folder, list(RUN_FILES), set(names))
        files = [traj.save(folder / "run.npz")]
        payload = {
            "run_id": run_id,
            "scenario": scenario.name,
            "welded_base": experiment.plant.welded_base,
            "loop": traj.meta.get("loop"),
        }
        payload |= record | {"units": UNITS}
        files.append(write_json(folder / "summary.json", payload))
        if csv:
            files.append(traj.to_csv(folder / "run.csv"))
        if plots and len(traj) > 1:
            from defic_arm.viz.plots import plot_run, save_figure

            figure = plot_run(traj)
            files += [save_figure(figure, folder / f"run.{f}") for f in formats]
        if html and outcome != "diverged":
            from defic_arm.viz import export_html

            files.append(export_html(experiment.plant, traj, folder / "run.html"))
    summary = summarize(traj, experiment.plant)
    return RunResult(experiment, traj, summary, outcome, tuple(files), run_id, message)


def robot_of(trajectory: Trajectory) -> Robot:
    """Load again the robot a trajectory was recorded on (its name or URDF, frame and locked joints).

    Raises:
        TrajectoryFormatError: The trajectory does not say which robot it came from.
    """
    meta = trajectory.meta
    if not meta.get("robot_source"):
        raise TrajectoryFormatError("the trajectory does not name its robot (meta 'robot_source' is missing)")
    return Robot.load(
        meta["robot_source"],
        frame=meta.get("frame"),
        locked_joints=meta.get("locked_joints", "auto"),
        package_dirs=meta.get("package_dirs", ()),
    )


def view(path: str | os.PathLike[str], out: str | os.PathLike[str] | None = None) -> Path:
    """Write the meshcat page of a saved trajectory next to it (``run.npz`` -> ``run.html``) or to ``out``."""
    from defic_arm.viz import export_html

    traj = Trajectory.load(path)
    target = Path(out) if out is not None else Path(path).with_suffix(".html")
    return export_html(robot_of(traj), traj, target)


def demo(out: str | os.PathLike[str], *, progress: bool = False, echo: Any = None) -> list[Path]:
    """The main job: the paper's figures, a Panda pushing on a wall, and a Panda polishing; returns the files.

    Fig. 5 and Fig. 6 on the rail, then the Panda with DEFIC on the wall and on a table along a circle:
    summaries, plots and meshcat pages. ``echo``, a function of one string (``print``, a logger's ``info``),
    is given the headline numbers of what ran, each part as it is done: the paper's Table I beside the closed
    form for each figure (:func:`defic_arm.paper.report`), then the Panda runs side by side (the outcome and
    the metrics a reader of the README compares; ``summary.json`` holds all of them, with their units).
    """
    from defic_arm.paper import report, run_figure, write_figure

    out = Path(out)
    files: list[Path] = []
    for figure in (5, 6):
        curves = run_figure(figure)
        files += write_figure(figure, out / f"paper_fig{figure}", curves=curves)
        if echo is not None:
            echo(report(figure, curves))
    results: dict[str, RunResult] = {}
    for name in ("panda_wall", "panda_polish"):
        results[name] = run_scenario(name, out / name, html=True, progress=progress)
        files += list(results[name].files)
    if echo is not None:
        headline = {
            "f_des_normal": "desired normal force",
            "final_force": "final normal force",
            "impact_speed": "approach speed at the impact",
            "peak_contact_force": "peak contact force",
            "settling_time": "settled within 2 % at",
            "force_rms_error_rel": "normal force RMS error, working phase",
            "path_rms_error": "path RMS error, working phase",
            "orientation_max_error": "tool axis to the normal, max",
            "max_velocity_ratio": "largest joint speed / its URDF limit",
        }
        rows = [("outcome", [r.outcome for r in results.values()])]
        for key, text in headline.items():
            values = [r.summary.to_dict().get(key) for r in results.values()]
            if all(v is None for v in values):
                continue
            unit = UNITS.get(key, "")
            scale, unit = (1e3, "mm") if unit == "m" else (100.0, "%") if not unit else (1.0, unit)
            cells = ["-" if v is None else f"{scale * float(v):.4g}" for v in values]
            rows.append((f"{text} [{unit}]", cells))
        width = max(len(text) for text, _ in rows)
        lines = ["The Panda runs (DEFIC; every metric and its unit in each folder's summary.json)", ""]
        lines.append(f"{'':<{width}}  " + "  ".join(f"{name:>13}" for name in results))
        lines += [f"{text:<{width}}  " + "  ".join(f"{c:>13}" for c in cells) for text, cells in rows]
        echo("\n".join(lines))
    return files
