"""The compiled closed loop (defic_arm.native) against the Python reference: the model handed over as data gives
Pinocchio's numbers to 1e-12, every surface its distance and normal, and every shipped law on every shipped
scenario the Python trajectory to 1e-9 (relative, per array), with sensor noise, delay, filter, torque limits,
mismatch and disturbances."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from native_cases import LAWS, NO_MOTION, TOL, assert_same, both, differences, require_native, run_engine

from defic_arm import native
from defic_arm.controllers import make_controller
from defic_arm.controllers.fic import FIC
from defic_arm.errors import ConfigError, DeficArmError, SimulationInterruptedError
from defic_arm.native import handover
from defic_arm.robot import WORLD_ALIGNED, Robot
from defic_arm.scenario import Scenario, shipped_scenario, shipped_scenarios
from defic_arm.simulator import Disturbance, Simulator
from defic_arm.surfaces import Box, Cylinder, Mesh, Plane, Sphere, height_field
from defic_arm.targets.force import ForceTarget

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


@pytest.fixture(scope="module")
def core():
    require_native()
    from defic_arm.native import _loader

    return _loader.core()


def test_status_says_which_path_is_in_use():
    text = native.status()
    assert text.startswith("compiled: ") or text.startswith("python: ")
    assert native.available() == text.startswith("compiled: ")


# --------------------------------------------------------------------------------------------- the model


def _shipped_robots() -> dict[str, Robot]:
    robots = {}
    for name in shipped_scenarios():
        sc = Scenario.from_file(shipped_scenario(name))
        rc = sc.robot
        key = sc.robot_spec
        if key not in robots:
            robots[key] = Robot.load(
                key,
                frame=rc.frame,
                locked_joints=rc.locked_joints,
                package_dirs=[str(sc.resolve(d)) for d in rc.package_dirs],
            )
    return robots


@pytest.mark.parametrize("name", sorted(_shipped_robots()))
def test_the_model_handed_over_gives_pinocchios_numbers_to_1e_12(core, name, rng):
    """M, g, the frame Jacobian and aba of the C++ model (its binary archive) equal pin's, on every shipped robot."""
    robot = _shipped_robots()[name]
    model, data = robot.model, robot.data
    dyn = core.Dynamics(handover.model_archive(model))
    assert (dyn.nq, dyn.nv, dyn.name) == (model.nq, model.nv, model.name)
    assert dyn.frame_id(robot.frame_name) == robot.frame_id
    for _ in range(20):
        pin.seed(int(rng.integers(1 << 30)))
        q = pin.randomConfiguration(model)
        v, tau = rng.standard_normal(model.nv), rng.standard_normal(model.nv)
        M = pin.crba(model, data, q)
        np.testing.assert_allclose(dyn.crba(q), np.triu(M) + np.triu(M, 1).T, rtol=0, atol=1e-12)
        np.testing.assert_allclose(dyn.gravity(q), pin.computeGeneralizedGravity(model, data, q), rtol=0, atol=1e-12)
        J = pin.computeFrameJacobian(model, data, q, robot.frame_id, WORLD_ALIGNED).reshape(6, -1)
        Jc, R, p = dyn.frame_state(q, robot.frame_id)
        np.testing.assert_allclose(Jc, J, rtol=0, atol=1e-12)
        placement = robot.frame_placement(q)
        np.testing.assert_allclose(R, placement.rotation, rtol=0, atol=1e-12)
        np.testing.assert_allclose(p, placement.translation, rtol=0, atol=1e-12)
        np.testing.assert_allclose(dyn.aba(q, v, tau), pin.aba(model, data, q, v, tau), rtol=0, atol=1e-12)
        np.testing.assert_allclose(dyn.coriolis(q, v), pin.computeCoriolisMatrix(model, data, q, v), rtol=0, atol=1e-12)
        np.testing.assert_allclose(dyn.integrate(q, v), pin.integrate(model, q, v), rtol=0, atol=1e-12)


@pytest.mark.parametrize("scenario", ["rail_1dof", "panda_wall", "kinova_table", "ur5_wipe"])
def test_the_compiled_residual_of_17_is_the_python_loop_s_to_1e_12(core, scenario):
    """The summary's residual of (17), compiled, term by term the reference loop (continuous joints too)."""
    from defic_arm.analysis import closed_loop_residual
    from defic_arm.experiment import build

    ex = build(Scenario.from_file(shipped_scenario(scenario), ["simulation.duration=1.0"]))  # the rail's impact too
    traj = ex.run()
    python = closed_loop_residual(ex.plant, traj, compiled=False)
    compiled = closed_loop_residual(ex.plant, traj, compiled=True)
    assert compiled.shape == python.shape == (len(traj) - 1, ex.plant.nv)
    assert np.max(np.abs(compiled - python)) <= 1e-12 * max(1.0, float(np.max(np.abs(python))))
    assert np.max(np.abs(python)) > 1e-3  # a residual that is there to compare (the impact, the approach)


