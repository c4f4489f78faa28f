"""Any arm of example-robot-data, with no configuration: it settles on the surface, or says why it cannot."""

from __future__ import annotations

import json

import numpy as np
import pytest

from defic_arm.analysis import summarize
from defic_arm.cli import main
from defic_arm.errors import ConfigError, RobotLoadError
from defic_arm.experiment import build
from defic_arm.outcome import classify
from defic_arm.posture import choose_posture
from defic_arm.robot import Robot, describe_robots
from defic_arm.scenario import Scenario

ARMS = [
    "panda",
    "ur3",
    "ur5",
    "ur10",
    "kinova",
    "xarm7",
    "z1",
    "so100",
    "so101",
    "talos_arm",
    "bravo7_no_ee",
    "asr_twodof",
    "finger_edu",
]


@pytest.mark.slow
@pytest.mark.parametrize("name", ARMS)
def test_every_arm_settles_comes_to_rest_and_stays_inside_its_limits(name):
    """With no configuration: the force within 2 % of the desired one, every joint below 1e-3 rad/s before the
    end, no joint past its URDF position limit nor above its velocity limit at any sample."""
    ex = build(Scenario.for_robot(name))
    traj = ex.run()
    s = summarize(traj, ex.plant)
    print(
        f"{name}: final {s.final_force:.4f} N, settled at {s.settling_time} s, at rest from {s.rest_time} s, "
        f"velocity ratio {s.max_velocity_ratio:.3f}, drift {s.tangential_drift:.4f} m"
    )
    assert abs(s.final_force_error_rel) < 0.02
    assert s.settling_time is not None and s.settling_time < traj.t[-1]
    assert s.tangential_drift < 0.02
    assert s.rest_time is not None and s.rest_time < traj.t[-1]
    assert s.time_at_position_limit == 0.0 and s.max_velocity_ratio < 1.0
    assert classify(traj, s) == "settled"


def test_the_simulate_command_runs_any_arm_with_no_scenario(tmp_path):
    assert main(["simulate", "--robot", "ur5", "--force", "8", "--out", str(tmp_path), "--quiet"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["robot"] == "ur5" and summary["controller"] == "defic" and summary["outcome"] == "settled"
    assert abs(summary["final_force"] - 8.0) < 0.16


def test_a_planar_arm_pushes_sideways_when_it_cannot_push_down():
    robot = Robot.load("asr_twodof")  # two joints about z: the tool moves in a horizontal plane
    posture = choose_posture(robot)
    assert abs(posture.direction[2]) < 1e-12
    with pytest.raises(
        ConfigError, match=r"cannot push along \[0.0, 0.0, -1.0\].*directions it can push along: \[1, 0, 0\]"
    ):
        choose_posture(robot, np.array([0.0, 0.0, -1.0]))


def test_a_singular_reference_posture_is_replaced_by_a_clear_one():
    robot = Robot.load("finger_edu")  # neutral: the finger stretched straight, a singularity
    assert np.linalg.svd(robot.frame_jacobian(robot.q_ref)[:3], compute_uv=False)[-1] < 1e-9
    posture = choose_posture(robot)
    assert posture.source == "search" and posture.sigma_min > 0.05
    np.testing.assert_array_equal(choose_posture(robot).q, posture.q)  # seeded: the same every time


def test_a_posture_found_once_is_the_search_s_own_and_a_changed_model_is_searched_again(monkeypatch):
    """The memory of choose_posture gives what the search gives, and is keyed on the model's content."""
    from defic_arm import posture as module

    robot = Robot.load("finger_edu")
    searched = module._choose(robot, None, None, 0.0)
    calls = []
    monkeypatch.setattr(module, "_choose", lambda *a: calls.append(a) or searched)
    monkeypatch.setattr(module, "_FOUND", {})
    first, again = choose_posture(robot), choose_posture(Robot.load("finger_edu"))
    assert len(calls) == 1  # the same robot loaded again: found in memory
    np.testing.assert_array_equal(first.q, searched.q)
    np.testing.assert_array_equal(again.q, searched.q)
    again.q[:] = 0.0  # a caller's copy: the memory keeps its own
    np.testing.assert_array_equal(choose_posture(robot).q, searched.q)
    choose_posture(robot.with_payload(2.0))  # other inertias: searched again
    choose_posture(robot, force=5.0)  # another force: searched again
    assert len(calls) == 3


def test_a_surface_out_of_reach_is_reported_before_the_run():
    with pytest.raises(ConfigError, match="the surface is out of reach: it lies 2.67 m from the base of 'panda'"):
        build(Scenario.from_dict({"robot": {"name": "panda"}, "surface": {"point": [0, 0, 3.0], "normal": [0, 0, -1]}}))


def test_robots_listing_names_the_frame_each_would_use_or_why_it_cannot_serve():
    rows = {r.split()[0]: r for r in describe_robots(["panda", "baxter", "cassie", "iris"])}
    assert "frame=panda_hand_tcp" in rows["panda"]
    assert "frame=right_gripper" in rows["baxter"] and "base=fixed" in rows["baxter"]
    assert "cannot serve: robot 'cassie' is described by an SDF file" in rows["cassie"]
    assert "cannot serve: the model has no actuated joint left" in rows["iris"]


def test_a_robot_with_no_actuated_joint_is_refused():
    with pytest.raises(RobotLoadError, match="no actuated joint"):
        Robot.load("iris")
