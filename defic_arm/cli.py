"""The ``defic-arm`` command line: it parses arguments and calls the package, nothing more.

Exit status: 0 for a run that did what the physics says (``settled``, ``not settled``, ``bouncing``,
``completed``), 1 for a diverged run, 2 for a user error (a bad value, a file that cannot be read or
written: the message names it, and nothing was simulated), 3 for a run that reached a joint limit, 4 for a
tool that lost contact, 5 for a tool that never touched, 130 for Ctrl-C (:mod:`defic_arm.outcome`).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from defic_arm.errors import DeficArmError


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``defic-arm``; returns the exit status (2 for a user error, with its message)."""
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except DeficArmError as err:
        print(f"defic-arm: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("defic-arm: interrupted", file=sys.stderr)
        return 130


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 1, got {text!r}") from err
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 1, got {value}")
    return value


def _parser() -> argparse.ArgumentParser:
    from defic_arm import __version__
    from defic_arm.controllers import CONTROLLERS
    from defic_arm.run import FIGURE_FORMATS
    from defic_arm.scenario import shipped_scenarios

    try:
        shipped = ", ".join(shipped_scenarios())
    except DeficArmError:  # an incomplete installation: say so when a scenario is asked for, not here
        shipped = "none found"
    laws = ", ".join(CONTROLLERS)
    parser = argparse.ArgumentParser(prog="defic-arm", description="DEFIC force control on Pinocchio robot models.")
    parser.add_argument("--version", action="version", version=f"defic-arm {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("simulate", help="run a scenario, write run.npz, summary.json, plots (and run.html)")
    p.add_argument("scenario", nargs="?", help=f"a scenario TOML file, or the name of a shipped one: {shipped}")
    p.add_argument("--robot", help="instead of a scenario: any example-robot-data name or URDF path")
    p.add_argument("--frame", help="with --robot: the contact frame (default: the package's tool-frame rule)")
    p.add_argument("--force", type=float, help="with --robot: pushing force [N] (default 10)")
    p.add_argument("--direction", help="with --robot: x,y,z from the tool to the surface (default: a table below)")
    p.add_argument(
        "--package-dir",
        action="append",
        default=[],
        metavar="DIR",
        help="with --robot URDF: a folder where its package:// meshes are found (repeatable; ROS_PACKAGE_PATH too)",
    )
    p.add_argument("--controller", help=f"law to run instead of the scenario's: {laws}")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE", help="override a setting")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--html", action="store_true", help="also write the self-contained meshcat page, run.html")
    p.add_argument("--csv", action="store_true", help="also write run.csv")
    p.add_argument(
        "--format", action="append", choices=FIGURE_FORMATS, help="figure format(s) of the run's plot (default png)"
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar, no table")
    p.set_defaults(func=_simulate)

    p = sub.add_parser("paper", help="reproduce the paper's Fig. 5 or Fig. 6 on the 1-DOF rail, with Table I")
    p.add_argument(
        "--figure", type=int, required=True, choices=(5, 6), help="5: FIC vs DEFIC; 6: DEFIC without and with (12)"
    )
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE", help="override a setting")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--quiet", action="store_true", help="no Table I comparison, no list of files")
    p.set_defaults(func=_paper)

    p = sub.add_parser("demo", help="the main job: the paper's figures, a Panda pushing on a wall and polishing")
    p.add_argument("--out", default="out/demo", help="output folder (default: out/demo)")
    p.add_argument("--quiet", action="store_true", help="no progress bars, no list of files, no headline numbers")
    p.set_defaults(func=_demo)

    p = sub.add_parser("bench", help="cost of one closed-loop tick on the Panda beside the Pinocchio calls it makes")
    p.add_argument("--ticks", type=_positive_int, default=3000, help="ticks timed per repeat (default 3000)")
    p.add_argument("--repeats", type=_positive_int, default=5, help="repeats; medians are reported (default 5)")
    p.add_argument("--json", action="store_true", help="print the report as JSON instead of a table")
    p.set_defaults(func=_bench)

    p = sub.add_parser("sweep", help="run a scenario over grids or samples of its values: one table of results")
    p.add_argument("scenario", help=f"a scenario (a TOML file, or a shipped one: {shipped}), or a sweep file")
    p.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUES",
        help="a parameter: start:stop:num[:log] or v1,v2",
    )
    p.add_argument("--controller", help=f"law to run instead of the scenario's: {laws}")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE", help="fixed for every run")
    p.add_argument("--seeds", type=_positive_int, help="sensor seeds per parameter set (default: the scenario's one)")
    p.add_argument("--out", required=True, help="the sweep's folder (started again, it runs only what is missing)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, help="local worker processes (default: one a core; 0: this process)")
    where.add_argument("--scheduler", metavar="ADDRESS", help="a Dask scheduler (tcp://host:8786): run on its cluster")
    p.add_argument("--trajectories", action="store_true", help="also save each run's trajectory (runs/RUN_ID.npz)")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    p.set_defaults(func=_sweep)

    p = sub.add_parser("plot-sweep", help="draw a sweep's table: a stability map, a metric against a parameter")
    p.add_argument("folder", help="a sweep's folder (--out of defic-arm sweep)")
    p.add_argument("--x", help="parameter on the x axis (default: the sweep's first)")
    p.add_argument("--y", help="parameter on the map's y axis (default: the sweep's second)")
    p.add_argument("--metric", help="metric drawn as contours and curves (default: settling_time)")
    p.add_argument("--by", help="one curve per value of this parameter (default: --y)")
    p.add_argument("--format", action="append", choices=FIGURE_FORMATS, help="figure format(s) (default png)")
    p.set_defaults(func=_plot_sweep)

    p = sub.add_parser("view", help="write the meshcat page (self-contained HTML) of a saved trajectory")
    p.add_argument("trajectory", help="a .npz trajectory written by simulate (run.npz), paper or demo")
    p.add_argument("--out", help="HTML file to write (default: the trajectory's path with .html: run.html)")
    p.add_argument("--live", action="store_true", help="also serve it in a live meshcat viewer (Ctrl-C to stop)")
    p.add_argument("--host", default="127.0.0.1", help="with --live: the address to serve on (default: loopback)")
    p.set_defaults(func=_view)

    p = sub.add_parser("robots", help="list the robots that can be loaded and the contact frame each would use")
    p.set_defaults(func=_robots)
    return parser


def _simulate(args: argparse.Namespace) -> int:
    from defic_arm.errors import ConfigError
    from defic_arm.run import run_scenario
    from defic_arm.scenario import Scenario

    if (args.scenario is None) == (args.robot is None):
        raise ConfigError("simulate takes a SCENARIO or --robot NAME_OR_URDF (one of the two)")
    scenario = args.scenario
    if args.robot is not None:
        if args.force is not None and not (math.isfinite(args.force) and args.force > 0):
            raise ConfigError(f"--force is the push [N] and must be > 0, got {args.force!r}")
        direction = None
        if args.direction is not None:
            try:
                direction = [float(x) for x in args.direction.split(",")]
            except ValueError as err:
                raise ConfigError(f"--direction takes x,y,z, got {args.direction!r}") from err
            if len(direction) != 3:
                raise ConfigError(f"--direction takes x,y,z (3 numbers), got {args.direction!r}")
        scenario = Scenario.for_robot(
            args.robot,
            frame=args.frame,
            force=10.0 if args.force is None else args.force,
            direction=direction,
            package_dirs=args.package_dir,
            overrides=args.set,
        )
    else:
        given = [f"--{n}" for n in ("frame", "force", "direction") if getattr(args, n) is not None]
        given += ["--package-dir"] if args.package_dir else []
        if given:
            raise ConfigError(
                f"{', '.join(given)} only go with --robot; with a scenario, set them in the file or with --set "
                "(robot.frame, task.force, surface.direction, robot.package_dirs)"
            )
    result = run_scenario(
        scenario,
        args.out,
        controller=args.controller,
        overrides=None if args.robot else args.set,
        html=args.html,
        csv=args.csv,
        formats=tuple(args.format or ["png"]),
        progress=not args.quiet,
    )
    if not args.quiet:
        print(result.table())
        print(f"wrote {', '.join(str(p) for p in result.files)}")
    elif result.exit_status:
        print(
            f"defic-arm: outcome {result.outcome}" + (f": {result.message}" if result.message else ""), file=sys.stderr
        )
    return result.exit_status


def _paper(args: argparse.Namespace) -> int:
    from defic_arm.files import check_output_folder
    from defic_arm.paper import report, run_figure, write_figure

    check_output_folder(args.out)  # before the runs
    curves = run_figure(args.figure, args.set)
    paths = write_figure(args.figure, args.out, curves=curves)
    if not args.quiet:
        print(report(args.figure, curves))
        print(f"wrote {', '.join(str(p) for p in paths)}")
    return 0


def _demo(args: argparse.Namespace) -> int:
    from defic_arm.run import demo

    headlines: list[str] = []
    files = demo(args.out, progress=not args.quiet, echo=headlines.append)
    if not args.quiet:
        print(f"demo written to {Path(args.out).resolve()}:")
        for f in files:
            print(f"  {f}")
        for text in headlines:  # what ran, in numbers: the last thing on the screen
            print(f"\n{text}")
    return 0


def _bench(args: argparse.Namespace) -> int:
    from defic_arm.bench import run_benchmark

    report = run_benchmark(ticks=args.ticks, repeats=args.repeats)
    print(json.dumps(report.to_dict(), indent=2) if args.json else report.table())
    return 0


def _sweep(args: argparse.Namespace) -> int:
    from defic_arm.sweep import SweepIncompleteError, describe, run_sweep
    from defic_arm.sweep.spec import spec_from_command_line

    spec = spec_from_command_line(
        args.scenario,
        grids=args.grid,
        overrides=args.set,
        seeds=args.seeds,
        controller=args.controller,
        trajectories=args.trajectories,
    )
    try:
        table = run_sweep(spec, out=args.out, workers=args.workers, scheduler=args.scheduler, progress=not args.quiet)
    except SweepIncompleteError as err:
        print(f"defic-arm: {err}", file=sys.stderr)
        return 1
    if not args.quiet:
        print(describe(table))
        print(f"wrote {Path(args.out) / 'results.parquet'} and results.csv beside it")
    return 0


def _plot_sweep(args: argparse.Namespace) -> int:
    from defic_arm.viz.maps import plot_sweep

    files = plot_sweep(args.folder, x=args.x, y=args.y, metric=args.metric, by=args.by, formats=args.format or ["png"])
    print(f"wrote {', '.join(str(p) for p in files)}")
    return 0


def _view(args: argparse.Namespace) -> int:
    from defic_arm.run import robot_of, view

    path = view(args.trajectory, args.out)
    print(f"wrote {path} (open it in a browser: no server needed)")
    if args.live:
        from defic_arm.trajectory import Trajectory
        from defic_arm.viz.live import serve_forever

        traj = Trajectory.load(args.trajectory)
        serve_forever(robot_of(traj), traj, host=args.host)
    return 0


def _robots(args: argparse.Namespace) -> int:
    from defic_arm.robot import describe_robots

    for row in describe_robots():
        print(row)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
