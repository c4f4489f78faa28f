"""Starting posture and push direction for an arm that comes with no scenario.

The rules, in order:

1. **Posture.** The robot's reference posture (the SRDF's, else neutral) if its tool is well clear of
   singularities: the smallest singular value of the tool's Jacobian (the whole 6-row Jacobian on an arm of 6
   joints or more, which must hold the tool's orientation too; its translational rows otherwise) is at least
   :data:`CLEAR_RATIO` of the best one found among :data:`N_CANDIDATES` seeded random postures within the
   joint limits. Otherwise the best of those candidates. Same robot, same posture: the search is seeded.
2. **Torque.** With a pressing force given, the posture must hold it: the static torque ``g(q) + J_v^T f d``
   within :data:`TORQUE_MARGIN` of every joint's effort limit (an arm whose reference posture cannot press
   that hard starts from the best-conditioned searched posture that can).
3. **Direction.** The surface lies along the given direction from the tool (default: below it, ``-z``, a
   table). If the arm cannot push that way from the posture (apparent mass along it above
   :data:`MAX_APPARENT_MASS` times the smallest one over the axis directions: a planar arm and a vertical
   push), the first axis direction of :data:`FALLBACK_DIRECTIONS` it can push along is used instead, unless
   the direction was asked for explicitly, which is then an error.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from defic_arm.errors import ConfigError
from defic_arm.robot import Robot

CLEAR_RATIO = 0.5

#: The share of each joint's effort limit that the static torque of the push may take at the start posture.
TORQUE_MARGIN = 0.5
N_CANDIDATES = 256
MAX_APPARENT_MASS = 20.0
FALLBACK_DIRECTIONS = ((0, 0, -1), (1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1))
_SEED = 20240601

#: Candidates keep this fraction of each joint's range away from its limits.
LIMIT_MARGIN = 0.15

#: Postures already chosen, by everything that determines them (:func:`_key`): a sweep builds the same robot
#: hundreds of times and the search is most of a build's cost (12 of 15 ms on the Panda). At most
#: :data:`_FOUND_MAX` are kept, the oldest dropped first.
_FOUND: dict[bytes, Posture] = {}
_FOUND_MAX = 64


@dataclass(frozen=True)
class Posture:
    """A chosen start.

    Attributes:
        q: Configuration (nq,).
        direction: Unit direction (3,) from the tool to the surface.
        source: ``"reference"`` or ``"search"``.
        sigma_min: The smallest singular value that the rule compares (module docstring).
    """

    q: np.ndarray
    direction: np.ndarray
    source: str
    sigma_min: float


def _sigma_min(robot: Robot, q: np.ndarray) -> float:
    """The smallest singular value that matters.

    Of the whole Jacobian on an arm of 6 joints or more (it must hold the tool's orientation too), else of its
    translational rows.
    """
    J = robot.frame_jacobian(q)
    if robot.nv >= 6:
        return float(np.linalg.svd(J, compute_uv=False)[5])
    return float(np.linalg.svd(J[:3], compute_uv=False)[min(3, robot.nv) - 1])


def _inverse_mass(robot: Robot, q: np.ndarray, direction: np.ndarray) -> float:
    J = robot.frame_jacobian(q)[:3]
    return float(direction @ J @ np.linalg.solve(robot.mass_matrix(q), J.T @ direction))


def _candidates(robot: Robot, n: int) -> list[np.ndarray]:
    model = robot.model
    lo = np.where(np.isfinite(model.lowerPositionLimit), model.lowerPositionLimit, -np.pi)
    hi = np.where(np.isfinite(model.upperPositionLimit), model.upperPositionLimit, np.pi)
    lo, hi = np.maximum(lo, -np.pi), np.minimum(hi, np.pi)
    rng = np.random.default_rng(_SEED)
    out = []
    for _ in range(n):
        # pin.randomConfiguration draws from Pinocchio's own generator: draw the coordinates here, seeded
        u = rng.uniform(LIMIT_MARGIN, 1.0 - LIMIT_MARGIN, size=model.nq)  # clear of the joint limits
        q = lo + u * (hi - lo)
        out.append(pin.normalize(model, q))
    return out


def _holds(robot: Robot, q: np.ndarray, direction: np.ndarray, force: float) -> bool:
    """Whether the joints hold a push of ``force`` [N] along ``direction`` at ``q``.

    The static torque ``g(q) + J_v^T (f d)`` must stay within :data:`TORQUE_MARGIN` of every effort limit.
    """
    J = robot.frame_jacobian(q)[:3]
    tau = robot.gravity(q) + force * (J.T @ direction)
    return bool(np.all(np.abs(tau) <= TORQUE_MARGIN * robot.effort_limit))


def _key(robot: Robot, direction: np.ndarray | None, q: np.ndarray | None, force: float) -> bytes:
    """A digest of what the rules depend on.

    The whole model (Pinocchio's binary archive: kinematics, inertias, limits, frames), the contact frame, the
    reference posture, the asked direction, the given ``q`` and the force.
    """
    buffer = pin.serialization.StreamBuffer()
    robot.model.saveToBinary(buffer)
    h = hashlib.blake2b(bytes(buffer.tobytes()), digest_size=32)
    h.update(np.int64(robot.frame_id).tobytes())
    h.update(np.asarray(robot.q_ref, dtype=float).tobytes())
    for part in (direction, q):
        h.update(b"none" if part is None else b"value" + np.asarray(part, dtype=float).tobytes())
    h.update(np.float64(force).tobytes())
    return h.digest()


def choose_posture(
    robot: Robot, direction: np.ndarray | None = None, q: np.ndarray | None = None, force: float = 0.0
) -> Posture:
    """Apply the module's rules; ``direction=None`` means the default (a table below) with fallbacks.

    With a pressing ``force`` [N], a searched posture must also hold it (rule 3 of the module docstring). The
    same robot, direction, ``q`` and force give the same posture, found once per process (:data:`_FOUND`).

    Raises:
        ConfigError: The given direction cannot be pushed along from any posture tried.
    """
    key = _key(robot, direction, q, force)
    found = _FOUND.get(key)
    if found is None:
        found = _choose(robot, direction, q, force)
        while len(_FOUND) >= _FOUND_MAX:
            _FOUND.pop(next(iter(_FOUND)))
        _FOUND[key] = found
    return Posture(q=found.q.copy(), direction=found.direction.copy(), source=found.source, sigma_min=found.sigma_min)


def _choose(robot: Robot, direction: np.ndarray | None, q: np.ndarray | None, force: float) -> Posture:
    """:func:`choose_posture` without the memory."""
    candidates = _candidates(robot, N_CANDIDATES)
    if q is None:
        push = np.asarray(direction if direction is not None else FALLBACK_DIRECTIONS[0], dtype=float)
        push = push / np.linalg.norm(push)
        scores = [_sigma_min(robot, c) for c in candidates]
        if force > 0.0:  # a posture from which the joints cannot hold the push is no candidate
            held = [_holds(robot, c, push, force) for c in candidates]
            if any(held):
                scores = [s if h else -1.0 for s, h in zip(scores, held, strict=True)]
        best = int(np.argmax(scores))
        ref_score = _sigma_min(robot, robot.q_ref)
        ref_holds = force <= 0.0 or _holds(robot, robot.q_ref, push, force)
        if ref_holds and ref_score >= CLEAR_RATIO * scores[best]:
            q, source, sigma = robot.q_ref.copy(), "reference", ref_score
        else:
            q, source, sigma = candidates[best], "search", scores[best]
    else:
        source, sigma = "given", _sigma_min(robot, q)
    asked = direction is not None
    tried = [np.asarray(direction, dtype=float)] if asked else [np.array(d, dtype=float) for d in FALLBACK_DIRECTIONS]
    tried = [d / np.linalg.norm(d) for d in tried]
    inv = {tuple(d): _inverse_mass(robot, q, d) for d in (np.array(a, dtype=float) for a in FALLBACK_DIRECTIONS)}
    best_inv = max(inv.values())
    for d in tried:
        if _inverse_mass(robot, q, d) * MAX_APPARENT_MASS >= best_inv and best_inv > 1e-9:
            return Posture(q=q, direction=d, source=source, sigma_min=sigma)
    inv_asked = _inverse_mass(robot, q, tried[0])
    mass = f"{1 / inv_asked:.3g} kg" if inv_asked > 1e-12 else "infinite"
    feasible = [str([int(c) for c in k]) for k, v in inv.items() if v * MAX_APPARENT_MASS >= best_inv]
    raise ConfigError(
        f"robot {robot.model.name!r} cannot push along {tried[0].round(3).tolist()} from its start posture: its tool "
        f"barely moves that way (apparent mass {mass}); directions it can push along: {', '.join(feasible) or 'none'}"
    )
