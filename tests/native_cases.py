"""Helpers of the compiled loop's tests: build a scenario both ways, run it, and compare the two trajectories."""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pytest

from defic_arm import native
from defic_arm.errors import DeficArmError
from defic_arm.experiment import Experiment, build
from defic_arm.scenario import Scenario, shipped_scenario
from defic_arm.trajectory import ARRAY_NAMES, Trajectory

#: The agreement asked of the compiled loop: per array, ``max|a - b| <= TOL * max(1, max|b|)``.
TOL = 1e-9


def require_native() -> None:
    """Skip without the compiled module; fail instead in CI on a machine with a C++ compiler (a broken build)."""
    if native.available():
        return
    if os.environ.get("CI", "").lower() == "true" and shutil.which("c++"):
        pytest.fail(f"the compiled module is missing on a machine with a C++ compiler: {native.status()}")
    pytest.skip(native.status())


@dataclass
class Outcome:
    """What one engine's run gave: the trajectory (a partial one if it raised) and the error's text."""

    trajectory: Trajectory
    error: str = ""
    error_type: str = ""
    experiment: Experiment | None = field(default=None, repr=False)


def run_engine(
    scenario: str | Scenario, overrides: list[str], engine: str, controller: str | None = None, **run_args: Any
) -> Outcome:
    """Build ``scenario`` with ``overrides`` and run it on ``engine``; a raised run keeps its partial trajectory."""
    sc = scenario if isinstance(scenario, Scenario) else Scenario.from_file(shipped_scenario(scenario), overrides)
    if isinstance(scenario, Scenario) and overrides:
        sc = sc.with_overrides(overrides)
    ex = build(sc.with_overrides([f'simulation.engine="{engine}"']), controller=controller)
    try:
        return Outcome(ex.run(**run_args), experiment=ex)
    except DeficArmError as err:
        traj = getattr(err, "trajectory", None)
        if traj is None:
            raise
        return Outcome(traj, str(err), type(err).__name__, ex)


def differences(a: Trajectory, b: Trajectory) -> dict[str, float]:
    """``max|a - b| / max(1, max|b|)`` per array and state (``inf`` where shapes or NaN patterns differ)."""
    out: dict[str, float] = {}
    pairs = [(n, getattr(a, n), getattr(b, n)) for n in ARRAY_NAMES]
    pairs += [(f"state {n}", a.states.get(n), b.states[n]) for n in b.states]
    if set(a.states) != set(b.states):
        out["state names"] = np.inf
    for name, x, y in pairs:
        if x is None or np.shape(x) != np.shape(y):
            out[name] = np.inf
            continue
        finite = np.isfinite(y)
        if not np.array_equal(np.isfinite(x), finite):
            out[name] = np.inf
            continue
        if not finite.any():
            out[name] = 0.0
            continue
        out[name] = float(np.max(np.abs(x[finite] - y[finite])) / max(1.0, float(np.max(np.abs(y[finite])))))
    return out


def assert_same(compiled: Outcome, python: Outcome, tol: float = TOL) -> float:
    """The compiled run equals the Python one: arrays to ``tol``, meta and any error message exactly."""
    assert compiled.error == python.error, (compiled.error, python.error)
    assert compiled.error_type == python.error_type
    a, b = compiled.trajectory, python.trajectory
    diff = differences(a, b)
    bad = {k: v for k, v in diff.items() if not v <= tol}
    assert not bad, f"arrays differ beyond {tol:g}: {bad}"
    ma, mb = _without_engine(a.meta), _without_engine(b.meta)
    assert ma == mb, {k for k in set(ma) | set(mb) if ma.get(k) != mb.get(k)}
    return max(diff.values(), default=0.0)


def _without_engine(meta: dict[str, Any]) -> dict[str, Any]:
    """The meta with the scenario's ``simulation.engine`` (the one setting the two runs differ in) and the loop
    that ran (``loop``: what that setting chose) left out."""
    out = dict(meta)
    out.pop("loop", None)
    if isinstance(out.get("scenario"), dict):
        scenario = {k: dict(v) if isinstance(v, dict) else v for k, v in out["scenario"].items()}
        if isinstance(scenario.get("simulation"), dict):
            scenario["simulation"].pop("engine", None)
        out["scenario"] = scenario
    return out


def both(
    scenario: str | Scenario, overrides: list[str], controller: str | None = None, **run_args: Any
) -> tuple[Outcome, Outcome]:
    """The same run on the compiled engine and on the Python one."""
    compiled = run_engine(scenario, overrides, "compiled", controller, **run_args)
    python = run_engine(scenario, overrides, "python", controller, **run_args)
    return compiled, python


#: Every shipped law, as (registry name, settings): each momentum form, inertia model and damping space.
LAWS: list[tuple[str, str | None, list[str]]] = [
    ("fic", "fic", []),
    ("fic_ad", "fic_ad", ["controller.K_V=20.0"]),
    ("defic-paper", "defic", ['controller.momentum="paper"']),
    ("defic-exact", "defic", ['controller.momentum="exact"']),
    ("defic-diagonal", "defic", ['controller.inertia="diagonal"']),
    (
        "defic-exact-diagonal-nocoriolis",
        "defic",
        ['controller.momentum="exact"', 'controller.inertia="diagonal"', "controller.coriolis=false"],
    ),
    ("defic_aux", "defic_aux", ["controller.gamma=0.5"]),
    ("defic_ad-joint", "defic_ad", ['controller.damping="joint"', 'controller.b_hat="auto"']),
    ("defic_ad-task", "defic_ad", ['controller.damping="task"', "controller.b_hat=20.0"]),
    ("none", "none", []),
]

#: Laws that do not control the motion subspace: a scenario's path is dropped for them.
NO_MOTION = ("fic", "fic_ad", "none")
