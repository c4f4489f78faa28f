"""The highest stable ``K_I`` of DEFIC on the rail, for a given force sensor: measured, and predicted.

The case. DEFIC (4) on the paper's rail (``robots/rail_1dof.toml``: ``m = m_hat = 5 kg``, a 1e7 N/m wall of
restitution 0.597, ``f_des = -5 N``, 1 ms control), with the wall at zero gap: the cart starts at rest,
touching the wall with no force, and the law's first output pushes it with ``|f_des|``. The run starts in
contact because the stability limit belongs to the contact loop: in free motion ``f_ext = 0`` and the sensor
closes no loop (its noise and bias enter open loop), so an approach would add 0.75 s of simulation and an
impact at 0.75 m/s whose bounce, not the loop, would decide the first half second. The step of the first
output is the excitation.

The criterion (:class:`StabilityCriterion`). A run of ``duration`` seconds is **stable** if it does not
diverge (no joint speed above ``max_speed``: :class:`~defic_arm.errors.SimulationDivergedError`) and if the
true contact force stays within ``band * |f_des|`` of ``f_des`` at every control tick of the last ``window``
seconds. Anything else (a growing oscillation, a cart that bounces, noise that the loop amplifies beyond the
band) counts as unstable. With a noisy sensor the "limit" is therefore operational: the highest gain at which
the force stays in the band, which falls as the noise grows, while the linear stability limit does not move.

The search (:func:`highest_stable_gain`). Both ends of the bracket are run first (the low end must be stable,
the high end unstable), then ``steps`` bisections at the geometric mean of the current bracket, each halving
its log-width: the limit is known to within a factor ``(hi / lo) ** (1 / 2**steps)``. Everything is seeded
and deterministic; the reported limit is the highest gain found stable.

The theory (:class:`Theory`). On a stiff wall the contact force follows the actuator far below the contact's
resonance ``sqrt(k / m)`` (1414 rad/s here), and the characteristic equation of the loop,
``m s^2 (s + K_I) + Z(s) (s + K_I H(s)) = 0`` (``Z = k + c s`` the wall, ``H`` the sensor), reduces to
``s + K_I H(s) = 0``: the DOB loop ``K_I H(s) / s`` of (9), which with an ideal sensor is stable for every
gain. A pure delay ``H = exp(-s tau_d)`` reaches phase margin zero at ``K_I = pi / (2 tau_d)``
(:attr:`Theory.pure_delay`). The sampled controller adds its own lag: the reading of tick ``k`` enters the
force integral after tick ``k``'s output, so it acts one period later, held for one period (half a period
more on average), ``1.5 dt`` in all; a sensor sampling every ``N`` control ticks adds ``(N - 1) dt / 2``.
:attr:`Theory.continuous` solves ``arg H(jw) = -pi / 2``, ``K_I = w / |H(jw)|`` with
``H = exp(-s T) / (1 + s / w_c)`` and that total delay ``T``. :attr:`Theory.sampled` is the exact linear
answer: the closed loop of plant, wall, sensor and controller as the simulator steps it (semi-implicit Euler
substeps, zero-order hold, the delay line, the hold, the filter), linearised about the pressed state (the
contact is linear while it presses), whose spectral radius reaches one at that gain.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from defic_arm.errors import ConfigError, SimulationDivergedError
from defic_arm.experiment import Experiment, build
from defic_arm.paper import rail_scenario
from defic_arm.sensor import SensorSpec
from defic_arm.simulator import Simulator
from defic_arm.validation import positive


@dataclass(frozen=True)
class StabilityCriterion:
    """When a run on the rail counts as stable (see the module docstring).

    Attributes:
        duration: Simulated time of each run [s].
        window: The last part of the run in which the force is checked [s].
        band: Half-width of the force band, relative to ``|f_des|``.
        max_speed: Cart speed above which the run has diverged [m/s].
    """

    duration: float = 0.6
    window: float = 0.2
    band: float = 0.2
    max_speed: float = 5.0

    def __post_init__(self) -> None:
        positive("criterion duration", self.duration)
        positive("criterion window", self.window)
        positive("criterion band", self.band)
        positive("criterion max_speed", self.max_speed)
        if self.window >= self.duration:
            raise ConfigError(f"criterion window={self.window} s must be shorter than duration={self.duration} s")


@dataclass(frozen=True)
class Verdict:
    """One run of the search.

    Attributes:
        K_I: The gain [1/s].
        stable: Whether the run met the criterion.
        max_error: Largest ``|f_ext - f_des|`` [N] in the window (``inf`` if the run diverged).
        diverged_at: Time of divergence [s], or ``None``.
    """

    K_I: float
    stable: bool
    max_error: float
    diverged_at: float | None = None


@dataclass(frozen=True)
class Theory:
    """What linear analysis predicts for the limit (see the module docstring).

    Attributes:
        pure_delay: ``pi / (2 tau_d)`` [1/s] for the sensor's delay alone; ``None`` without delay.
        total_delay: ``tau_d + 1.5 dt + (N - 1) dt / 2`` [s]: the sensor's delay and the sampling's lag.
        continuous: Phase margin zero of ``K_I exp(-s T) / (s (1 + s / w_c))`` with that delay [1/s].
        sampled: Spectral radius one of the exact sampled linear loop [1/s].
    """

    pure_delay: float | None
    total_delay: float
    continuous: float
    sampled: float


@dataclass(frozen=True)
class StabilityLimit:
    """The result of :func:`highest_stable_gain`.

    Attributes:
        sensor: The sensor searched.
        K_I: The highest gain found stable [1/s].
        K_I_unstable: The lowest gain found unstable [1/s]: the limit lies in ``[K_I, K_I_unstable]``.
        bracket: The bracket the search started from [1/s].
        steps: Number of bisections.
        criterion: The stability criterion.
        runs: Every run, in the order made.
        theory: The linear predictions.
    """

    sensor: SensorSpec
    K_I: float
    K_I_unstable: float
    bracket: tuple[float, float]
    steps: int
    criterion: StabilityCriterion
    runs: tuple[Verdict, ...] = field(repr=False)
    theory: Theory

    @property
    def ratio_to_sampled(self) -> float:
        """The measured limit over the exact linear one (1 when they agree)."""
        return self.K_I / self.theory.sampled


def _experiment(K_I: float) -> Experiment:
    """The rail, pressing from zero gap, with DEFIC of gain ``K_I`` and an ideal sensor."""
    return build(rail_scenario(["surface.gap=0.0", f"controller.K_I={K_I!r}"]), controller="defic")


def run_verdict(sensor: SensorSpec, K_I: float, criterion: StabilityCriterion = StabilityCriterion()) -> Verdict:
    """Run the rail once with this sensor and gain, and judge it by ``criterion``."""
    ex = _experiment(K_I)
    sim = Simulator(
        ex.plant,
        ex.controller,
        ex.simulator.contact,
        physics_dt=ex.simulator.physics_dt,
        sensor=sensor,
        max_speed=criterion.max_speed,
    )
    try:
        traj = sim.run(criterion.duration, ex.q0, meta={"study": "sensor_stability"})
    except SimulationDivergedError as err:
        return Verdict(K_I=K_I, stable=False, max_error=math.inf, diverged_at=err.time)
    f_des = float(ex.controller.target.wrench[0])
    last = traj.t >= traj.t[-1] - criterion.window
    max_error = float(np.abs(traj.f_ext[last, 0] - f_des).max())
    return Verdict(K_I=K_I, stable=max_error <= criterion.band * abs(f_des), max_error=max_error)


def highest_stable_gain(
    sensor: SensorSpec,
    *,
    bracket: tuple[float, float] = (50.0, 4000.0),
    steps: int = 8,
    criterion: StabilityCriterion = StabilityCriterion(),
) -> StabilityLimit:
    """The highest ``K_I`` that meets ``criterion`` with this sensor, by geometric bisection over ``bracket``.

    Raises:
        ConfigError: A bad bracket, or one whose low end is not stable or whose high end is not unstable.
    """
    lo, hi = (positive("bracket low", bracket[0]), positive("bracket high", bracket[1]))
    if not lo < hi:
        raise ConfigError(f"the bracket must be (low, high) with low < high, got {bracket!r}")
    if steps < 0:
        raise ConfigError(f"steps must be >= 0, got {steps!r}")
    runs = [run_verdict(sensor, lo, criterion), run_verdict(sensor, hi, criterion)]
    if not runs[0].stable:
        raise ConfigError(f"K_I={lo:g}, the bracket's low end, is already unstable ({runs[0]}): lower it")
    if runs[1].stable:
        raise ConfigError(f"K_I={hi:g}, the bracket's high end, is still stable ({runs[1]}): raise it")
    for _ in range(steps):
        mid = math.sqrt(lo * hi)
        verdict = run_verdict(sensor, mid, criterion)
        runs.append(verdict)
        lo, hi = (mid, hi) if verdict.stable else (lo, mid)
    return StabilityLimit(
        sensor=sensor,
        K_I=lo,
        K_I_unstable=hi,
        bracket=(float(bracket[0]), float(bracket[1])),
        steps=steps,
        criterion=criterion,
        runs=tuple(runs),
        theory=theory(sensor),
    )


# ---------------------------------------------------------------------------------------------- linear theory
def pure_delay_limit(delay: float) -> float:
    """``pi / (2 tau_d)`` [1/s]: the gain at which ``K_I exp(-s tau_d) / s`` has phase margin zero."""
    return math.pi / (2.0 * positive("delay", delay))


def _sensor_steps(sensor: SensorSpec, dt: float) -> tuple[int, int, float]:
    """Delay in ticks, hold in ticks and filter coefficient, as :class:`~defic_arm.sensor.ForceSensor` has them."""
    delay = round(sensor.delay / dt)
    hold = 1 if sensor.rate_hz is None else max(1, round(1.0 / (sensor.rate_hz * dt)))
    alpha = 1.0 if sensor.cutoff_hz is None else 1.0 - math.exp(-2.0 * math.pi * sensor.cutoff_hz * dt)
    return delay, hold, alpha


def continuous_limit(sensor: SensorSpec, dt: float) -> tuple[float, float]:
    """``(K_I, T)``: phase margin zero of ``K_I exp(-s T) / (s (1 + s / w_c))``, ``T`` the total delay [s]."""
    delay, hold, _ = _sensor_steps(sensor, dt)
    T = delay * dt + 1.5 * dt + (hold - 1) * dt / 2.0
    wc = math.inf if sensor.cutoff_hz is None else 2.0 * math.pi * sensor.cutoff_hz

    def phase_lag(w: float) -> float:  # -arg H(jw) - pi/2
        return w * T + (0.0 if math.isinf(wc) else math.atan(w / wc)) - math.pi / 2.0

    w = brentq(phase_lag, 1e-9, math.pi / (2.0 * T) * (1 + 1e-12))
    magnitude = 1.0 if math.isinf(wc) else 1.0 / math.hypot(1.0, w / wc)
    return w / magnitude, T


@dataclass(frozen=True)
class _RailLoop:
    """The rail's linear data: plant and nominal mass [kg], wall stiffness [N/m] and damping [N s/m], steps [s]."""

    mass: float
    mass_hat: float
    stiffness: float
    damping: float
    physics_dt: float
    substeps: int
    dt: float


