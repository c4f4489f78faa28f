"""Force tracking: DEFIC's transfer function from the desired to the contact force, derived and measured.

The derivation. Along the normal, with the nominal model right (``m_hat = m``), DEFIC's observer state
``S = int(f_des - f_ext) + m_hat xd`` obeys ``S' + K_I S = 0`` (5) from ``S(0) = 0``, so the closed loop is
exactly its target ``m_hat xdd = f_ext - f_des - b_n xd`` whatever ``f_des(t)`` does (``b_n``: the approach
damping, :mod:`defic_arm.controllers.motion`; 0 on the paper's rail). Pressing on a surface of stiffness ``k``
and damping ``c`` (the contact's, :mod:`defic_arm.contact`), with ``delta`` the penetration and
``F = k delta + c delta'`` the normal contact force, ``m_hat delta'' + (b_n + c) delta' + k delta = f``, so

.. math::  G(s) = \\frac{F}{f} = \\frac{c s + k}{\\hat m s^2 + (b_n + c) s + k},

a second-order low-pass through the contact's own resonance ``sqrt(k / m_hat)``: in continuous time ``K_I``
does not appear (it sets how fast a model error is made up for, not how the force is tracked). The sampled
law is not continuous: the 1 ms control with its zero-order hold, the left-rectangle integral and the
semi-implicit plant steps make the exact answer the sampled loop's ``H(e^{j w dt})``
(:func:`defic_arm.studies.rail_model.tracking_response`), which depends on ``K_I`` through the sampling and
tends to ``G`` as ``dt -> 0``.

The measurement (:func:`measure`). The desired force is a sine, ``F_0 + A sin(2 pi f t)``, faded in after the
start has settled; the contact force and the desired one are each fitted, over whole periods at the end of
the run (at least ``periods`` of them and 0.5 s, once :data:`TRANSIENT` has passed after the fade-in), to
``a sin + b cos + d`` by least squares, and the response is the ratio of their complex amplitudes
at the control instants (the force of tick ``k`` as read at its start, as the trajectory logs it). The
amplitude stays small enough (``A |G| < F_0``) for the contact never to open: the loop stays linear.

On the rail (``robots/rail_tracking.toml``: Table I on a 1e5 N/m wall) the measured response matches the
sampled loop's to rounding and the continuous ``G`` within a few per cent below the cut-off. On an arm
(:func:`arm_prediction`), the normal sees the apparent mass ``m_n = 1 / (n^T J M^-1 J^T n)`` (the motion task's
forces are decoupled from it), and ``G`` with that mass predicts the response below the contact's resonance;
above it the tangent and rotational coupling of a real arm's inertia shows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from defic_arm.experiment import Experiment, build
from defic_arm.scenario import Scenario, load_scenario
from defic_arm.studies.rail_model import rail_loop, tracking_response

#: The frequencies [Hz] of :func:`measure` by default: from 0.5 Hz to past the rail's cut-off ``K_I / 2 pi``.
FREQUENCIES = (0.5, 1.0, 2.0, 5.0, 10.0, 15.0, 18.3, 25.0, 35.0, 50.0)


@dataclass(frozen=True)
class TrackingPoint:
    """The response at one frequency ``f`` [Hz]: measured, sampled model (rail only), continuous ``G``."""

    frequency: float
    measured: complex
    sampled: complex | None
    continuous: complex

    @property
    def magnitude_error(self) -> float:
        """``|measured| / |G| - 1`` against the continuous transfer function."""
        return abs(self.measured) / abs(self.continuous) - 1.0

    @property
    def magnitude_error_sampled(self) -> float | None:
        """``|measured| / |H| - 1`` against the sampled loop's response (``None`` off the rail)."""
        return None if self.sampled is None else abs(self.measured) / abs(self.sampled) - 1.0

    @property
    def phase_deg(self) -> float:
        """``arg(measured)`` [deg]."""
        return float(np.degrees(np.angle(self.measured)))


def continuous(frequency: np.ndarray | float, mass: float, stiffness: float, damping: float, b_n: float = 0.0):
    """``G(j w) = (c j w + k) / (m (j w)^2 + (b_n + c) j w + k)`` at ``w = 2 pi f`` (module docstring)."""
    s = 2j * np.pi * np.asarray(frequency, dtype=float)
    return (damping * s + stiffness) / (mass * s * s + (b_n + damping) * s + stiffness)


