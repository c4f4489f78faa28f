"""The absent controller: zero joint torque, for passive tests (drop tests, energy conservation)."""

from __future__ import annotations

import numpy as np

from defic_arm.controllers.base import Controller


class NoControl(Controller):
    """Applies ``tau = 0``: no force law and no gravity compensation."""

    name = "none"

    def torque(self, q: np.ndarray, v: np.ndarray, wrench_contact_world: np.ndarray) -> np.ndarray:
        """Zero torque (nv,)."""
        return np.zeros(self.robot.nv)

    def _reference(self, q: np.ndarray, v: np.ndarray, J: np.ndarray, tau_des: np.ndarray) -> np.ndarray:
        return np.zeros(self.robot.nv)  # pragma: no cover - torque() is overridden
