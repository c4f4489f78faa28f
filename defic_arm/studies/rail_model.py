"""The paper's rail in contact as the simulator steps it: an exact sampled linear model of DEFIC's loop.

While the cart presses on the wall, the loop of cart, compliant wall, force sensor and DEFIC (4) is linear,
and the simulator steps it in a fixed way: each control tick reads the sensor, computes the law's output and
holds it over ``N`` semi-implicit Euler substeps of the plant. This module writes that tick as a linear map
of the loop's state, exactly, so that what the simulator does can be predicted to rounding:

.. math::  X_{k+1} = A X_k + b\\,w_k + g\\,r_k, \\qquad F_k = c^T X_k,

with ``w`` the sensor's noise sample, ``r`` the desired normal force's deviation from its mean (a force
profile), and ``F`` the contact force's deviation, all in deviations from the pressed equilibrium. The
state is ``[x, v, z, line_1..line_d, held, y]``: the cart's penetration into the wall [m] and its velocity
[m/s], the force integral ``z`` [N s], the sensor's delay line (oldest first), its sample-and-hold and its
filter's output [N] (:mod:`defic_arm.sensor`). Signs: the wall is at +x, its outward normal is -x, so the
contact force on the cart is ``f_ext = -(k x + c v)`` and the desired one ``f_des = -(F_0 + r)``.

One tick, as :class:`~defic_arm.simulator.Simulator` and :class:`~defic_arm.controllers.defic.DEFIC` do it:
the sensor shifts its line, samples and filters the force ``-k x - c v``; the law outputs
``f = F_0 + r - K (m_hat v + z)`` with ``z`` before this tick's update ``z += dt (f_des - y)``; then the
substeps run under that held force.

Users: :mod:`~defic_arm.studies.sensor_stability` (the highest stable gain with a real sensor) and
:mod:`~defic_arm.studies.tracking` (DEFIC's force-tracking transfer function).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from defic_arm.experiment import Experiment
from defic_arm.sensor import SensorSpec


@dataclass(frozen=True)
class RailLoop:
    """The rail's linear data.

    Attributes:
        mass: The cart's true mass ``m`` [kg].
        mass_hat: The law's nominal mass ``m_hat`` [kg].
        stiffness: The wall's stiffness ``k`` [N/m].
        damping: The wall's damping ``c`` [N s/m].
        physics_dt: The plant's step ``h`` [s].
        substeps: Plant steps per control period ``N``.
        dt: The control period [s].
        f_des: The desired contact force along +x [N] (negative: pressing on the wall at +x).
    """

    mass: float
    mass_hat: float
    stiffness: float
    damping: float
    physics_dt: float
    substeps: int
    dt: float
    f_des: float


def rail_loop(experiment: Experiment) -> RailLoop:
    """The linear data of a rail experiment (the shipped ``rail_1dof`` or ``rail_tracking``, or a variant)."""
    sim, q0 = experiment.simulator, experiment.q0
    assert sim.contact is not None, "the rail's loop is its contact with the wall"
    n = sim.contact.surface.normal_at(experiment.plant.frame_position(q0))
    return RailLoop(
        mass=float(experiment.plant.apparent_mass(q0, n)),
        mass_hat=float(experiment.controller.robot.apparent_mass(q0, n)),
        stiffness=float(sim.contact.stiffness),
        damping=float(sim.contact_damping),
        physics_dt=sim.physics_dt,
        substeps=sim.substeps,
        dt=sim.control_dt,
        f_des=float(experiment.controller.task.nominal_force() * n[0]),
    )


def sensor_steps(sensor: SensorSpec, dt: float) -> tuple[int, int, float]:
    """Delay in ticks, hold in ticks and filter coefficient, as :class:`~defic_arm.sensor.ForceSensor` has them."""
    delay = round(sensor.delay / dt)
    hold = 1 if sensor.rate_hz is None else max(1, round(1.0 / (sensor.rate_hz * dt)))
    alpha = 1.0 if sensor.cutoff_hz is None else 1.0 - math.exp(-2.0 * math.pi * sensor.cutoff_hz * dt)
    return delay, hold, alpha


def substep_map(loop: RailLoop) -> tuple[np.ndarray, np.ndarray]:
    """``(P, B)``: ``(x, v)`` after the substeps of one control period under a held force ``u``, ``P (x, v) + B u``.

    One semi-implicit Euler substep in contact: ``v' = v + h (u - k x - c v) / m``, ``x' = x + h v'``.
    """
    m, k, c, h = loop.mass, loop.stiffness, loop.damping, loop.physics_dt
    a = np.array([[1.0 - h * h * k / m, h * (1.0 - h * c / m)], [-h * k / m, 1.0 - h * c / m]])
    b = np.array([h * h / m, h / m])
    P, B = np.eye(2), np.zeros(2)
    for _ in range(loop.substeps):
        P, B = a @ P, a @ B + b
    return P, B


def tick_map(
    K_I: float, loop: RailLoop, delay: int, alpha: float, sample: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(A, b, g)``: the loop's state over one control tick, ``A X + b w + g r`` (module docstring).

    ``sample``: whether the sensor takes a new sample this tick (else it holds the last one).
    """
    P, B = substep_map(loop)
    n = 3 + delay + 2
    ix, iv, iz, iheld, iy = 0, 1, 2, 3 + delay, 4 + delay
    e = np.eye(n)
    force = -loop.stiffness * e[ix] - loop.damping * e[iv]
    A, b, g = np.zeros((n, n)), np.zeros(n), np.zeros(n)
    if delay:
        delayed = e[3]  # the oldest entry
        A[3 : 3 + delay - 1, 4 : 4 + delay - 1] = np.eye(delay - 1)
        A[3 + delay - 1] = force
    else:
        delayed = force
    A[iheld] = delayed if sample else e[iheld]
    b[iheld] = 1.0 if sample else 0.0
    A[iy], b[iy] = (1.0 - alpha) * e[iy] + alpha * A[iheld], alpha * b[iheld]
    # z += dt (f_des - y), f_des's deviation being -r
    A[iz], b[iz], g[iz] = e[iz] - loop.dt * A[iy], -loop.dt * b[iy], -loop.dt
    u = -K_I * (loop.mass_hat * e[iv] + e[iz])  # the law's output, less its feedforward +r
    A[[ix, iv]] = P @ e[[ix, iv]] + np.outer(B, u)
    g[[ix, iv]] = B  # the feedforward -f_des = F_0 + r, held over the substeps
    return A, b, g