#: Time [s] left after the fade-in for the transient to die out before the fit (the rail's contact resonance
#: decays at ``zeta w`` of about 22 1/s: 0.4 s leaves ``1e-4`` of it).
TRANSIENT = 0.4


def _sine_experiment(
    scenario: Scenario, frequency: float, offset: float, amplitude: float, settle: float, periods: int
):
    period = 1.0 / frequency
    fit = max(periods * period, 0.5)
    duration = settle + 2 * period + TRANSIENT + fit  # two periods of fade-in
    profile = {
        "kind": "sine",
        "offset": offset,
        "amplitude": amplitude,
        "frequency": frequency,
        "start": settle,
        "fade": 2 * period,
    }
    return build(
        scenario.replace(task={"force": None, "profile": profile}, simulation={"duration": round(duration, 6)})
    ), settle + 2 * period + TRANSIENT


def _amplitude(t: np.ndarray, y: np.ndarray, frequency: float) -> complex:
    """``a + j b`` of the least-squares fit ``y = a sin(w t) + b cos(w t) + d``: ``y = Im((a + j b) e^{j w t}) + d``."""
    w = 2 * np.pi * frequency
    basis = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    (a, b, _), *_ = np.linalg.lstsq(basis, y, rcond=None)
    return complex(a, b)


def measure_experiment(experiment: Experiment, frequency: float, fit_from: float) -> complex:
    """Run a sine-tracking experiment and return the measured response at ``frequency`` [Hz]."""
    traj = experiment.run()
    period = 1.0 / frequency
    cycles = math.floor((traj.t[-1] - fit_from) / period)
    keep = (traj.t >= traj.t[-1] - cycles * period + 1e-9) & (traj.t <= traj.t[-1])
    desired = _amplitude(traj.t[keep], traj.f_des_normal[keep], frequency)
    contact = _amplitude(traj.t[keep], traj.f_normal[keep], frequency)
    if not np.all(traj.f_normal[traj.t >= fit_from] > 0):
        raise RuntimeError(f"contact opened at {frequency} Hz: lower the amplitude")  # pragma: no cover
    return contact / desired


def measure(
    scenario: Scenario | None = None,
    frequencies: tuple[float, ...] = FREQUENCIES,
    *,
    offset: float = 5.0,
    amplitude: float = 0.5,
    settle: float = 0.6,
    periods: int = 10,
) -> list[TrackingPoint]:
    """Measure the tracking response at each frequency [Hz] (module docstring).

    ``scenario`` defaults to ``rail_tracking``; on the rail each point carries the sampled loop's prediction
    too. Elsewhere the continuous ``G`` uses the arm's normal apparent mass (:func:`arm_prediction`).
    """
    scenario = scenario or load_scenario("rail_tracking")
    points = []
    for f in frequencies:
        ex, fit_from = _sine_experiment(scenario, f, offset, amplitude, settle, periods)
        measured = measure_experiment(ex, f, fit_from)
        mass, k, c, b_n = arm_prediction(ex)
        sampled = None
        if ex.plant.nv == 1:
            sampled = complex(tracking_response(ex.controller.K_I, rail_loop(ex), 2 * np.pi * f))
        points.append(TrackingPoint(f, complex(measured), sampled, complex(continuous(f, mass, k, c, b_n))))
    return points


def arm_prediction(experiment: Experiment) -> tuple[float, float, float, float]:
    """``(m_n, k, c, b_n)`` of :func:`continuous` for an experiment.

    The nominal normal apparent mass at the start [kg], the contact's stiffness [N/m] and damping [N s/m], and
    the law's approach damping [N s/m].
    """
    sim, q0 = experiment.simulator, experiment.q0
    assert sim.contact is not None
    n = sim.contact.surface.normal_at(experiment.plant.frame_position(q0))
    mass = float(experiment.controller.robot.apparent_mass(q0, n))
    motion = getattr(experiment.controller, "motion", None)
    b_n = float(motion.b_n) if motion is not None else 0.0
    return mass, float(sim.contact.stiffness), float(sim.contact_damping), b_n


__all__ = ["FREQUENCIES", "TrackingPoint", "arm_prediction", "continuous", "measure", "measure_experiment"]
