"""The force/torque sensor between the contact and the controller.

The reading, once per control tick, is the wrench that the sensor feels: the contact wrench
(:mod:`defic_arm.conventions`) plus the weight of the tool mounted beyond the sensor. It passes through, in
this order: a delay of whole control periods, a sample-and-hold at the sensor rate, a bias, white Gaussian
noise (seeded: same seed, same numbers), and a first-order low-pass filter (exact discretisation,
``alpha = 1 - exp(-2 pi f_c dt)``). Last, the controller's software subtracts its estimate of the tool's
weight (:class:`SensorSpec`, ``compensate_tool``). The default sensor is ideal.

Tool gravity. The tool (mass ``m``, centre of mass ``c`` in the sensor frame) hangs on the sensor. With the
tool at rest, the force that the sensor transmits to the robot is the environment's force on the tool plus
the tool's weight ``m g`` (``g`` the gravity vector, pointing down): the weight pulls the sensor down, so a
tool in free air reads ``+m g``, e.g. ``(0, 0, -9.81 m)`` N with the default gravity. About the sensor
origin, in world-aligned axes,

.. math::  w_{tool}(R) = \\begin{bmatrix} m\\,g \\\\ (R\\,c) \\times (m\\,g) \\end{bmatrix},

with ``R`` the sensor frame's orientation (``rotation_sensor_to_world``): the force part is fixed in world
axes, the torque part turns with the sensor. The tool's inertial forces (``m a`` and the gyroscopic terms
while the arm accelerates) are neglected, as a static calibration would. The weight is a reading effect
only: the plant's dynamics are the URDF's, which is assumed to carry the tool's mass already (it is then in
the gravity ``g(q)`` that the controller compensates, and moves with the arm).

Compensation subtracts ``w_tool`` computed with the estimates ``tool_mass_estimate`` and
``tool_com_estimate`` at the current orientation, after the sensor's dynamics: a wrong mass leaves a bias
``(m - m_est) g`` on the force. The tool's weight travels through the delay and the filter with the contact
wrench while the compensation does not, so an arm that turns the tool leaves a transient residual; with the
orientation constant it cancels exactly. Before the first tick the delay line holds the tool's weight at the
first orientation and no contact wrench (the sensor read nothing but its tool before the run).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from defic_arm.errors import ConfigError
from defic_arm.validation import broadcast_vector, finite_vector, flag, integer, positive

#: Standard gravity in world axes [m/s^2], +z up.
GRAVITY = (0.0, 0.0, -9.81)

#: Longest sensor delay accepted [s]: far beyond any force sensor, short enough to hold in memory.
MAX_DELAY = 10.0


@dataclass(frozen=True)
class SensorSpec:
    """Sensor imperfections and the tool it carries; every default is ideal.

    Attributes:
        noise_std: Standard deviation of the noise, scalar or (6,) [N, N m].
        bias: Constant offset (6,) [N, N m].
        cutoff_hz: Cut-off of the first-order low-pass filter [Hz]; ``None`` for no filter.
        delay: Delay [s], rounded to whole control periods.
        rate_hz: Sample rate [Hz], at most the control rate; ``None`` for the control rate.
        seed: Seed of the noise generator.
        tool_mass: Mass [kg] of the tool beyond the sensor, whose weight loads it.
        tool_com: The tool's centre of mass (3,) [m] in the sensor frame.
        gravity: Gravity (3,) [m/s^2] in world axes.
        compensate_tool: Whether the reading has the estimated tool weight subtracted.
        tool_mass_estimate: The mass [kg] the compensation assumes; ``None``: ``tool_mass`` (a perfect estimate).
        tool_com_estimate: The centre of mass (3,) [m] it assumes; ``None``: ``tool_com``.
    """

    noise_std: float | tuple[float, ...] = 0.0
    bias: tuple[float, ...] = (0.0,) * 6
    cutoff_hz: float | None = None
    delay: float = 0.0
    rate_hz: float | None = None
    seed: int = 0
    tool_mass: float = 0.0
    tool_com: tuple[float, ...] = (0.0, 0.0, 0.0)
    gravity: tuple[float, ...] = GRAVITY
    compensate_tool: bool = True
    tool_mass_estimate: float | None = None
    tool_com_estimate: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        std = broadcast_vector("sensor.noise_std", self.noise_std, 6)
        if np.any(std < 0):
            raise ConfigError(f"sensor.noise_std must be >= 0, got {std.tolist()!r}")
        object.__setattr__(self, "noise_std", float(std[0]) if np.all(std == std[0]) else tuple(std.tolist()))
        object.__setattr__(self, "bias", tuple(broadcast_vector("sensor.bias", self.bias, 6).tolist()))
        if self.cutoff_hz is not None:
            object.__setattr__(self, "cutoff_hz", positive("sensor.cutoff_hz", self.cutoff_hz))
        delay = positive("sensor.delay", self.delay, allow_zero=True)
        if delay > MAX_DELAY:
            raise ConfigError(f"sensor.delay={delay!r} s is beyond any force sensor: it must be <= {MAX_DELAY:g} s")
        object.__setattr__(self, "delay", delay)
        if self.rate_hz is not None:
            object.__setattr__(self, "rate_hz", positive("sensor.rate_hz", self.rate_hz))
        seed = integer("sensor.seed", self.seed)
        if seed < 0:
            raise ConfigError(f"sensor.seed must be a whole number >= 0 (numpy's seeds are), got {seed!r}")
        object.__setattr__(self, "seed", seed)
        object.__setattr__(self, "tool_mass", positive("sensor.tool_mass", self.tool_mass, allow_zero=True))
        object.__setattr__(self, "tool_com", tuple(finite_vector("sensor.tool_com", self.tool_com, 3).tolist()))
        object.__setattr__(self, "gravity", tuple(finite_vector("sensor.gravity", self.gravity, 3).tolist()))
        object.__setattr__(self, "compensate_tool", flag("sensor.compensate_tool", self.compensate_tool))
        if self.tool_mass_estimate is not None:
            est = positive("sensor.tool_mass_estimate", self.tool_mass_estimate, allow_zero=True)
            object.__setattr__(self, "tool_mass_estimate", est)
        if self.tool_com_estimate is not None:
            com = finite_vector("sensor.tool_com_estimate", self.tool_com_estimate, 3)
            object.__setattr__(self, "tool_com_estimate", tuple(com.tolist()))

    @property
    def estimated_tool_mass(self) -> float:
        """The mass [kg] that the compensation subtracts: 0 without compensation."""
        if not self.compensate_tool:
            return 0.0
        return self.tool_mass if self.tool_mass_estimate is None else self.tool_mass_estimate

    @property
    def is_ideal(self) -> bool:
        """Whether the reading equals the contact wrench (no tool weight, nothing subtracted)."""
        return (
            not np.any(np.asarray(self.noise_std))
            and not np.any(np.asarray(self.bias))
            and self.cutoff_hz is None
            and self.delay == 0.0
            and self.rate_hz is None
            and self.tool_mass == 0.0
            and self.estimated_tool_mass == 0.0
        )


def tool_gravity_wrench(
    mass: float, com_sensor: np.ndarray, rotation_sensor_to_world: np.ndarray, gravity: np.ndarray
) -> np.ndarray:
    """The tool's weight as the sensor reads it (6,), world-aligned, about the sensor origin [N, N m].

    .. math::  w_{tool} = [\\,m g,\\; (R c) \\times (m g)\\,]

    ``+m g``: the weight pulls the sensor (and so the robot) down; see the module docstring.

    Args:
        mass: Tool mass [kg].
        com_sensor: Its centre of mass (3,) [m] in the sensor frame.
        rotation_sensor_to_world: The sensor frame's orientation ``R`` (3, 3).
        gravity: Gravity (3,) [m/s^2] in world axes.
    """
    force = mass * np.asarray(gravity, dtype=float)
    return np.concatenate((force, np.cross(np.asarray(rotation_sensor_to_world) @ com_sensor, force)))


class ForceSensor:
    """A sensor model run at the control period ``dt``: :meth:`measure` once per control tick."""

    def __init__(self, spec: SensorSpec, dt: float) -> None:
        if not isinstance(spec, SensorSpec):
            raise ConfigError(f"a sensor is described by a SensorSpec, got {spec!r}")
        self.spec = spec
        self.dt = positive("control dt", dt)
        self._std = broadcast_vector("sensor.noise_std", spec.noise_std, 6)
        self._bias = np.array(spec.bias)
        self._alpha = 1.0
        if spec.cutoff_hz is not None:
            self._alpha = 1.0 - math.exp(-2.0 * math.pi * spec.cutoff_hz * dt)
        self._delay_steps = round(spec.delay / dt)
        self._hold_steps = 1
        if spec.rate_hz is not None:
            if spec.rate_hz * dt > 1.0 + 1e-9:
                raise ConfigError(f"sensor.rate_hz={spec.rate_hz} exceeds the control rate {1.0 / dt:g} Hz")
            self._hold_steps = max(1, round(1.0 / (spec.rate_hz * dt)))
        self._tool_mass = spec.tool_mass
        self._tool_com = np.array(spec.tool_com)
        self._gravity = np.array(spec.gravity)
        self._est_mass = spec.estimated_tool_mass
        est_com = spec.tool_com if spec.tool_com_estimate is None else spec.tool_com_estimate
        self._est_com = np.array(est_com)
        self._tool = self._tool_mass > 0.0
        self._compensate = self._est_mass > 0.0
        self.ideal = spec.is_ideal
        self.reset()

    def reset(self) -> None:
        """Forget the past: delay line refilled at the next tick, hold at zero, noise re-seeded.

        The filter restarts from the first reading.
        """
        self._rng = np.random.default_rng(self.spec.seed)
        self._line: deque[np.ndarray] | None = None  # filled at the first tick, with the tool's weight then
        self._held = np.zeros(6)
        self._filtered: np.ndarray | None = None
        self._tick = 0

    def tool_wrench(self, rotation_sensor_to_world: np.ndarray | None = None) -> np.ndarray:
        """The true tool weight (6,) that the sensor feels at this orientation (``None``: world-aligned)."""
        R = np.eye(3) if rotation_sensor_to_world is None else rotation_sensor_to_world
        return tool_gravity_wrench(self._tool_mass, self._tool_com, R, self._gravity)

    def compensation(self, rotation_sensor_to_world: np.ndarray | None = None) -> np.ndarray:
        """The estimated tool weight (6,) that the reading has subtracted (zeros without compensation)."""
        R = np.eye(3) if rotation_sensor_to_world is None else rotation_sensor_to_world
        return tool_gravity_wrench(self._est_mass, self._est_com, R, self._gravity)

    def measure(
        self, wrench_contact_world: np.ndarray, rotation_sensor_to_world: np.ndarray | None = None
    ) -> np.ndarray:
        """The reading (6,) for this control tick, from the true contact wrench (6,).

        Args:
            wrench_contact_world: The contact wrench (6,), world-aligned, about the sensor.
            rotation_sensor_to_world: The sensor frame's orientation (3, 3), which turns the tool's weight
                torque; ``None`` means world-aligned (the identity).
        """
        if self.ideal:
            return wrench_contact_world
        felt = np.array(wrench_contact_world, dtype=float)
        tool = self.tool_wrench(rotation_sensor_to_world) if self._tool else np.zeros(6)
        felt += tool
        if self._line is None:
            self._line = deque([tool] * self._delay_steps)
        self._line.append(felt)
        delayed = self._line.popleft()
        if self._tick % self._hold_steps == 0:
            self._held = delayed + self._bias + self._std * self._rng.standard_normal(6)
        self._tick += 1
        if self._filtered is None:
            self._filtered = self._held.copy()
        else:
            self._filtered += self._alpha * (self._held - self._filtered)
        if self._compensate:
            return self._filtered - self.compensation(rotation_sensor_to_world)
        return self._filtered.copy()
