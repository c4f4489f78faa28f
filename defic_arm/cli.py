"""The ``defic-arm`` command line: it parses arguments and calls the package, nothing more."""

from __future__ import annotations

import argparse
import json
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


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="defic-arm", description="DEFIC force control on Pinocchio robot models.")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("simulate", help="run a scenario, write trajectory.npz, summary.json and plots")
    p.add_argument(
        "scenario", nargs="?", help="a scenario TOML file, or the name of one in robots/ (rail_1dof, panda_wall)"
    )
    p.add_argument("--robot", help="instead of a scenario: any example-robot-data name or URDF path")
    p.add_argument("--frame", help="with --robot: the contact frame (default: the package's tool-frame rule)")
    p.add_argument("--force", type=float, default=10.0, help="with --robot: pushing force [N] (default 10)")
    p.add_argument("--direction", help="with --robot: x,y,z from the tool to the surface (default: a table below)")
    p.add_argument(
        "--controller", help="law to run instead of the scenario's (fic, fic_ad, defic, defic_aux, defic_ad)"
    )
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE", help="override a setting")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--html", action="store_true", help="also write a self-contained meshcat animation, run.html")
    p.add_argument("--csv", action="store_true", help="also write trajectory.csv")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no table")
    p.set_defaults(func=_simulate)

    p = sub.add_parser("paper", help="reproduce the paper's Fig. 5 or Fig. 6 on the 1-DOF rail")
    p.add_argument("--figure", type=int, required=True, choices=(5, 6))
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE", help="override a setting")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=_paper)

    p = sub.add_parser("demo", help="the main job: the paper's figures and a Panda pushing on a wall")
    p.add_argument("--out", default="out/demo", help="output folder (default: out/demo)")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=_demo)

    p = sub.add_parser("bench", help="cost of one closed-loop tick on the Panda beside the Pinocchio calls it makes")
    p.add_argument("--ticks", type=int, default=3000, help="ticks timed per repeat (default 3000)")
    p.add_argument("--repeats", type=int, default=5, help="repeats; medians are reported (default 5)")
    p.set_defaults(func=_bench)

    p = sub.add_parser("view", help="write the meshcat animation (self-contained HTML) of a saved trajectory")
    p.add_argument("trajectory", help="a trajectory.npz written by simulate, paper or demo")
    p.add_argument("--out", help="HTML file to write (default: the trajectory's path with .html)")
    p.add_argument("--live", action="store_true", help="also serve it in a live meshcat viewer (Ctrl-C to stop)")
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
        direction = None
        if args.direction is not None:
            try:
                direction = [float(x) for x in args.direction.split(",")]
            except ValueError as err:
                raise ConfigError(f"--direction takes x,y,z, got {args.direction!r}") from err
        scenario = Scenario.for_robot(
            args.robot, frame=args.frame, force=args.force, direction=direction, overrides=args.set
        )
    result = run_scenario(
        scenario,
        args.out,
        controller=args.controller,
        overrides=None if args.robot else args.set,
        html=args.html,
        csv=args.csv,
        progress=not args.quiet,
    )
    if not args.quiet:
        print(result.table())
        print(f"wrote {', '.join(str(p) for p in result.files)}")
    return 1 if result.diverged else 0


def _paper(args: argparse.Namespace) -> int:
    from defic_arm.paper import write_figure

    paths = write_figure(args.figure, args.out, args.set)
    if not args.quiet:
        print(f"wrote {', '.join(str(p) for p in paths)}")
    return 0


def _demo(args: argparse.Namespace) -> int:
    from defic_arm.run import demo

    files = demo(args.out, progress=not args.quiet)
    if not args.quiet:
        print(f"demo written to {Path(args.out).resolve()}:")
        for f in files:
            print(f"  {f}")
    return 0


def _bench(args: argparse.Namespace) -> int:
    from defic_arm.bench import run_benchmark

    report = run_benchmark(ticks=args.ticks, repeats=args.repeats)
    print(report.table())
    print(json.dumps(report.to_dict(), indent=2))
    return 0


def _view(args: argparse.Namespace) -> int:
    from defic_arm.run import robot_of, view

    path = view(args.trajectory, args.out)
    print(f"wrote {path} (open it in a browser: no server needed)")
    if args.live:
        import time

        from defic_arm.trajectory import Trajectory
        from defic_arm.viz import show

        traj = Trajectory.load(args.trajectory)
        show(robot_of(traj), traj, open_browser=False)
        try:
            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:
            pass
    return 0


def _robots(args: argparse.Namespace) -> int:
    from defic_arm.robot import describe_robots

    for row in describe_robots():
        print(row)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