def test_a_damaged_archive_is_refused(core):
    with pytest.raises(Exception):  # noqa: B017 - boost.archive's error, whatever its type
        core.Dynamics(b"not an archive")


# --------------------------------------------------------------------------------------------- the surfaces


def _surfaces():
    V = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.3]])
    T = np.array([[0, 1, 2], [1, 3, 2]])
    x = np.linspace(-0.2, 0.2, 9)
    hf = height_field(x, x, 0.01 * np.sin(10 * x)[None, :] * np.cos(7 * x)[:, None])
    return {
        "plane": Plane([0.1, 0.2, 0.3], [0.0, 0.6, 0.8]),
        "sphere": Sphere([0.1, -0.2, 0.3], 0.25),
        "cylinder": Cylinder([0.0, 0.1, 0.0], [0.3, 0.4, 0.5], 0.2),
        "box": Box([0.1, 0.0, -0.1], [0.3, 0.2, 0.1], [0.1, -0.3, 0.7]),
        "mesh": Mesh(V, T),
        "mesh-up": Mesh(V, T, up=[0.0, 0.0, 1.0]),
        "height-field": hf,
        "height-field-smooth": hf.smoothed(),
    }


@pytest.mark.parametrize("kind", sorted(_surfaces()))
def test_every_surface_kind_gives_the_python_distance_and_normal(core, kind, rng):
    surface = _surfaces()[kind]
    compiled = core.Surface(handover.surface_spec(surface))
    points = rng.uniform(-0.6, 0.9, size=(300, 3))
    points[:20] = surface.closest_point(points[20]) + 1e-12 * rng.standard_normal((20, 3))  # on the surface
    if isinstance(surface, Mesh):
        points[20:40] = surface.vertices[rng.integers(0, len(surface.vertices), 20)] + [0.0, 0.0, 0.05]  # corners
    for p in points:
        d, n = surface.query(p)
        dc, nc = compiled.query(p)
        assert abs(dc - d) <= 1e-14 * max(1.0, abs(d)), (p, d, dc)
        if abs(d) > 1e-9:  # closer, around an edge, the direction is that of a difference of roundings
            np.testing.assert_allclose(nc, n, rtol=0, atol=1e-14)


# --------------------------------------------------------------------------------------------- the loop


def _law_cases() -> list:
    cases = []
    for scenario in shipped_scenarios():
        for label, law, settings in LAWS:
            cases.append(pytest.param(scenario, law, settings, id=f"{scenario}-{label}"))
    return cases


#: Seconds of each run in the law-by-scenario matrix: the approach, the impact and the first of the contact.
MATRIX_DURATION = 1.2

#: One rounding of an angle near 1 rad [rad]: the start state's perturbation that measures how far the Python
#: reference moves by itself (:func:`_reference_sensitivity`).
ONE_ROUNDING = 2.2e-16


def _reference_sensitivity(python) -> float:
    """How far the Python reference moves when its start configuration moves by one rounding.

    Where the loop amplifies roundings (an undamped arm flailing into its stops under FIC, an impact at 1 m/s
    whose friction, sized for the task's force, is stiffer than the physics step resolves), no other code that
    rounds differently can stay within 1e-9 of it: the reference is not reproducible to that itself.
    """
    ex = python.experiment
    try:
        nudged = ex.simulator.run(ex.duration, ex.q0 + ONE_ROUNDING)
    except DeficArmError as err:
        nudged = err.trajectory
    return max(differences(nudged, python.trajectory).values())


@pytest.mark.slow
@pytest.mark.parametrize(("scenario", "law", "settings"), _law_cases())
def test_every_shipped_law_on_every_shipped_scenario_equals_the_python_loop(core, scenario, law, settings):
    """To 1e-9; where the reference itself moves more than that under one rounding of its start (measured),
    as close to it as it is to itself."""
    overrides = list(settings)
    if law in NO_MOTION:
        overrides.append('path.kind="none"')
    overrides.append(f"simulation.duration={MATRIX_DURATION}")
    compiled, python = both(scenario, overrides, law)
    worst = max(differences(compiled.trajectory, python.trajectory).values())
    tol = TOL if worst <= TOL else max(TOL, 10.0 * _reference_sensitivity(python))
    assert_same(compiled, python, tol)


