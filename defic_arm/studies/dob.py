"""DEFIC as a disturbance observer, (9) of the paper, measured on the rail.

Frequency response. In free motion with ``f_des = 0`` and the nominal mass right, an unmeasured force
``f_w`` on the cart makes the actuator answer ``f = -Q(s) f_w`` with ``Q(s) = K_I / (s + K_I)``: from
``m xdd = f + f_w`` and ``f = -K_I m_hat xd - K_I int(f_des - f_ext)`` with ``f_ext = f_des = 0``,
``f = -K_I/(s + K_I) f_w``. :func:`frequency_response` drives ``f_w = sin(w t)`` and fits the steady
actuator force to ``-|Q| sin(w t + arg Q)``.

Step rejection. Pressing on the wall, a step of unmeasured force is rejected with the observer's time
constant ``1 / K_I``: :func:`step_rejection` measures the recovery time of the contact force.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from defic_arm.analysis import SETTLING_BAND
from defic_arm.experiment import build
from defic_arm.paper import rail_scenario
from defic_arm.simulator import Disturbance, Simulator


@dataclass(frozen=True)
class FrequencyPoint:
    """At one angular frequency ``w`` [rad/s]: ``Q(j w)`` measured, by (9), and of the sampled loop."""

    omega: float
    measured: complex
    predicted: complex
    predicted_sampled: complex

    @property
    def magnitude_error(self) -> float:
        """``|Q_measured| / |Q_predicted| - 1``."""
        return abs(self.measured) / abs(self.predicted) - 1.0

    @property
    def phase_error_deg(self) -> float:
        """``arg Q_measured - arg Q_predicted`` [deg]."""
        return float(np.degrees(np.angle(self.measured / self.predicted)))


def q_filter(omega: np.ndarray | float, K_I: float) -> np.ndarray | complex:
    """``Q(j w) = K_I / (j w + K_I)``, (9)."""
    return K_I / (1j * np.asarray(omega) + K_I)


def q_filter_sampled(omega: np.ndarray | float, K_I: float, dt: float, substeps: int = 1) -> np.ndarray | complex:
    """``Q`` of the loop as simulated: control every ``dt``, the disturbance read at each of ``substeps`` steps.

    With ``f_des = 0`` and no contact, DEFIC's state is ``S = m_hat xd`` and the law holds ``f[k] = -K_I S[k]``
    over a period, so ``S[k+1] = (1 - K_I dt) S[k] + dt fw_bar[k]``, where ``fw_bar[k]`` is the disturbance
    averaged over the period's physics steps, ``A(w) f_w(t_k)`` with ``A = mean_s e^{j w s h}``. Hence
    ``f[k] / f_w(t_k) = -K_I dt A / (e^{j w dt} - 1 + K_I dt)``, returned referred to mid-period (times
    ``e^{-j w dt / 2}``) like the measurement of :func:`frequency_response`. It tends to (9) as ``dt -> 0``.
    """
    w = np.asarray(omega, dtype=float)
    h = dt / substeps
    average = np.mean([np.exp(1j * w * s * h) for s in range(substeps)], axis=0)
    return K_I * dt * average / (np.exp(1j * w * dt) - 1 + K_I * dt) * np.exp(-1j * w * dt / 2)


def _sine_push(omega: float) -> Callable[[float], np.ndarray]:
    """``t -> [sin(w t), 0, 0]`` [N]: a unit disturbance along the rail."""

    def push(t: float) -> np.ndarray:
        return np.array([np.sin(omega * t), 0.0, 0.0])

    return push


def frequency_response(K_I: float, omegas: list[float], periods: int = 4) -> list[FrequencyPoint]:
    """Measure ``Q(j w)`` of DEFIC on the rail at each ``w`` [rad/s] (unit disturbance, ``f_des = 0``)."""
    points = []
    for omega in omegas:
        settle = 8.0 / K_I  # transients of the observer: exp(-8)
        duration = settle + periods * 2 * np.pi / omega
        scenario = rail_scenario().replace(
            surface={"enabled": False},
            task={"f_des": (0.0, 0.0, 0.0)},
            controller={"K_I": float(K_I)},
            simulation={"physics_dt": 2e-4, "max_speed": 1e3},
        )
        ex = build(scenario, controller="defic")
        sim = Simulator(
            ex.plant,
            ex.controller,
            None,
            physics_dt=ex.simulator.physics_dt,
            disturbance=Disturbance(wrench=_sine_push(omega)),
        )
        traj = sim.run(duration)
        keep = traj.t >= settle
        basis = np.column_stack([np.sin(omega * traj.t[keep]), np.cos(omega * traj.t[keep])])
        (a, b), *_ = np.linalg.lstsq(basis, traj.tau[keep, 0], rcond=None)
        # f[k] = a sin + b cos = Im(H e^{j w t_k}), H = a + j b, against f_w(t_k) = Im(e^{j w t_k});
        # the torque of tick k is held over [t_k, t_k + dt): refer it to mid-period, then f = -Q f_w
        measured = -(a + 1j * b) * np.exp(-1j * omega * traj.dt / 2)
        points.append(
            FrequencyPoint(
                omega=float(omega),
                measured=complex(measured),
                predicted=complex(q_filter(omega, K_I)),
                predicted_sampled=complex(q_filter_sampled(omega, K_I, traj.dt, sim.substeps)),
            )
        )
    return points


@dataclass(frozen=True)
class StepRejection:
    """A step of unmeasured force while pressing on the wall.

    Attributes:
        K_I: The gain.
        step: The disturbance [N], toward the wall.
        peak_deviation: Largest ``|f_ext . n - f_des . n|`` after the step [N].
        recovery_time: Time after the step until the normal force stays within 2 % of the desired one [s].
        predicted_recovery: ``ln(step / (0.02 |f_des|)) / K_I``: the error decaying as ``exp(-K_I t)`` [s].
    """

    K_I: float
    step: float
    peak_deviation: float
    recovery_time: float
    predicted_recovery: float


def step_rejection(K_I: float, step: float = 2.0, t_step: float = 2.5, duration: float = 3.5) -> StepRejection:
    """Run DEFIC with active damping on the rail, settled on the wall, and apply ``step`` N at ``t_step`` s."""
    ex = build(rail_scenario().replace(controller={"K_I": float(K_I)}), controller="defic_ad")
    sim = Simulator(
        ex.plant,
        ex.controller,
        ex.simulator.contact,
        physics_dt=ex.simulator.physics_dt,
        disturbance=Disturbance(wrench=lambda t: np.array([step if t >= t_step else 0.0, 0.0, 0.0])),
    )
    traj = sim.run(duration)
    fn, fd = traj.f_normal, traj.f_des_normal
    after = traj.t >= t_step
    dev = np.abs(fn - fd)
    outside = np.nonzero(after & (dev > SETTLING_BAND * fd))[0]
    recovered = traj.t[outside[-1] + 1] - t_step if outside.size else 0.0
    return StepRejection(
        K_I=K_I,
        step=step,
        peak_deviation=float(dev[after].max()),
        recovery_time=float(recovered),
        predicted_recovery=float(np.log(step / (SETTLING_BAND * fd[-1])) / K_I),
    )
