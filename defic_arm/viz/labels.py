"""How the viewers name a run's law: the registry name with the paper's equation numbers."""

from __future__ import annotations

from defic_arm.trajectory import Trajectory

#: The laws' names in figures and pages, with their equations in the paper.
LAW_LABELS = {
    "fic": "FIC (2)",
    "fic_ad": "FIC + active damping (11)",
    "defic": "DEFIC (4)/(16)",
    "defic_aux": "DEFIC + auxiliary input (7)",
    "defic_ad": "DEFIC + active damping (12)",
    "none": "no control",
}


def label(traj: Trajectory) -> str:
    """A legend label for a run: the law and, for DEFIC, the momentum form."""
    name = str(traj.meta.get("controller", "?"))
    text = LAW_LABELS.get(name, name)
    if traj.meta.get("gains", {}).get("momentum") == "exact":
        text += ", exact momentum"
    return text
