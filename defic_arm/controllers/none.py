"""The absent controller: zero joint torque, for passive tests (drop tests, energy conservation)."""

from __future__ import annotations

import numpy as np

from defic_arm.controllers.base import Controller


class NoControl(Controller):
    """Applies ``tau = 0``: no force law and no gravity compensation (``tau_ref = g_hat``)."""

    name = "none"

    def _reference(self, q: np.ndarray, v: np.ndarray, J: np.ndarray, tau_des: np.ndarray) -> np.ndarray:
        return self.robot.data.g.copy()  # computeGeneralizedGravity just filled it: tau = g - g = 0