@pytest.mark.parametrize(
    ("scenario", "overrides"),
    [
        ("rail_1dof", []),  # Table I: the impacts on a 1e7 N/m wall, 3 s
        ("panda_wall", ["simulation.duration=2.0"]),
        ("panda_polish", ["simulation.duration=2.5"]),  # the touch, the dwell and the start of the circle
        ("kinova_table", ["simulation.duration=1.0"]),  # continuous joints: pin.integrate
    ],
)
def test_the_shipped_scenarios_as_shipped_equal_the_python_loop(core, scenario, overrides):
    compiled, python = both(scenario, overrides)
    assert_same(compiled, python)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("scenario", "overrides"),
    [
        ("panda_mesh", ["simulation.duration=3.0"]),  # coal against the same triangles, the law's smooth model
        ("xarm7_sphere", ["simulation.duration=2.5"]),
        ("ur5_wipe", ["simulation.duration=2.5"]),
        ("rail_tracking", []),
        ("panda_polish", []),  # the whole circle, 10 s
    ],
)
def test_the_long_shipped_scenarios_equal_the_python_loop(core, scenario, overrides):
    compiled, python = both(scenario, overrides)
    assert_same(compiled, python)


SENSOR = [
    "sensor.noise_std=0.3",
    "sensor.seed=7",
    "sensor.delay=0.003",
    "sensor.cutoff_hz=80.0",
    "sensor.bias=[0.1, -0.2, 0.3, 0.0, 0.01, 0.0]",
    "sensor.rate_hz=500.0",
    "sensor.tool_mass=0.4",
    "sensor.tool_com=[0.0, 0.0, 0.05]",
    "sensor.tool_mass_estimate=0.35",
]


@pytest.mark.parametrize(
    ("scenario", "overrides"),
    [
        pytest.param("panda_wall", [*SENSOR, "simulation.duration=1.5"], id="panda-sensor"),
        pytest.param(
            "rail_1dof", ["sensor.noise_std=0.2", "sensor.delay=0.002", "sensor.cutoff_hz=200.0"], id="rail-sensor"
        ),
        pytest.param(
            "panda_wall",
            ["simulation.torque_limit=4.0", "simulation.anti_windup=true", "simulation.duration=1.5"],
            id="panda-limit-antiwindup",
        ),
        pytest.param("rail_1dof", ["simulation.torque_limit=10.0", "task.approach_speed=0.2"], id="rail-limit"),
        pytest.param(
            "rail_1dof", ["simulation.torque_limit=10.0", "simulation.anti_windup=false"], id="rail-limit-windup"
        ),
        pytest.param("panda_wall", ["nominal.mass_scale=0.7", "simulation.duration=1.5"], id="panda-mismatch"),
        pytest.param("rail_1dof", ["nominal.mass_scale=0.625"], id="rail-mismatch"),
        pytest.param(
            "panda_wall",
            [
                "disturbance.wrench=[1.0, -2.0, 0.5]",
                "disturbance.torque=[0.1, 0.0, -0.2, 0.0, 0.05, 0.0, 0.1]",
                "disturbance.viscous=0.05",
                "disturbance.coulomb=0.02",
                "simulation.duration=1.5",
            ],
            id="panda-disturbances",
        ),
        pytest.param("panda_wall", ["robot.payload_mass=0.8", "simulation.duration=1.5"], id="panda-payload"),
        pytest.param(
            "panda_polish",
            ['surface.kind="box"', "surface.size=[0.4, 0.4, 0.1]", "simulation.duration=2.0"],
            id="panda-box",
        ),
        pytest.param(
            "xarm7_sphere",
            [
                'surface.kind="cylinder"',
                "surface.radius=0.15",
                "surface.axis=[0.0, 1.0, 0.0]",
                "simulation.duration=2.0",
            ],
            id="xarm7-cylinder",
        ),
        pytest.param(
            "panda_polish",
            ["nominal.surface_offset=[0.0, 0.0, 0.004]", "simulation.duration=2.0"],
            id="panda-surface-offset",
        ),
    ],
)
def test_imperfections_give_the_python_loop_s_numbers(core, scenario, overrides):
    """Noise (same seed), delay, filter, hold, bias, tool weight; torque limits with and without anti-windup;
    mass mismatch; unmeasured disturbances and friction; a payload; the box and the cylinder."""
    compiled, python = both(scenario, overrides)
    assert_same(compiled, python)


def test_a_disturbance_given_as_a_function_is_sampled_at_the_substep_times(core):
    def push(t: float) -> np.ndarray:
        return np.array([3.0 * math.sin(7.0 * t), 0.0, -1.0 + t])

    runs = []
    for engine in ("compiled", "python"):
        ex = run_engine("panda_wall", ["simulation.duration=1.0"], engine).experiment
        sim = ex.simulator
        sim2 = Simulator(
            sim.plant,
            ex.controller,
            sim.contact,
            physics_dt=sim.physics_dt,
            disturbance=Disturbance(wrench=push),
            engine=engine,
        )
        runs.append(sim2.run(0.8, ex.q0))
    diff = differences(*runs)
    assert max(diff.values()) <= TOL, diff


