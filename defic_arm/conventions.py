"""The sign conventions, written once. Every other docstring points here.

Contact wrench
    ``f_ext`` (the array ``wrench_contact_world`` in code, ``f_ext`` in a :class:`~defic_arm.trajectory.Trajectory`)
    is the wrench that the **environment exerts on the robot**, ``[force (N), torque (N m)]``, expressed in
    world-aligned axes and taken about the contact frame's origin (the force/torque sensor).

Desired force
    ``f_des`` is the value that ``f_ext`` should reach. Pressing with 5 N on a surface whose outward normal is
    ``n`` (the unit normal that points from the surface toward the robot) means ``f_des = 5 N * n``: the
    surface pushes back on the robot along ``+n``. On the paper's rail, +x points toward the wall, so
    ``n = -x`` and ``f_des = -5 N`` (Table I). The normal force ``f_ext . n`` of a contact is never negative.

Control output
    Every law computes a reference ``tau_ref`` and applies ``tau = -tau_ref + g_hat(q)``: the paper's
    ``f = -f_ref``, plus compensation of gravity with the nominal model's ``g_hat(q)``.

Plant
    ``tau + J(q)^T f_ext = M(q) qdd + C(q, qd) qd + g(q)``, (13) of the paper; for one DOF ``f + f_ext = m xdd``,
    (1). ``J`` is the contact frame's Jacobian in world-aligned axes (6, nv), linear rows first.
"""

from __future__ import annotations

import numpy as np

from defic_arm.validation import positive, unit_vector


def push_force(normal: np.ndarray, magnitude: float) -> np.ndarray:
    """Desired contact force (3,) [N] for pressing with ``magnitude`` on a surface of outward ``normal``.

    Returns ``magnitude * n`` with ``n`` normalised: the force the surface should exert on the robot.
    """
    return positive("push_force magnitude", magnitude) * unit_vector("push_force normal", normal)


def normal_force(wrench_contact_world: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Normal component ``f_ext . n`` [N] of one wrench (6,) or of a log (N, 6): positive while pressing."""
    return np.asarray(wrench_contact_world)[..., :3] @ np.asarray(normal, dtype=float)