def period_map(K_I: float, loop: RailLoop, delay: int, hold: int, alpha: float) -> tuple[np.ndarray, np.ndarray]:
    """The loop's map over one hold period (a sampling tick, then ``hold - 1`` that keep the sample), ``(A, b)``."""
    A, b, _ = tick_map(K_I, loop, delay, alpha, sample=True)
    if hold > 1:
        keep = np.linalg.matrix_power(tick_map(K_I, loop, delay, alpha, sample=False)[0], hold - 1)
        A, b = keep @ A, keep @ b
    return A, b


def force_row(loop: RailLoop, size: int) -> np.ndarray:
    """``c`` (size,): the contact force's deviation along the normal, ``k x + c v``, as a row on the state."""
    c = np.zeros(size)
    c[:2] = (loop.stiffness, loop.damping)
    return c


def spectral_radius(K_I: float, sensor: SensorSpec, loop: RailLoop) -> float:
    """Per-tick spectral radius of the sampled linear loop: below 1 exactly when it is stable."""
    delay, hold, alpha = sensor_steps(sensor, loop.dt)
    A, _ = period_map(K_I, loop, delay, hold, alpha)
    return float(np.abs(np.linalg.eigvals(A)).max()) ** (1.0 / hold)


def linear_step_response(K_I: float, sensor: SensorSpec, duration: float, loop: RailLoop) -> np.ndarray:
    """The contact force [N] at each control tick of the linear loop, from the simulator's start (no noise).

    The start: touching the wall with no force, every reading zero, ``z = 0``. The linear model lets the wall
    pull (a positive force), which the real contact cannot: where this is positive the cart has lifted off.
    """
    delay, hold, alpha = sensor_steps(sensor, loop.dt)
    sample, _, _ = tick_map(K_I, loop, delay, alpha, sample=True)
    keep, _, _ = tick_map(K_I, loop, delay, alpha, sample=False)
    X = np.full(3 + delay + 2, -loop.f_des)  # readings of zero are -f_des off the equilibrium's
    X[:3] = (loop.f_des / loop.stiffness, 0.0, 0.0)  # penetration 0 is f_des / k off the equilibrium's
    n = round(duration / loop.dt) + 1
    out = np.empty(n)
    for k in range(n):
        out[k] = loop.f_des - loop.stiffness * X[0] - loop.damping * X[1]
        X = (sample if k % hold == 0 else keep) @ X
    return out


def noise_force_std(K_I: float, sensor: SensorSpec, loop: RailLoop) -> float:
    """Stationary standard deviation [N] of the contact force driven by the sensor's noise (its x component).

    The discrete Lyapunov sum ``S = sum_j A^j Q (A^j)^T`` over hold periods (sampling instants), by doubling.
    """
    delay, hold, alpha = sensor_steps(sensor, loop.dt)
    A, b = period_map(K_I, loop, delay, hold, alpha)
    std = float(np.broadcast_to(np.asarray(sensor.noise_std, dtype=float), (6,))[0])
    S = std**2 * np.outer(b, b)
    for _ in range(60):  # after j doublings S sums 2**j periods
        S = S + A @ S @ A.T
        A = A @ A
    c = force_row(loop, len(b))
    return math.sqrt(max(float(c @ S @ c), 0.0))


def tracking_response(
    K_I: float, loop: RailLoop, omega: np.ndarray | float, sensor: SensorSpec | None = None
) -> np.ndarray:
    """``H(e^{j w dt})``: the contact force's answer to a desired normal force ``r_k = e^{j w t_k}`` at the ticks.

    ``H = c^T (z I - A)^{-1} g`` with ``z = e^{j w dt}`` (every tick samples: a sensor at the control rate).
    The contact force of tick ``k`` is the one read at its start, as a trajectory logs it.
    """
    sensor = sensor or SensorSpec()
    delay, hold, alpha = sensor_steps(sensor, loop.dt)
    if hold != 1:
        raise ValueError("the tracking response is defined here for a sensor sampling at the control rate")
    A, _, g = tick_map(K_I, loop, delay, alpha, sample=True)
    c = force_row(loop, len(g))
    w = np.atleast_1d(np.asarray(omega, dtype=float))
    z = np.exp(1j * w * loop.dt)
    eye = np.eye(len(g))
    out = np.array([c @ np.linalg.solve(zi * eye - A, g) for zi in z])
    return out if np.ndim(omega) else out[0]


__all__ = [
    "RailLoop",
    "force_row",
    "linear_step_response",
    "noise_force_std",
    "period_map",
    "rail_loop",
    "sensor_steps",
    "spectral_radius",
    "substep_map",
    "tick_map",
    "tracking_response",
]
