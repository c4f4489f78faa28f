"""The force/torque sensor between the contact and the controller.

The reading, once per control tick, is the contact wrench (:mod:`defic_arm.conventions`) passed through, in
this order: a delay of whole control periods, a sample-and-hold at the sensor rate, a bias, white Gaussian
noise (seeded: same seed, same numbers), and a first-order low-pass filter (exact discretisation,
``alpha = 1 - exp(-2 pi f_c dt)``). The default sensor is ideal.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from defic_arm.errors import ConfigError
from defic_arm.validation import finite_vector, positive


@dataclass(frozen=True)
class SensorSpec:
    """Sensor imperfections; every default is ideal.

    Attributes:
        noise_std: Standard deviation of the noise, scalar or (6,) [N, N m].
        bias: Constant offset (6,) [N, N m].
        cutoff_hz: Cut-off of the first-order low-pass filter [Hz]; ``None`` for no filter.
        delay: Delay [s], rounded to whole control periods.
        rate_hz: Sample rate [Hz], at most the control rate; ``None`` for the control rate.
        seed: Seed of the noise generator.
    """

    noise_std: float | tuple[float, ...] = 0.0
    bias: tuple[float, ...] = (0.0,) * 6
    cutoff_hz: float | None = None
    delay: float = 0.0
    rate_hz: float | None = None
    seed: int = 0

    @property
    def is_ideal(self) -> bool:
        """Whether the reading equals the contact wrench."""
        return (
            not np.any(np.asarray(self.noise_std))
            and not np.any(np.asarray(self.bias))
            and self.cutoff_hz is None
            and self.delay == 0.0
            and self.rate_hz is None
        )


class ForceSensor:
    """A sensor model run at the control period ``dt``: :meth:`measure` once per control tick."""

    def __init__(self, spec: SensorSpec, dt: float) -> None:
        self.spec = spec
        self.dt = positive("control dt", dt)
        std = np.broadcast_to(np.asarray(spec.noise_std, dtype=float), (6,))
        self._std = finite_vector("sensor noise_std", std, 6)
        if np.any(self._std < 0):
            raise ConfigError(f"sensor noise_std must be >= 0, got {self._std.tolist()!r}")
        self._bias = finite_vector("sensor bias", spec.bias, 6)
        self._alpha = 1.0
        if spec.cutoff_hz is not None:
            self._alpha = 1.0 - math.exp(-2.0 * math.pi * positive("sensor cutoff_hz", spec.cutoff_hz) * dt)
        self._delay_steps = round(positive("sensor delay", spec.delay, allow_zero=True) / dt)
        self._hold_steps = 1
        if spec.rate_hz is not None:
            rate = positive("sensor rate_hz", spec.rate_hz)
            if rate * dt > 1.0 + 1e-9:
                raise ConfigError(f"sensor rate_hz={rate} exceeds the control rate {1.0 / dt:g} Hz")
            self._hold_steps = max(1, round(1.0 / (rate * dt)))
        self.ideal = spec.is_ideal
        self.reset()

    def reset(self) -> None:
        """Forget the past: empty delay line, filter and hold at zero, noise generator re-seeded."""
        self._rng = np.random.default_rng(self.spec.seed)
        self._line: deque[np.ndarray] = deque([np.zeros(6)] * self._delay_steps)
        self._held = np.zeros(6)
        self._filtered: np.ndarray | None = None
        self._tick = 0

    def measure(self, wrench_contact_world: np.ndarray, rotation_sensor_to_world: np.ndarray | None = None) -> np.ndarray:
        """The reading (6,) for this control tick, from the true contact wrench (6,).

        Args:
            wrench_contact_world: The contact wrench (6,), world-aligned, about the sensor.
            rotation_sensor_to_world: The sensor frame's orientation (3, 3), for effects fixed to the sensor.
        """
        if self.ideal:
            return wrench_contact_world
        self._line.append(np.array(wrench_contact_world, dtype=float))
        delayed = self._line.popleft()
        if self._tick % self._hold_steps == 0:
            self._held = delayed + self._bias + self._std * self._rng.standard_normal(6)
        self._tick += 1
        if self._filtered is None:
            self._filtered = self._held.copy()
        else:
            self._filtered += self._alpha * (self._held - self._filtered)
        return self._filtered.copy()