def _rail_loop() -> _RailLoop:
    ex = _experiment(115.0)
    sim = ex.simulator
    return _RailLoop(
        mass=float(ex.plant.apparent_mass(ex.q0, sim.contact.plane.normal)),
        mass_hat=float(ex.controller.robot.apparent_mass(ex.q0, sim.contact.plane.normal)),
        stiffness=float(sim.contact.stiffness),
        damping=float(sim.contact_damping),
        physics_dt=sim.physics_dt,
        substeps=sim.substeps,
        dt=sim.control_dt,
    )


def _period_map(K_I: float, loop: _RailLoop, delay: int, hold: int, alpha: float) -> np.ndarray:
    """The linear map of the loop's state over one hold period (``hold`` control ticks).

    State, in deviations from the pressed equilibrium: ``[x, v, z, line_1..line_delay, held, y]``, with ``x``
    the cart's position toward the wall, ``z`` the force integral, ``line`` the delay line (oldest first),
    ``held`` the sample and ``y`` the filter's output. Per tick, as :class:`~defic_arm.simulator.Simulator` and
    :class:`~defic_arm.controllers.defic.DEFIC` do it: ``f = -k x - c v``; the sensor shifts, samples (at
    the first tick of the period) and filters; ``u = -K_I (m_hat v + z)``; ``z += dt (f_des - y)``; then the
    substeps ``v += h (u + f) / m``, ``x += h v``.
    """
    m, k, c, h = loop.mass, loop.stiffness, loop.damping, loop.physics_dt
    # one substep of (x, v) under force u: v' = v + h(u - k x - c v)/m, x' = x + h v'
    a = np.array([[1.0 - h * h * k / m, h * (1.0 - h * c / m)], [-h * k / m, 1.0 - h * c / m]])
    b = np.array([h * h / m, h / m])
    P, B = np.eye(2), np.zeros(2)
    for _ in range(loop.substeps):
        P, B = a @ P, a @ B + b
    n = 3 + delay + 2
    ix, iv, iz, iheld, iy = 0, 1, 2, 3 + delay, 4 + delay
    force = np.zeros(n)
    force[[ix, iv]] = [-k, -c]
    total = np.eye(n)
    for tick in range(hold):
        A = np.zeros((n, n))
        if delay:
            delayed = np.eye(n)[3]  # the oldest entry
            for i in range(delay - 1):
                A[3 + i, 4 + i] = 1.0
            A[3 + delay - 1] = force
        else:
            delayed = force
        A[iheld] = delayed if tick == 0 else np.eye(n)[iheld]
        A[iy] = (1.0 - alpha) * np.eye(n)[iy] + alpha * A[iheld]
        A[iz] = np.eye(n)[iz] - loop.dt * A[iy]
        u = -K_I * (loop.mass_hat * np.eye(n)[iv] + np.eye(n)[iz])  # uses z before this tick's update
        A[[ix, iv]] = P @ np.eye(n)[[ix, iv]] + np.outer(B, u)
        total = A @ total
    return total


