"""Shared fixtures: the paper's rail and the Panda, built once per session."""

from __future__ import annotations

import numpy as np
import pytest

from defic_arm.analysis import free_acceleration  # noqa: F401 - re-exported for the tests
from defic_arm.experiment import Experiment, build
from defic_arm.robot import Robot
from defic_arm.scenario import Scenario, shipped_scenario
from defic_arm.trajectory import Trajectory


def rail_experiment(controller: str | None = None, overrides: list[str] | None = None) -> Experiment:
    """The shipped Table I scenario, optionally with another law or settings."""
    return build(Scenario.from_file(shipped_scenario("rail_1dof"), overrides), controller=controller)


def run_rail(controller: str | None = None, overrides: list[str] | None = None) -> Trajectory:
    return rail_experiment(controller, overrides).run()


def panda_experiment(overrides: list[str] | None = None, controller: str | None = None) -> Experiment:
    return build(Scenario.from_file(shipped_scenario("panda_wall"), overrides), controller=controller)


@pytest.fixture(scope="session")
def panda() -> Robot:
    return Robot.load("panda")


@pytest.fixture(scope="session")
def kinova() -> Robot:
    return Robot.load("kinova")


@pytest.fixture(scope="session")
def rail() -> Robot:
    return rail_experiment().plant


@pytest.fixture
def rng() -> np.random.Generator:
    """A fresh seeded generator per test: its numbers do not depend on which tests ran before."""
    return np.random.default_rng(20261213)
