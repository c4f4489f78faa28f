"""The package as a user installs it: a wheel built from this tree holds the scenarios, the rail's URDF, the
mesh and py.typed, and runs from another folder with nothing of the source tree in sight."""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(out), str(ROOT)],
        check=True,
    )
    (path,) = out.glob("defic_arm-*.whl")
    return path


@pytest.mark.slow
def test_the_wheel_holds_the_shipped_files(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    shipped = {f"defic_arm/robots/{p.name}" for p in (ROOT / "robots").glob("*") if p.is_file()}
    assert shipped and shipped <= names
    assert {"defic_arm/robots/meshes/wave.obj", "defic_arm/py.typed"} <= names
    assert any(n.endswith("LICENSE") for n in names)


@pytest.mark.slow
def test_the_installed_wheel_runs_a_shipped_scenario_from_another_folder(wheel: Path, tmp_path: Path) -> None:
    target = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(target), str(wheel)], check=True
    )
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = dict(os.environ, PYTHONPATH=str(target))
    # the source tree's editable install puts an import hook before sys.path: drop it, so that the wheel is seen
    code = (
        "import sys; sys.meta_path[:] = [f for f in sys.meta_path if 'editable' not in repr(f).lower()];"
        "import defic_arm, defic_arm.scenario as s; print(defic_arm.__file__); print(s.scenario_dir());"
        "from defic_arm.cli import main; raise SystemExit(main(['simulate', 'rail_1dof', '--set', "
        "'simulation.duration=2.5', '--out', 'run', '--quiet']))"
    )
    done = subprocess.run([sys.executable, "-c", code], cwd=elsewhere, env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    installed, robots = done.stdout.split()[:2]
    assert installed.startswith(str(target)) and robots.startswith(str(target))
    assert (elsewhere / "run" / "summary.json").is_file()
