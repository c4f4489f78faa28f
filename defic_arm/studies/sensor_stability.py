"""The highest stable ``K_I`` of DEFIC on the rail for a given force sensor: measured, and predicted.

The case. DEFIC (4) on the paper's rail (``robots/rail_1dof.toml``: ``m = m_hat = 5 kg``, a 1e7 N/m wall of
restitution 0.597, ``f_des = -5 N``, 1 ms control), with the wall at zero gap: the cart starts at rest,
touching the wall with no force, and the law's first output pushes it with ``|f_des|``. The run starts in
contact because the stability limit belongs to the contact loop: in free motion ``f_ext = 0`` and the sensor
closes no loop (its noise and bias enter open loop), so an approach would only add 0.75 s of simulation and an
impact at 0.75 m/s whose bounce, not the loop, would rule the first half second. The step of the first output
into the wall is the excitation, the same for every gain and sensor.

The criterion (:class:`StabilityCriterion`). A run of ``duration`` seconds is **stable** if it does not
diverge (a cart speed above ``max_speed``: :class:`~defic_arm.errors.SimulationDivergedError`) and if the true
contact force stays within ``band * |f_des|`` of ``f_des`` at every control tick of the last ``window``
seconds. Anything else counts as unstable: a growing oscillation, a cart that keeps bouncing off the wall,
noise that the loop amplifies beyond the band, or a transient too slow to settle in ``duration - window``.
With a noisy sensor the limit is therefore operational: the highest gain at which the force stays in the band,
which falls as the noise grows although the linear stability limit does not move.

The search (:func:`highest_stable_gain`, :func:`highest_stable_gains`). Both ends of the bracket are run first
(the low end must be stable, the high end unstable), then ``steps`` bisections at the geometric mean of the
current bracket: the limit is known to within a factor ``(hi / lo) ** (1 / 2**steps)``. Everything is seeded
and deterministic; the reported limit is the highest gain found stable. (Stability need not be monotone in the
gain; bisection finds one crossing.) The runs are a sweep's (:mod:`defic_arm.sweep`): the study's scenario
(:func:`study_scenario`) with the sensor's values and the gain as parameters, judged in the worker by
:meth:`StabilityCriterion.judge`. :func:`highest_stable_gains` bisects for many sensors in lockstep, each
step one sweep over every sensor's next gain, so that the steps of all the sensors run in parallel.
:mod:`~defic_arm.studies.sensor_map` draws the same limit as a map over a sensor value and the gain.

The theory (:func:`theory`). The loop's characteristic equation is
``m s^2 (s + K_I) + Z(s) (s + K_I H(s)) = 0``, with ``Z = k + c s`` the wall and ``H`` the sensor; with an
ideal sensor it factors and is stable for every gain. On a stiff wall (resonance ``sqrt(k / m) = 1414
rad/s``) and below it, it reduces to ``s + K_I H(s) = 0``: the DOB loop ``K_I H(s) / s`` of (9).

- :attr:`Theory.pure_delay`: ``H = exp(-s tau_d)`` reaches phase margin zero at ``K_I = pi / (2 tau_d)``.
- :attr:`Theory.continuous`: the sampled controller adds its own lag. The reading of tick ``k`` enters the
  force integral after tick ``k``'s output and acts, held, over the next period: ``1.5 dt`` on average. A sensor
  that samples every ``N`` ticks adds ``(N - 1) dt / 2``; the filter as discretised (the current sample
  enters, ``y_k = y_{k-1} + alpha (u_k - y_{k-1})``) is the continuous one advanced by ``dt / 2``. With the
  total delay ``T``, solve ``arg H(jw) = -pi / 2``, ``K_I = w / |H(jw)|``, ``H = exp(-s T) / (1 + s / w_c)``.
  An approximation: it ignores the wall's resonance and holds while ``w`` is well below the sampling rates.
- :attr:`Theory.sampled`: the exact linear answer. The closed loop of cart, wall, sensor and controller as the
  simulator steps it (semi-implicit Euler substeps, zero-order hold, delay line, hold, filter) is linear while
  the wall presses (:mod:`defic_arm.studies.rail_model`); the gain at which its spectral radius reaches one is
  the small-signal limit. While the
  cart stays pressed this model reproduces the simulator to 1e-10 N.
- :attr:`Theory.no_lift_off`: the step into the wall overshoots, and a sensor that lags lets it overshoot far
  enough for the rebound to lift the cart off. Contact then breaks the linear model: the cart bounces, and the
  bouncing grows at gains the linear loop would tolerate. This is the highest gain at which the linear
  response to the starting step never asks the wall to pull: below it the simulated run *is* the linear
  response. The measured limit lies between this bound and :attr:`Theory.sampled` (a small-signal
  instability is caught by the band even without lift-off).
- :attr:`Theory.noise`: the gain at which ``NOISE_SIGMAS`` standard deviations of the linear loop's stationary
  force error, driven by the sensor's white noise, fill the band.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
from scipy.optimize import brentq

from defic_arm.errors import ConfigError, DeficArmError
from defic_arm.experiment import Experiment, build
from defic_arm.paper import rail_scenario
from defic_arm.scenario import Scenario
from defic_arm.sensor import SensorSpec
from defic_arm.studies import rail_model
from defic_arm.studies.rail_model import RailLoop, rail_loop, sensor_steps
from defic_arm.trajectory import Trajectory
from defic_arm.validation import positive

#: Peak of the force error in the window, in standard deviations of the linear loop's noise response, that
#: :attr:`Theory.noise` assumes: about the largest of a few hundred correlated Gaussian samples.
NOISE_SIGMAS = 3.0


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

    def judge(self, experiment: Experiment, trajectory: Trajectory) -> dict[str, Any]:
        """A sweep's measure: whether the run met the criterion (module docstring), as table columns.

        Returns ``stable`` (bool), ``max_error`` (largest ``|f_ext - f_des|`` in the window [N], ``inf`` if the run
        diverged), ``diverged_at`` ([s] or ``None``) and ``verdict`` (``"stable"``, ``"unstable"`` or
        ``"diverged"``).
        """
        if "diverged_at" in trajectory.meta:
            return {
                "stable": False,
                "max_error": math.inf,
                "diverged_at": float(trajectory.meta["diverged_at"]),
                "verdict": "diverged",
            }
        f_des = rail_loop(experiment).f_des
        last = trajectory.t >= trajectory.t[-1] - self.window
        max_error = float(np.abs(trajectory.f_ext[last, 0] - f_des).max())
        stable = max_error <= self.band * abs(f_des)
        return {
            "stable": stable,
            "max_error": max_error,
            "diverged_at": None,
            "verdict": "stable" if stable else "unstable",
        }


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
    """What linear analysis predicts for the limit (see the module docstring), gains in [1/s].

    Attributes:
        pure_delay: ``pi / (2 tau_d)`` for the sensor's delay alone; ``None`` without delay.
        total_delay: ``tau_d + 1.5 dt + (N - 1) dt / 2`` [s]: the sensor's delay and the sampling's lags.
        continuous: Phase margin zero of ``K_I exp(-s T) / (s (1 + s / w_c))`` (``T`` less ``dt / 2`` with a filter).
        sampled: Spectral radius one of the exact sampled linear loop: the small-signal limit.
        no_lift_off: The highest gain whose linear response to the starting step never pulls on the wall.
        noise: The gain at which ``NOISE_SIGMAS`` standard deviations of the noise-driven force error fill the
            band; ``None`` without noise.
    """

    pure_delay: float | None
    total_delay: float
    continuous: float
    sampled: float
    no_lift_off: float
    noise: float | None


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
        theory: The linear predictions.
        runs: Every run, in the order made.
    """

    sensor: SensorSpec
    K_I: float
    K_I_unstable: float
    bracket: tuple[float, float]
    steps: int
    criterion: StabilityCriterion
    theory: Theory
    runs: tuple[Verdict, ...] = field(repr=False)

    @property
    def ratio_to_sampled(self) -> float:
        """The measured limit over the small-signal one, :attr:`Theory.sampled`."""
        return self.K_I / self.theory.sampled


