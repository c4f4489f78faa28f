"""Bad input, as a user and as an attacker would give it: every case stops with exit status 2 and a message
that names the value, before any simulation; none ends in a traceback. One table, one row per case."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from defic_arm.cli import main

#: (arguments after ``simulate panda_wall --quiet --out DIR``, a piece of the message).
SET_CASES = [
    (["--set", "simulation.physics_dt=1e-300"], "physics steps"),
    (["--set", "simulation.physics_dt=1e-8"], "above simulation.max_steps"),
    (["--set", "simulation.duration=1e5"], "above simulation.max_steps"),
    (["--set", "simulation.duration=1e300"], "above simulation.max_steps"),
    (["--set", "simulation.duration=60", "--set", "simulation.max_log_mb=1"], "above simulation.max_log_mb=1"),
    (["--set", "sensor.gravity=0"], "sensor.gravity must have 3 entries"),
    (["--set", "sensor.tool_com=0"], "sensor.tool_com must have 3 entries"),
    (["--set", "sensor.tool_com_estimate=0"], "sensor.tool_com_estimate must have 3 entries"),
    (["--set", "sensor.seed=-1"], "sensor.seed must be a whole number >= 0"),
    (["--set", "sensor.delay=1e300"], "beyond any force sensor"),
    (["--set", "controller.gamma=1e-200", "--controller", "defic_aux"], "gamma must be >"),
    (["--set", "controller.K_V=-1"], "controller.K_V must be >= 0"),  # a gain of a law that is not running
    (["--set", "surface.stiffness=true"], "surface.stiffness must be a number, got True"),
    (["--set", "task.force=true"], "task.force must be a number, got True"),
    (["--set", "robot.payload_com=[0, 0, 0.1]"], "a payload's centre needs a mass"),
    (["--set", "name.x=1"], "name and description are top-level values, not sections"),
    (["--set", "robot.q0=[10, 0, 0, -1.5, 0, 1.5, 0]"], "robot.q0: joint 'panda_joint1' is at 10"),
    (["--set", "simulation.torque_limit=[1, 2]"], "torque_limit must be 'none', 'urdf' or 7 values"),
    (["--set", "task.f_des=[0, 0, 0, 0, 0, 0, 0, 0]"], "desired force must have 3 (force), 6 (wrench) or nv=7"),
    (["--set", "task.f_des=[10.0, 0.0, 0.0]", "--set", 'path.kind="none"'], "does not press on the surface"),
    (["--set", "surface.restitution=0.05"], "restitution must be in (0.1353, 1]"),
    (["--set", 'surface.kind="torus"'], "surface.kind must be one of"),
    (["--set", 'path.kind="circle"'], "a circle path needs path.radius"),
    (["--frame", "panda_link8"], "--frame only go with --robot"),
    (["--force", "5"], "--force only go with --robot"),
    (["--format", "png", "--set", 'motion.orientation="sideways"'], "motion.orientation must be one of"),
]


@pytest.mark.parametrize(("args", "message"), SET_CASES, ids=[" ".join(a) for a, _ in SET_CASES])
def test_a_bad_setting_exits_2_naming_it_before_any_work(args, message, tmp_path, capsys):
    assert main(["simulate", "panda_wall", "--quiet", "--out", str(tmp_path / "out"), *args]) == 2
    err = capsys.readouterr().err
    assert message in err, err
    assert "Traceback" not in err
    assert not (tmp_path / "out" / "run.npz").exists()  # nothing was simulated


#: (arguments after ``simulate --robot panda --quiet --out DIR``, a piece of the message).
ROBOT_CASES = [
    (["--force", "-3"], "--force is the push [N] and must be > 0, got -3.0"),
    (["--force", "nan"], "--force is the push [N] and must be > 0, got nan"),
    (["--direction", "1,0"], "--direction takes x,y,z (3 numbers), got '1,0'"),
    (["--frame", "no_such_frame"], "unknown frame 'no_such_frame'"),
]


@pytest.mark.parametrize(("args", "message"), ROBOT_CASES, ids=[" ".join(a) for a, _ in ROBOT_CASES])
def test_a_bad_flag_of_a_robot_run_exits_2_naming_the_flag(args, message, tmp_path, capsys):
    assert main(["simulate", "--robot", "panda", "--quiet", "--out", str(tmp_path / "out"), *args]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err, err
    assert not (tmp_path / "out" / "run.npz").exists()


def _scenario_file(tmp_path: Path, name: str, data: bytes) -> Path:
    path = tmp_path / name
    path.write_bytes(data)
    return path


FILE_CASES = [
    ("binary.toml", bytes(range(256)), "is not UTF-8 text"),
    ("utf16.toml", '[robot]\nname = "panda"\n'.encode("utf-16"), "is not UTF-8 text"),
    ("nul.toml", b'[robot]\nname = "panda"\x00\n', "holds NUL bytes"),
    ("deep.toml", b"a = " + b"[" * 5000 + b"]" * 5000 + b"\n", "nests arrays or tables too deeply"),
    ("bad.toml", b"[robot\nname=", "is not valid TOML"),
    ("list.toml", b'robot = ["panda"]\n', "scenario section [robot] must be a table"),
    ("empty.toml", b"", "has no [robot] section"),
    ("name.toml", b'name = 3\n[robot]\nname = "panda"\n', "the scenario's name must be a string"),
]


@pytest.mark.parametrize(("name", "data", "message"), FILE_CASES, ids=[c[0] for c in FILE_CASES])
def test_a_scenario_file_that_is_not_a_scenario_exits_2(name, data, message, tmp_path, capsys):
    path = _scenario_file(tmp_path, name, data)
    assert main(["simulate", str(path), "--quiet", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err, err


def test_an_out_that_is_a_file_or_unwritable_is_refused_before_the_run(tmp_path, capsys):
    afile = tmp_path / "a_file"
    afile.write_text("x")
    assert main(["simulate", "rail_1dof", "--quiet", "--out", str(afile)]) == 2
    assert "is a file, not a folder" in capsys.readouterr().err
    assert main(["simulate", "rail_1dof", "--quiet", "--out", "/proc/defic_arm_out"]) == 2
    assert "cannot write into --out '/proc/defic_arm_out'" in capsys.readouterr().err
    if os.geteuid() != 0:  # root writes anywhere: a read-only folder refuses only others
        ro = tmp_path / "ro"
        ro.mkdir(mode=0o500)
        assert main(["simulate", "rail_1dof", "--quiet", "--out", str(ro / "x")]) == 2


def test_bench_refuses_zero_repeats(capsys):
    with pytest.raises(SystemExit) as info:
        main(["bench", "--repeats", "0"])
    assert info.value.code == 2
    assert "must be a whole number >= 1, got 0" in capsys.readouterr().err


def test_a_damaged_trajectory_given_to_view_exits_2(tmp_path, capsys):
    (tmp_path / "half.npz").write_bytes(b"PK\x03\x04" + bytes(100))
    assert main(["view", str(tmp_path / "half.npz")]) == 2
    err = capsys.readouterr().err
    assert "defic-arm: error:" in err and "Traceback" not in err


def test_the_python_api_refuses_like_the_command_line():
    from defic_arm.analysis import summarize
    from defic_arm.errors import ConfigError
    from defic_arm.robot import Robot

    with pytest.raises(ConfigError, match="a robot is an example-robot-data name or a URDF path, got None"):
        Robot.load(None)  # type: ignore[arg-type]
    from conftest import run_rail

    with pytest.raises(ConfigError, match="the trajectory is empty"):
        summarize(run_rail(None, ["simulation.duration=0.01"]).slice(0))