def spectral_radius(K_I: float, sensor: SensorSpec, loop: _RailLoop | None = None) -> float:
    """Per-tick spectral radius of the sampled linear loop: below 1 exactly when it is stable."""
    loop = loop or _rail_loop()
    delay, hold, alpha = _sensor_steps(sensor, loop.dt)
    rho = float(np.abs(np.linalg.eigvals(_period_map(K_I, loop, delay, hold, alpha))).max())
    return rho ** (1.0 / hold)


def sampled_limit(
    sensor: SensorSpec, bracket: tuple[float, float] = (1.0, 1e5), loop: _RailLoop | None = None
) -> float:
    """The lowest gain in ``bracket`` at which the sampled linear loop's spectral radius reaches one [1/s].

    The search starts at the bracket's low end (stable there) and walks up by 2 % until the loop is unstable,
    then bisects: the first crossing, not another one further up.
    """
    loop = loop or _rail_loop()
    lo = bracket[0]
    if spectral_radius(lo, sensor, loop) >= 1.0:
        raise ConfigError(f"the sampled loop is already unstable at K_I={lo:g}")
    hi = lo * 1.02
    while spectral_radius(hi, sensor, loop) < 1.0:
        lo, hi = hi, hi * 1.02
        if hi > bracket[1]:
            raise ConfigError(f"the sampled loop is stable up to K_I={bracket[1]:g}")
    return float(brentq(lambda K: spectral_radius(K, sensor, loop) - 1.0, lo, hi, xtol=1e-6 * lo))


def theory(sensor: SensorSpec) -> Theory:
    """The linear predictions of the limit for this sensor on the rail (noise and bias do not enter)."""
    loop = _rail_loop()
    K_cont, T = continuous_limit(sensor, loop.dt)
    delay = round(sensor.delay / loop.dt) * loop.dt
    return Theory(
        pure_delay=pure_delay_limit(delay) if delay > 0 else None,
        total_delay=T,
        continuous=K_cont,
        sampled=sampled_limit(sensor, loop=loop),
    )


__all__ = [
    "StabilityCriterion",
    "StabilityLimit",
    "Theory",
    "Verdict",
    "continuous_limit",
    "highest_stable_gain",
    "pure_delay_limit",
    "run_verdict",
    "sampled_limit",
    "spectral_radius",
    "theory",
]