def study_scenario(criterion: StabilityCriterion = StabilityCriterion()) -> Scenario:
    """The rail pressing from zero gap with DEFIC, its runs ``criterion.duration`` long (module docstring)."""
    return rail_scenario().replace(
        surface={"gap": 0.0},
        controller={"name": "defic"},
        simulation={"duration": criterion.duration, "max_speed": criterion.max_speed},
    )


def _experiment(K_I: float) -> Experiment:
    """The rail, pressing from zero gap, with DEFIC of gain ``K_I`` and an ideal sensor."""
    return build(rail_scenario().replace(surface={"gap": 0.0}, controller={"K_I": float(K_I)}), controller="defic")


def sensor_values(sensor: SensorSpec) -> dict[str, Any]:
    """The sensor's values that differ from the ideal sensor's, as sweep parameters ``{"sensor.KEY": value}``.

    The seed is left out: it is a sweep's own column.
    """
    ideal = SensorSpec()
    return {
        f"sensor.{f.name}": getattr(sensor, f.name)
        for f in fields(SensorSpec)
        if f.name != "seed" and getattr(sensor, f.name) != getattr(ideal, f.name)
    }


def _verdicts(pairs: list[tuple[SensorSpec, float]], criterion: StabilityCriterion, backend: Any) -> list[Verdict]:
    """One verdict for each ``(sensor, K_I)``: a sweep over them (one per noise seed), judged by ``criterion``."""
    from defic_arm.sweep import sweep, table_rows

    out: dict[tuple[str, int, float], Verdict] = {}
    wanted = [(repr(sensor_values(s)), s.seed, float(K)) for s, K in pairs]
    for seed in sorted({s.seed for s, _ in pairs}):
        points: dict[tuple[str, int, float], dict[str, Any]] = {}
        for want, (sensor, _) in zip(wanted, pairs, strict=True):
            if want[1] == seed:
                points[want] = sensor_values(sensor) | {"controller.K_I": want[2]}
        table = sweep(
            study_scenario(criterion),
            points=list(points.values()),
            seeds=[seed],
            measure=criterion.judge,
            backend=backend,
        )
        for point, row in zip(points, table_rows(table), strict=True):
            if row["outcome_class"] == "error":
                raise DeficArmError(f"the rail's run at K_I={point[2]:g} failed: {row['message']}")
            out[point] = Verdict(
                K_I=point[2], stable=row["stable"], max_error=row["max_error"], diverged_at=row["diverged_at"]
            )
    return [out[want] for want in wanted]


