"""The simulator: checks before work, divergence reports, reproducibility, manifold integration."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import panda_experiment, rail_experiment

from defic_arm.controllers import make_controller
from defic_arm.errors import ConfigError, SimulationDivergedError, SimulationInterruptedError
from defic_arm.robot import Robot
from defic_arm.simulator import Disturbance, Simulator
from defic_arm.targets.force import ForceTarget


def test_a_diverging_run_says_when_and_keeps_the_partial_trajectory():
    with pytest.raises(
        SimulationDivergedError, match=r"diverged between t=0\.2\d+ s and t=0\.2\d+ s \(control step"
    ) as info:
        rail_experiment("fic").run()
    err = info.value
    traj = err.trajectory
    assert len(traj) == err.step + 1
    assert traj.t[-1] == pytest.approx(err.time)
    assert np.all(np.isfinite(traj.q)) and np.all(np.isfinite(traj.tau))
    assert traj.meta["controller"] == "fic"


def _rail_with_torque(torque) -> Simulator:
    ex = rail_experiment("defic", ["simulation.max_speed=1e300"])
    sim = ex.simulator
    return Simulator(
        sim.plant, ex.controller, sim.contact, physics_dt=sim.physics_dt, disturbance=Disturbance(torque=torque)
    )


def test_nan_is_reported_as_divergence():
    sim = _rail_with_torque(lambda t: np.array([np.nan]) if t > 0.1 else np.zeros(1))
    with pytest.raises(SimulationDivergedError, match="non-finite") as info:
        sim.run(0.3)
    assert info.value.time == pytest.approx(0.1, abs=2e-3)


def test_ctrl_c_keeps_the_partial_log_and_marks_it():
    """Ctrl-C in the loop (a KeyboardInterrupt from the plant's input at t = 0.1 s) ends the run with its log so far."""

    def interrupt(t: float) -> np.ndarray:
        if t > 0.1:
            raise KeyboardInterrupt
        return np.zeros(1)

    with pytest.raises(SimulationInterruptedError, match=r"interrupted at t=0\.10\d+ s") as info:
        _rail_with_torque(interrupt).run(0.3)
    traj = info.value.trajectory
    assert len(traj) == info.value.step and traj.meta["interrupted_at"] == pytest.approx(traj.t[-1] + 1e-3)
    assert np.all(np.isfinite(traj.q))


def test_control_step_must_be_a_multiple_of_the_physics_step():
    with pytest.raises(ConfigError, match="control_dt=0.001 must be an integer multiple of physics_dt=3e-05"):
        rail_experiment(None, ["simulation.physics_dt=3e-5"])


def test_the_controller_must_not_share_the_plant_model(rail):
    ctrl = make_controller("defic", rail, ForceTarget("force", [-5, 0, 0]), 1e-3, K_I=1.0)
    with pytest.raises(ConfigError, match="the controller must use its own nominal model"):
        Simulator(rail, ctrl)


def test_bad_disturbance_shape_is_refused(rail):
    ctrl = make_controller("defic", rail.copy(), ForceTarget("force", [-5, 0, 0]), 1e-3, K_I=1.0)
    with pytest.raises(ConfigError, match="disturbance torque must have 1 entries, got 2"):
        Simulator(rail, ctrl, disturbance=Disturbance(torque=[1.0, 2.0]))


@pytest.mark.parametrize(("value", "message"), [("0.0", "duration must be > 0"), ("inf", "duration must be finite")])
def test_bad_duration_is_refused(value, message):
    with pytest.raises(ConfigError, match=message):
        rail_experiment(None, [f"simulation.duration={value}"])


def test_same_inputs_give_the_same_numbers():
    runs = [
        panda_experiment(["simulation.duration=0.5", "sensor.noise_std=0.5", "sensor.seed=7"]).run() for _ in range(2)
    ]
    for name in ("q", "v", "tau", "f_ext", "f_meas"):
        np.testing.assert_array_equal(getattr(runs[0], name), getattr(runs[1], name))


def test_continuous_joints_stay_on_the_manifold(kinova):
    """Kinova: nq = 9, nv = 6; pin.integrate keeps each (cos, sin) pair of unit norm."""
    ctrl = make_controller("defic", kinova.copy(), ForceTarget("force", [0.0, 0.0, 5.0]), 1e-3, K_I=30.0)
    traj = Simulator(kinova, ctrl, physics_dt=2e-4).run(0.3)
    assert traj.q.shape == (301, 9) and traj.v.shape == (301, 6)
    assert np.abs(traj.v).max() > 0.1
    for j in range(1, kinova.model.njoints):
        joint = kinova.model.joints[j]
        if joint.nq == 2:
            pair = traj.q[:, joint.idx_q : joint.idx_q + 2]
            np.testing.assert_allclose(np.linalg.norm(pair, axis=1), 1.0, atol=1e-9)


def test_a_given_torque_limit_clips_the_command():
    ex = rail_experiment("fic", ["simulation.torque_limit=[200.0]", "simulation.max_speed=1e3"])
    traj = ex.simulator.run(1.0)
    assert np.abs(traj.tau).max() == pytest.approx(200.0)


def test_the_urdf_effort_limits_clip_the_command():
    """Panda pressing 60 N: its wrist joints (12 N m in the URDF) saturate, and never exceed the limit."""
    q_ref = Robot.load("panda").q_ref.tolist()  # given: "auto" would pick a posture that holds 60 N
    ex = panda_experiment(["task.force=60.0", "surface.gap=0.0", "simulation.duration=0.5", f"robot.q0={q_ref}"])
    traj = ex.run()
    limit = ex.plant.effort_limit
    assert np.all(np.abs(traj.tau) <= limit + 1e-12)
    assert np.any(np.isclose(np.abs(traj.tau), limit))


def test_the_torque_limit_is_fixed_in_the_law_when_it_is_built(rail):
    """The limit is the law's own (a real robot's loop has it too): one law, one limit, whatever runs it."""
    target = ForceTarget("force", [-5.0, 0.0, 0.0])
    free = make_controller("fic", rail.copy(), target, 1e-3, K_I=115.0)
    limited = make_controller("fic", rail.copy(), target, 1e-3, K_I=115.0, torque_limit=[50.0])
    assert free.limit is None and limited.limit.tolist() == [50.0]
    assert np.abs(Simulator(rail, free, physics_dt=5e-5).run(0.3).tau).max() > 50.0
    assert np.abs(Simulator(rail, limited, physics_dt=5e-5).run(0.3).tau).max() == pytest.approx(50.0)
    with pytest.raises(
        ConfigError,
        match=r"torque_limit must be 'none', 'urdf' or 1 values > 0 \[N m\] \(one per joint\); got \[50.0, 1.0\]",
    ):
        make_controller("fic", rail.copy(), target, 1e-3, K_I=1.0, torque_limit=[50.0, 1.0])


def test_a_start_outside_the_joint_limits_is_refused_by_name(panda):
    ctrl = make_controller("none", panda.copy(), ForceTarget("torque", np.zeros(7)), 1e-3, K_I=0.0)
    q0 = panda.q_ref.copy()
    q0[3] = 10.0
    with pytest.raises(
        ConfigError, match=r"q0: joint 'panda_joint4' is at 10, outside its URDF limits \[-3.0718, -0.0698\]"
    ):
        Simulator(panda, ctrl, physics_dt=1e-4).run(0.1, q0)


def test_the_plant_stops_a_joint_at_its_urdf_limit(panda):
    """With no control the Panda falls; its joints stop a few milliradians beyond their limits, never far past."""
    ctrl = make_controller("none", panda.copy(), ForceTarget("torque", np.zeros(7)), 1e-3, K_I=0.0)
    sim = Simulator(panda, ctrl, physics_dt=1e-4)
    traj = sim.run(1.5)
    lim = sim.limits
    x = traj.q[:, lim.q_index]
    over = np.maximum(x - lim.upper, lim.lower - x).max()
    assert over > 0.0  # it reached a stop ...
    assert over < 0.05  # ... which held it within 0.05 rad (the stop's stiffness is M_jj (0.05 / h)^2)
    free = Simulator(panda, ctrl, physics_dt=1e-4, joint_stops=False).run(1.5)
    assert np.maximum(free.q[:, lim.q_index] - lim.upper, lim.lower - free.q[:, lim.q_index]).max() > 0.2


def test_zero_infinite_and_huge_effort_limits_mean_no_limit():
    robot = Robot.load("ur5")
    robot.model.effortLimit = np.array([0.0, np.inf, 1.7e308, 28.0, -1.0, 150.0])
    np.testing.assert_array_equal(robot.effort_limit, [np.inf, np.inf, np.inf, 28.0, np.inf, 150.0])


@pytest.mark.parametrize(
    ("value", "message"),
    [("-1e-4", "physics_dt must be > 0, got -0.0001"), ("nan", "physics_dt must be finite, got nan")],
)
def test_bad_physics_step_is_refused(value, message):
    with pytest.raises(ConfigError, match=message):
        rail_experiment(None, [f"simulation.physics_dt={value}"])
