"""Loading the compiled module ``defic_arm.native._core``, once, and saying why when it cannot be used.

The module is built by scikit-build-core when the package is installed with a C++ compiler at hand
(``CMakeLists.txt``). It links ``libpinocchio_default.so`` of the ``libpinocchio`` wheel that ``pin`` depends
on; its run path finds the library in ``site-packages/cmeel.prefix/lib``. Where that path does not hold (the
module in a build folder), the library is loaded from that prefix first. A module built against another
``libpinocchio`` than the one installed is not used (its binary layout of ``Model`` may differ).

``DEFIC_ARM_NATIVE=0`` in the environment turns the compiled path off. ``DEFIC_ARM_NATIVE_DIR`` names a folder
that holds a built module (a CMake build folder: ``cmake -S . -B build && cmake --build build``), for a
developer who rebuilds the C++ without reinstalling the package.
"""

from __future__ import annotations

import ctypes
import importlib
import importlib.metadata
import os
import sys
from pathlib import Path
from types import ModuleType

_CORE: ModuleType | None = None
_REASON: str | None = None
_LOADED = False


def _preload_cmeel_libraries() -> None:
    """Load ``libpinocchio_default.so`` from a ``cmeel.prefix`` on ``sys.path`` (its symbols global)."""
    for folder in sys.path:
        lib = Path(folder) / "cmeel.prefix" / "lib" / "libpinocchio_default.so"
        if lib.is_file():
            ctypes.CDLL(str(lib), mode=ctypes.RTLD_GLOBAL)
            return


def _load() -> tuple[ModuleType | None, str | None]:
    if os.environ.get("DEFIC_ARM_NATIVE", "").strip().lower() in ("0", "off", "false", "no"):
        return None, "turned off by DEFIC_ARM_NATIVE=0"
    extra = os.environ.get("DEFIC_ARM_NATIVE_DIR", "")
    if extra:
        return _load_from(Path(extra))
    try:
        info = importlib.import_module("defic_arm.native._build_info")
    except ImportError:
        return None, (
            "the compiled module was not built (installed without a C++ compiler, with DEFIC_ARM_PURE_PYTHON=1, "
            "or after a failed build: reinstall with DEFIC_ARM_REQUIRE_NATIVE=1 to see why)"
        )
    for wheel, built in (("libpinocchio", info.PINOCCHIO_VERSION), ("libcoal", getattr(info, "COAL_VERSION", ""))):
        try:
            have = importlib.metadata.version(wheel)
        except importlib.metadata.PackageNotFoundError:
            continue
        if built and have != built:
            return None, (
                f"the compiled module was built against {wheel} {built}, this environment has {have}: reinstall "
                "defic_arm to rebuild it"
            )
    try:
        return importlib.import_module("defic_arm.native._core"), None
    except ImportError:
        _preload_cmeel_libraries()
    try:
        return importlib.import_module("defic_arm.native._core"), None
    except ImportError as err:
        return None, f"the compiled module does not load: {err}"


def _load_from(folder: Path) -> tuple[ModuleType | None, str | None]:
    """The module built in ``folder`` (``DEFIC_ARM_NATIVE_DIR``), loaded by its file path."""
    import importlib.util

    found = sorted(folder.glob("_core*.so"))
    if not found:
        return None, f"DEFIC_ARM_NATIVE_DIR={str(folder)!r} holds no built _core module"
    spec = importlib.util.spec_from_file_location("defic_arm.native._core", found[0])
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except ImportError:
        _preload_cmeel_libraries()
        spec.loader.exec_module(module)
    sys.modules["defic_arm.native._core"] = module
    return module, None


def core() -> ModuleType | None:
    """The compiled module, or ``None`` (then :func:`reason` says why); loaded on the first call."""
    global _CORE, _REASON, _LOADED
    if not _LOADED:
        _CORE, _REASON = _load()
        _LOADED = True
    return _CORE


def reason() -> str | None:
    """Why the compiled module is not used (``None`` when it is)."""
    core()
    return _REASON