def run_verdict(sensor: SensorSpec, K_I: float, criterion: StabilityCriterion = StabilityCriterion()) -> Verdict:
    """Run the rail once with this sensor and gain, in this process, and judge it by ``criterion``."""
    from defic_arm.sweep.backend import SerialBackend

    return _verdicts([(sensor, float(K_I))], criterion, SerialBackend())[0]


def highest_stable_gain(
    sensor: SensorSpec,
    *,
    bracket: tuple[float, float] = (20.0, 4000.0),
    steps: int = 8,
    criterion: StabilityCriterion = StabilityCriterion(),
    workers: int | None = 0,
) -> StabilityLimit:
    """The highest ``K_I`` that meets ``criterion`` with this sensor, by geometric bisection over ``bracket``.

    ``workers``: where the runs go (:func:`defic_arm.sweep.sweep`'s; default ``0``, this process: a bisection
    runs one gain at a time).

    Raises:
        ConfigError: A bad bracket, or one whose low end is not stable or whose high end is not unstable.
    """
    return highest_stable_gains([sensor], bracket=bracket, steps=steps, criterion=criterion, workers=workers)[0]


def highest_stable_gains(
    sensors: list[SensorSpec],
    *,
    bracket: tuple[float, float] = (20.0, 4000.0),
    steps: int = 8,
    criterion: StabilityCriterion = StabilityCriterion(),
    workers: int | None = None,
    scheduler: Any = None,
    backend: Any = None,
) -> list[StabilityLimit]:
    """:func:`highest_stable_gain` for each sensor, the bisections in lockstep (module docstring).

    ``workers``, ``scheduler``, ``backend``: where the runs go, as for :func:`defic_arm.sweep.sweep` (default:
    one process a core).

    Raises:
        ConfigError: A bad bracket, or one whose low end is not stable or whose high end is not unstable for
            some sensor.
    """
    from defic_arm.sweep.backend import open_backend

    lo, hi = positive("bracket low", bracket[0]), positive("bracket high", bracket[1])
    if not lo < hi:
        raise ConfigError(f"the bracket must be (low, high) with low < high, got {bracket!r}")
    if steps < 0:
        raise ConfigError(f"steps must be >= 0, got {steps!r}")
    sensors = list(sensors)
    with open_backend(workers, scheduler, backend, runs=2 * len(sensors)) as where:
        ends = _verdicts([(s, lo) for s in sensors] + [(s, hi) for s in sensors], criterion, where)
        runs = [[ends[i], ends[len(sensors) + i]] for i in range(len(sensors))]
        for low, high in runs:
            if not low.stable:
                raise ConfigError(f"K_I={lo:g}, the bracket's low end, is already unstable ({low}): lower it")
            if high.stable:
                raise ConfigError(f"K_I={hi:g}, the bracket's high end, is still stable ({high}): raise it")
        brackets = [(lo, hi)] * len(sensors)
        for _ in range(steps):
            mids = [math.sqrt(a * b) for a, b in brackets]
            verdicts = _verdicts(list(zip(sensors, mids, strict=True)), criterion, where)
            for i, (verdict, mid) in enumerate(zip(verdicts, mids, strict=True)):
                runs[i].append(verdict)
                a, b = brackets[i]
                brackets[i] = (mid, b) if verdict.stable else (a, mid)
    return [
        StabilityLimit(
            sensor=sensor,
            K_I=a,
            K_I_unstable=b,
            bracket=(float(bracket[0]), float(bracket[1])),
            steps=steps,
            criterion=criterion,
            theory=theory(sensor, criterion),
            runs=tuple(r),
        )
        for sensor, (a, b), r in zip(sensors, brackets, runs, strict=True)
    ]


