"""Running a scenario to files (what ``defic-arm simulate`` and ``defic-arm demo`` do)."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

from defic_arm.analysis import Summary, null_space_drift, residual_phases, summarize
from defic_arm.errors import SimulationDivergedError, TrajectoryFormatError
from defic_arm.experiment import Experiment, build
from defic_arm.robot import Robot
from defic_arm.scenario import Scenario, shipped_scenario
from defic_arm.trajectory import Trajectory


@dataclass(frozen=True)
class RunResult:
    """What a scenario run wrote.

    Attributes:
        experiment: What ran (plant, controller, simulator), e.g. for :func:`defic_arm.viz.show`.
        trajectory: The log (partial if the run diverged).
        summary: Its metrics.
        files: The files written.
        diverged: The divergence message, or ``None``.
    """

    experiment: Experiment
    trajectory: Trajectory
    summary: Summary
    files: tuple[Path, ...]
    diverged: str | None = None

    def table(self) -> str:
        """The summary as an aligned two-column table."""
        rows = []
        for key, value in self.summary.to_dict().items():
            if isinstance(value, float):
                value = f"{value:.4g}"
            rows.append((key, "-" if value is None else str(value)))
        width = max(len(k) for k, _ in rows)
        lines = [f"{k:<{width}}  {v}" for k, v in rows]
        if self.diverged:
            lines.append(f"{'DIVERGED':<{width}}  {self.diverged}")
        return "\n".join(lines)


def run_scenario(
    scenario: str | os.PathLike[str] | Scenario,
    out: str | os.PathLike[str],
    *,
    controller: str | None = None,
    overrides: list[str] | None = None,
    html: bool = False,
    csv: bool = False,
    plots: bool = True,
    progress: bool = False,
) -> RunResult:
    """Build and run a scenario, and write its files.

    Writes ``OUT/trajectory.npz``, ``OUT/summary.json``, ``OUT/run.png`` (and ``run.html``,
    ``trajectory.csv`` if asked). A diverged run still writes what it computed.
    """
    if not isinstance(scenario, Scenario):
        scenario = Scenario.from_file(shipped_scenario(os.fspath(scenario)), overrides)
    elif overrides:
        scenario = scenario.with_overrides(overrides)
    experiment = build(scenario, controller=controller)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    diverged = None
    try:
        traj = experiment.run(progress=progress)
    except SimulationDivergedError as err:
        traj, diverged = err.trajectory, str(err)
        traj.meta.update(diverged_at=err.time, diverged=diverged)
    summary = summarize(traj)
    files = [traj.save(out / "trajectory.npz")]
    payload = summary.to_dict() | {"diverged": diverged}
    if traj.has_surface and experiment.controller.target.kind != "torque" and len(traj) > 1:
        # the paper's closed loop (17), on the plant's own dynamics: see analysis.closed_loop_residual
        payload["residual_17_rms"] = residual_phases(experiment.plant, traj).to_dict()
    if summary.settling_time is not None and experiment.plant.nv > 6:
        # self-motion of a redundant arm once the force has settled [rad]
        payload["null_space_drift"] = null_space_drift(experiment.plant, traj, after=summary.settling_time)
    (out / "summary.json").write_text(json.dumps(payload, indent=2) + "\n")
    files.append(out / "summary.json")
    if csv:
        files.append(traj.to_csv(out / "trajectory.csv"))
    if plots:
        from defic_arm.viz.plots import plot_run

        files.append(plot_run(traj, out / "run.png"))
    if html:
        from defic_arm.viz import export_html

        files.append(export_html(experiment.plant, traj, out / "run.html"))
    return RunResult(experiment, traj, summary, tuple(files), diverged)


def robot_of(trajectory: Trajectory) -> Robot:
    """Load again the robot a trajectory was recorded on (its name or URDF, frame and locked joints).

    Raises:
        TrajectoryFormatError: The trajectory does not say which robot it came from.
    """
    meta = trajectory.meta
    if not meta.get("robot_source"):
        raise TrajectoryFormatError("the trajectory does not name its robot (meta 'robot_source' is missing)")
    return Robot.load(meta["robot_source"], frame=meta.get("frame"), locked_joints=meta.get("locked_joints", "auto"))


def view(path: str | os.PathLike[str], out: str | os.PathLike[str] | None = None) -> Path:
    """Write the meshcat animation of a saved trajectory next to it (``run.npz`` -> ``run.html``) or to ``out``."""
    from defic_arm.viz import export_html

    traj = Trajectory.load(path)
    target = Path(out) if out is not None else Path(path).with_suffix(".html")
    return export_html(robot_of(traj), traj, target)


def demo(out: str | os.PathLike[str], *, progress: bool = False) -> list[Path]:
    """The main job: the paper's figures and a Panda pushing on a wall; returns the files written.

    Fig. 5 and Fig. 6 on the rail, then the Panda with DEFIC: summary, plots and a meshcat animation.
    """
    from defic_arm.paper import write_figure

    out = Path(out)
    files: list[Path] = []
    for figure in (5, 6):
        files += write_figure(figure, out / f"paper_fig{figure}")
    result = run_scenario("panda_wall", out / "panda_wall", html=True, progress=progress)
    files += list(result.files)
    return files