def test_a_law_written_in_python_runs_on_the_compiled_plant(core):
    """A law on the Controller contract that is not a shipped one: the compiled plant calls it back each tick."""

    class Pushy(FIC):
        name = "pushy"

        def _reference(self, q, v, J, tau_des):
            return super()._reference(q, v, J, tau_des) + 0.5 * v

    ex = run_engine("rail_1dof", ["simulation.duration=1.0"], "python").experiment
    sim = ex.simulator
    trajectories = []
    for engine in ("compiled", "python"):
        law = Pushy(ex.controller.robot, ForceTarget("force", [-5.0, 0.0, 0.0]), dt=1e-3, K_I=30.0)
        s = Simulator(sim.plant, law, sim.contact, physics_dt=sim.physics_dt, engine=engine)
        assert handover.law_unsupported(law) is not None
        trajectories.append(s.run(1.0, ex.q0))
    assert max(differences(*trajectories).values()) == 0.0


def test_auto_takes_python_for_a_law_of_its_own_and_compiled_refuses_a_surface_of_its_own(core, rail):
    class Own(FIC):
        name = "own"

    law = Own(rail.copy(), ForceTarget("force", [-5.0, 0.0, 0.0]), dt=1e-3, K_I=1.0)
    assert native.engine.choose(Simulator(rail, law)) is False

    class Wall(Plane):
        pass

    from defic_arm.contact import CompliantContact

    contact = CompliantContact(Wall([0.3, 0.0, 0.0], [-1.0, 0.0, 0.0]), stiffness=1e5)
    ctrl = make_controller("defic", rail.copy(), ForceTarget("force", [-5.0, 0.0, 0.0]), 1e-3, K_I=10.0)
    with pytest.raises(ConfigError, match="simulation.engine='compiled' cannot run here: the surface Wall"):
        native.engine.choose(Simulator(rail, ctrl, contact, physics_dt=5e-5, engine="compiled"))


def test_divergence_is_reported_as_the_python_loop_reports_it(core):
    compiled, python = both("rail_1dof", [], "fic")  # FIC is thrown off the wall at 0.25 s
    assert python.error_type == "SimulationDivergedError"
    assert_same(compiled, python)


def test_an_input_that_raises_keyboardinterrupt_stops_the_run_at_its_tick(core):
    ex = run_engine("rail_1dof", ["simulation.max_speed=1e300", "simulation.duration=0.3"], "python").experiment
    sim = ex.simulator

    def interrupt(t: float) -> np.ndarray:
        if t > 0.1:
            raise KeyboardInterrupt
        return np.zeros(1)

    caught = []
    for engine in ("compiled", "python"):
        s = Simulator(
            sim.plant,
            ex.controller,
            sim.contact,
            physics_dt=sim.physics_dt,
            disturbance=Disturbance(torque=interrupt),
            engine=engine,
        )
        with pytest.raises(SimulationInterruptedError) as info:
            s.run(0.3)
        caught.append(info.value)
    assert str(caught[0]) == str(caught[1])
    assert caught[0].step == caught[1].step
    assert max(differences(caught[0].trajectory, caught[1].trajectory).values()) == 0.0


def test_the_law_s_state_after_a_compiled_run_is_the_python_law_s(core):
    """The integrators, the clock and the touch come back into the Python law (its timeline, its states)."""
    compiled, python = both("panda_polish", ["simulation.duration=2.0"])
    lc, lp = compiled.experiment.controller, python.experiment.controller
    assert lc.timeline() == lp.timeline() and lc.timeline()["touch_time"] is not None
    for name, state in lp.states.items():
        np.testing.assert_allclose(lc.states[name], state, rtol=0, atol=TOL * max(1.0, np.abs(state).max()))


def test_batched_runs_over_threads_equal_the_runs_one_by_one(core):
    """Runs of one experiment with other gains, two threads: each trajectory is that of its own compiled run."""
    from defic_arm.experiment import build
    from defic_arm.native.batch import run_batch

    sc = Scenario.from_file(shipped_scenario("panda_wall"), ["simulation.duration=0.6", "sensor.noise_std=0.1"])
    ex = build(sc)
    gains = [{"K_I": 30.0}, {"K_I": 60.0}, {"K_I": 90.0}]
    batch = run_batch(ex, gains, threads=2)
    assert batch.errors == [None, None, None] and batch.physics_steps == 3 * 600 * ex.simulator.substeps
    for g, traj in zip(gains, batch.trajectories, strict=True):
        single = build(sc.replace(controller=g)).run()
        assert traj.meta["gains"] == single.meta["gains"]
        assert max(differences(traj, single).values()) == 0.0