# ---------------------------------------------------------------------------------------------- linear theory
def pure_delay_limit(delay: float) -> float:
    """``pi / (2 tau_d)`` [1/s]: the gain at which ``K_I exp(-s tau_d) / s`` has phase margin zero."""
    return math.pi / (2.0 * positive("delay", delay))


def total_delay(sensor: SensorSpec, dt: float) -> float:
    """``tau_d + 1.5 dt + (N - 1) dt / 2`` [s]: the delay, the controller's sampling lag and the sensor's hold."""
    delay, hold, _ = sensor_steps(sensor, dt)
    return delay * dt + 1.5 * dt + (hold - 1) * dt / 2.0


def continuous_limit(sensor: SensorSpec, dt: float) -> float:
    """Phase margin zero of ``K_I exp(-s T) / (s (1 + s / w_c))`` [1/s] (module docstring)."""
    T = total_delay(sensor, dt)
    wc = math.inf
    if sensor.cutoff_hz is not None:
        wc = 2.0 * math.pi * sensor.cutoff_hz
        T -= dt / 2.0  # the current-sample discretisation of the filter leads the continuous one by dt / 2

    def lag(w: float) -> float:  # -arg H(jw) - pi / 2
        return w * T + (0.0 if math.isinf(wc) else math.atan(w / wc)) - math.pi / 2.0

    w = brentq(lag, 1e-9, math.pi / (2.0 * T) * (1.0 + 1e-12))
    return w * (1.0 if math.isinf(wc) else math.hypot(1.0, w / wc))


