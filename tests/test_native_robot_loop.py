"""The compiled law alone, as a robot's 1 kHz loop calls it: the simulation's torques when given the simulation's
inputs, the tool's weight compensated on its own side, jitter counted in its integrals, and the example loop
against the simulator in another process at 1 kHz of wall-clock time."""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

import numpy as np
import pytest
from native_cases import TOL, differences, require_native, run_engine

from defic_arm.experiment import build
from defic_arm.scenario import load_scenario

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module", autouse=True)
def _native():
    require_native()


@pytest.mark.parametrize(
    ("scenario", "overrides"),
    [
        ("panda_wall", ["simulation.duration=1.5"]),
        ("panda_polish", ["simulation.duration=2.5"]),  # the motion task, the touch clock and the path
        ("rail_tracking", ["simulation.duration=1.0"]),  # a force profile
        ("ur5_wipe", ["simulation.duration=1.5", 'controller.name="defic_ad"']),
    ],
)
def test_the_law_alone_computes_the_simulation_s_torques(scenario, overrides):
    """Given each tick's q, v and measured wrench and the control period, the law gives the logged torque."""
    from defic_arm.native.realtime import CompiledLaw

    python = run_engine(scenario, overrides, "python")
    traj, ex = python.trajectory, python.experiment
    law = CompiledLaw.from_experiment(build(ex.scenario))
    tau = np.array([law(traj.q[k], traj.v[k], traj.f_meas[k], traj.dt).copy() for k in range(len(traj))])
    assert np.max(np.abs(tau - traj.tau)) <= TOL * max(1.0, np.abs(traj.tau).max())
    for name, state in law.states.items():  # the law's integrators after the last tick, as the Python law's
        np.testing.assert_allclose(state, ex.controller.states[name], rtol=0, atol=TOL * max(1.0, np.abs(state).max()))
    assert law.time == pytest.approx(len(traj) * traj.dt)


def test_the_torque_limit_is_the_one_the_law_was_built_with():
    from defic_arm.native.realtime import CompiledLaw

    ex = build(load_scenario("panda_wall", ["simulation.torque_limit=3.0"]))
    law = CompiledLaw.from_experiment(ex)
    tau = law(ex.q0, np.zeros(7), np.array([-500.0, 0, 0, 0, 0, 0]), 1e-3)  # a huge push: the law saturates
    assert np.all(np.abs(tau) <= 3.0) and np.any(np.abs(tau) == 3.0)


def test_the_tool_weight_is_compensated_on_the_controller_s_side():
    """A raw reading with the tool's weight in, the law subtracting its estimate: the run of a sensor that
    compensates (the same numbers; the rotation comes from the law's own model)."""
    from defic_arm.native.realtime import CompiledLaw, CompiledPlant

    tool = ["sensor.tool_mass=0.6", "sensor.tool_com=[0.0, 0.01, 0.05]", "simulation.duration=1.0"]
    python = run_engine("panda_wall", [*tool, "sensor.compensate_tool=true"], "python").trajectory
    ex = build(load_scenario("panda_wall", [*tool, "sensor.compensate_tool=false"]))
    plant = CompiledPlant(ex)
    law = CompiledLaw.from_experiment(ex, tool_mass=0.6, tool_com=np.array([0.0, 0.01, 0.05]))
    taus = []
    for _ in range(len(python)):
        obs = plant.observe()
        tau = law(obs["q"], obs["v"], obs["f_meas"], plant.dt).copy()
        taus.append(tau)
        plant.advance(tau)
    taus = np.array(taus)
    assert np.max(np.abs(taus - python.tau)) <= TOL * max(1.0, np.abs(python.tau).max())


def test_jitter_is_counted_in_the_integrals_and_the_clock(rng):
    """Periods of 1 ms +- 30 %: the law integrates over each; its clock is their sum; the force still settles."""
    from defic_arm.native.realtime import CompiledLaw, CompiledPlant

    ex = build(load_scenario("panda_wall", ["simulation.duration=2.0"]))
    plant = CompiledPlant(ex)
    law = CompiledLaw.from_experiment(ex)
    periods = 1e-3 * (1.0 + 0.3 * rng.uniform(-1.0, 1.0, 2000))
    forces = []
    for period in periods:
        obs = plant.observe()
        plant.advance(law(obs["q"], obs["v"], obs["f_meas"], period).copy())
        forces.append(float(obs["f_ext"][:3] @ obs["normal"]))
    assert law.time == pytest.approx(periods.sum(), rel=1e-12)
    assert np.mean(forces[-200:]) == pytest.approx(10.0, abs=0.3)
    # the same periods, the same law: a second run gives the same torques (nothing survives in Data)
    plant2, law2 = CompiledPlant(ex), CompiledLaw.from_experiment(ex)
    for period, f in zip(periods[:300], forces[:300], strict=True):
        obs = plant2.observe()
        plant2.advance(law2(obs["q"], obs["v"], obs["f_meas"], period).copy())
        assert float(obs["f_ext"][:3] @ obs["normal"]) == f


def _example():
    folder = str(ROOT / "examples")
    if folder not in sys.path:  # the spawned process imports the server's module by its name, from sys.path
        sys.path.insert(0, folder)
    return importlib.import_module("hardware_loop")


def test_the_example_loop_drives_the_simulator_in_another_process_at_1_khz():
    """The documented loop against the simulated robot at 1 kHz of wall-clock time: it presses the wall with
    10 N and reports the law's compute latency (a shared machine: nothing about time is asserted but order)."""
    report = _example().run("panda_wall", 2.0)
    print(report.text())
    assert report.ticks >= 1900
    assert report.final_force == pytest.approx(10.0, abs=1.0)
    median, p99, worst = report.latency_us
    assert 0 < median <= p99 <= worst
    assert report.law_time == pytest.approx(2.0, rel=0.05)


def test_a_run_of_the_example_s_scenario_in_simulation_agrees_with_python():
    """The example's settings (a tool on the sensor, compensated in the law) run compiled as in Python."""
    example = _example()
    overrides = example._scenario_overrides(1.0)
    compiled = run_engine("panda_wall", overrides, "compiled").trajectory
    python = run_engine("panda_wall", overrides, "python").trajectory
    assert max(differences(compiled, python).values()) <= TOL
