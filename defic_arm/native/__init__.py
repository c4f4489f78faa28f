"""The compiled closed loop: the plant and every shipped law in C++ (Pinocchio's), equal to the Python reference.

The Python modules of the package are the reference a researcher reads and edits; this subpackage runs the
same loop in compiled code, a whole run per call, to 1e-9 of the Python trajectory (``tests/test_native.py``):

- :mod:`~defic_arm.native.engine`: the compiled run behind :class:`~defic_arm.simulator.Simulator`
  (``simulation.engine = "auto" | "python" | "compiled"``) and :func:`status`, which says which path is in use;
- :mod:`~defic_arm.native.handover`: the model handed over as Pinocchio's binary archive, everything else as
  plain numbers and arrays;
- :mod:`~defic_arm.native.realtime`: the compiled law alone, as a robot's 1 kHz loop calls it
  (:class:`~defic_arm.native.realtime.CompiledLaw`), and the compiled plant stepped by an outside torque;
- :mod:`~defic_arm.native.batch`: many independent runs of one experiment over threads (sweeps).

The C++ is in ``cpp/`` (``CMakeLists.txt``), built by scikit-build-core when the package is installed with a
C++ compiler; without one the package installs and runs on its Python path, and :func:`status` says why.
"""

from __future__ import annotations

from typing import Any

from defic_arm.native.engine import ENGINES, available, status

_LATER = {
    "CompiledLaw": "defic_arm.native.realtime",
    "CompiledPlant": "defic_arm.native.realtime",
    "BatchResult": "defic_arm.native.batch",
    "run_batch": "defic_arm.native.batch",
}


def __getattr__(name: str) -> Any:
    """The modules above the simulator (they build experiments) are imported on first use, not with this one."""
    if name in _LATER:
        import importlib

        return getattr(importlib.import_module(_LATER[name]), name)
    raise AttributeError(f"module 'defic_arm.native' has no attribute {name!r}")


__all__ = ["ENGINES", "BatchResult", "CompiledLaw", "CompiledPlant", "available", "run_batch", "status"]