def _rail_loop() -> RailLoop:
    return rail_loop(_experiment(115.0))


def spectral_radius(K_I: float, sensor: SensorSpec, loop: RailLoop | None = None) -> float:
    """Per-tick spectral radius of the rail's sampled loop with this sensor (:mod:`~defic_arm.studies.rail_model`)."""
    return rail_model.spectral_radius(K_I, sensor, loop or _rail_loop())


def linear_step_response(K_I: float, sensor: SensorSpec, duration: float, loop: RailLoop | None = None) -> np.ndarray:
    """The linear loop's contact force from the study's start.

    See :func:`~defic_arm.studies.rail_model.linear_step_response`.
    """
    return rail_model.linear_step_response(K_I, sensor, duration, loop or _rail_loop())


def noise_force_std(K_I: float, sensor: SensorSpec, loop: RailLoop | None = None) -> float:
    """The noise-driven contact force's standard deviation [N].

    See :func:`~defic_arm.studies.rail_model.noise_force_std`.
    """
    return rail_model.noise_force_std(K_I, sensor, loop or _rail_loop())


def sampled_limit(sensor: SensorSpec, loop: RailLoop | None = None, bracket: tuple[float, float] = (1.0, 1e5)) -> float:
    """The lowest gain in ``bracket`` at which the sampled linear loop's spectral radius reaches one [1/s].

    The search walks up from the bracket's low end by 2 % until the loop is unstable, then solves: the first
    crossing, not a later one.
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


def _bisect(ok: Callable[[float], bool], lo: float, hi: float, rel: float = 1e-4) -> float:
    """The highest gain in ``[lo, hi]`` with ``ok(K)`` (``ok(lo)`` assumed true), by geometric bisection."""
    if ok(hi):
        return hi
    while hi / lo > 1.0 + rel:
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


def theory(sensor: SensorSpec, criterion: StabilityCriterion = StabilityCriterion()) -> Theory:
    """The linear predictions of the limit for this sensor on the rail (noise and bias do not move the first four)."""
    loop = _rail_loop()
    delay = round(sensor.delay / loop.dt) * loop.dt
    sampled = sampled_limit(sensor, loop)
    lo = 1.0

    def stays_pressed(K: float) -> bool:
        return bool(np.all(linear_step_response(K, sensor, criterion.duration, loop)[1:] < 0.0))

    noise = None
    if np.asarray(sensor.noise_std, dtype=float).reshape(-1)[0] > 0:
        band = criterion.band * abs(loop.f_des)
        noise = _bisect(lambda K: NOISE_SIGMAS * noise_force_std(K, sensor, loop) <= band, lo, sampled * 0.999)
    return Theory(
        pure_delay=pure_delay_limit(delay) if delay > 0 else None,
        total_delay=total_delay(sensor, loop.dt),
        continuous=continuous_limit(sensor, loop.dt),
        sampled=sampled,
        no_lift_off=_bisect(stays_pressed, lo, sampled),
        noise=noise,
    )


__all__ = [
    "NOISE_SIGMAS",
    "StabilityCriterion",
    "StabilityLimit",
    "Theory",
    "Verdict",
    "continuous_limit",
    "highest_stable_gain",
    "highest_stable_gains",
    "linear_step_response",
    "noise_force_std",
    "pure_delay_limit",
    "run_verdict",
    "sampled_limit",
    "sensor_values",
    "spectral_radius",
    "study_scenario",
    "theory",
    "total_delay",
]
