"""The command line, run as a user runs it: files written, exit codes, errors on stderr."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from defic_arm import native
from defic_arm.cli import main
from defic_arm.trajectory import Trajectory


def test_simulate_writes_the_trajectory_and_the_summary(tmp_path, capsys):
    code = main(
        [
            "simulate",
            "rail_1dof",
            "--controller",
            "defic_ad",
            "--set",
            "simulation.duration=2.5",
            "--out",
            str(tmp_path),
            "--csv",
            "--quiet",
        ]
    )
    assert code == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["controller"] == "defic_ad" and summary["outcome"] == "settled" and summary["message"] is None
    assert abs(summary["final_force_error"]) < 1e-3
    assert abs(summary["impact_speed"] - 0.2) < 1e-3
    for key in ("impact_time", "settling_time", "peak_torque", "contact_losses", "tangential_drift"):
        assert key in summary
    traj = Trajectory.load(tmp_path / "run.npz")
    assert len(traj) == 2501
    assert (tmp_path / "run.csv").is_file() and (tmp_path / "run.png").stat().st_size > 10_000
    assert traj.meta["run_id"] == summary["run_id"]  # one run id in every file of the run
    # which loop ran, said in the log and the summary: the compiled one wherever it is built
    assert traj.meta["loop"] == summary["loop"] == ("compiled" if native.available() else "python")


def test_a_diverging_run_exits_1_and_keeps_its_files(tmp_path):
    assert main(["simulate", "rail_1dof", "--controller", "fic", "--out", str(tmp_path), "--quiet"]) == 1
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["outcome"] == "diverged" and "diverged between" in summary["message"]
    assert len(Trajectory.load(tmp_path / "run.npz")) == 251


def test_paper_figure_5_writes_one_npz_per_curve_and_a_png(tmp_path):
    assert main(["paper", "--figure", "5", "--out", str(tmp_path), "--quiet"]) == 0
    assert {p.name for p in tmp_path.iterdir()} == {"fic.npz", "defic.npz", "fig5.png"}
    defic = Trajectory.load(tmp_path / "defic.npz")
    assert np.abs(defic.f_ext[-100:, 0] + 5.0).max() < 1e-3


def test_user_errors_exit_2_with_the_message(tmp_path, capsys):
    assert main(["simulate", "rail_1dof", "--set", "controller.K_I=-3", "--out", str(tmp_path)]) == 2
    assert "K_I must be >= 0, got -3.0" in capsys.readouterr().err
    assert not (tmp_path / "run.npz").exists()


def test_the_console_script_is_installed():
    """The ``defic-arm`` executable that pip installed beside this interpreter runs and lists every command."""
    script = Path(sys.executable).parent / "defic-arm"
    assert script.is_file(), f"no console script at {script}"
    out = subprocess.run([str(script), "--help"], capture_output=True, text=True, check=True)
    for command in ("simulate", "paper", "demo", "bench", "view", "robots"):
        assert command in out.stdout
    version = subprocess.run([str(script), "--version"], capture_output=True, text=True, check=True)
    assert version.stdout.startswith("defic-arm ")


def test_view_refuses_what_is_not_a_trajectory(tmp_path, capsys):
    (tmp_path / "x.npz").write_text("not a trajectory")
    assert main(["view", str(tmp_path / "x.npz")]) == 2
    assert "is not a defic_arm trajectory" in capsys.readouterr().err
    np.savez(tmp_path / "y.npz", q=np.zeros(3))
    assert main(["view", str(tmp_path / "y.npz")]) == 2
    assert "it has no 'header'" in capsys.readouterr().err


def test_the_demo_writes_figures_a_run_and_its_animation(tmp_path):
    """The main job, as `make demo` runs it."""
    assert main(["demo", "--out", str(tmp_path), "--quiet"]) == 0
    for rel in (
        "paper_fig5/fig5.png",
        "paper_fig6/defic_ad.npz",
        "panda_wall/summary.json",
        "panda_wall/run.png",
        "panda_polish/run.html",
        "panda_polish/summary.json",
    ):
        assert (tmp_path / rel).is_file(), rel
    page = (tmp_path / "panda_wall/run.html").read_text()
    assert len(page) > 1_000_000 and "<script" in page
    summary = json.loads((tmp_path / "panda_wall/summary.json").read_text())
    assert abs(summary["final_force_error_rel"]) < 0.02
    # view writes the same animation from the saved trajectory alone
    assert main(["view", str(tmp_path / "panda_wall/run.npz"), "--out", str(tmp_path / "again.html")]) == 0
    assert (tmp_path / "again.html").stat().st_size > 1_000_000


def test_the_summary_reports_the_residual_of_17_by_phase(tmp_path):
    """Pure DEFIC (no motion task): the residual of (17) by phase; the arm, held by nothing, drifts to a limit."""
    assert (
        main(
            [
                "simulate",
                "panda_wall",
                "--set",
                'controller.momentum="exact"',
                "--set",
                "motion.enabled=false",  # (17) is the paper's loop: no motion task in it ...
                "--set",
                'task.approach_speed="none"',  # ... and no approach damping
                "--controller",
                "defic",
                "--out",
                str(tmp_path),
                "--quiet",
            ]
        )
        == 3
    )
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["outcome"] == "limit reached"
    residual = summary["residual_17_rms"]
    assert set(residual) == {"approach", "contact", "force_error_contact"}
    assert residual["approach"] < 0.1


def test_a_disk_that_takes_no_more_bytes_gives_the_clear_error_and_keeps_the_earlier_file(tmp_path):
    """The file-size limit of the process (RLIMIT_FSIZE, the kernel's EFBIG, like a full disk's ENOSPC) stops the
    save of run.npz: exit 2 naming the file, the earlier run.npz intact, no temporary file left."""
    import resource
    import signal

    def small_disk() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, 20_000))

    (tmp_path / "run.npz").write_bytes(b"earlier run")
    args = [sys.executable, "-m", "defic_arm.cli", "simulate", "rail_1dof", "--out", str(tmp_path), "--quiet"]
    done = subprocess.run(args, preexec_fn=small_disk, capture_output=True, text=True, timeout=300)
    assert done.returncode == 2, done.stderr
    assert f"cannot write '{tmp_path / 'run.npz'}': File too large" in done.stderr
    assert "Traceback" not in done.stderr
    assert (tmp_path / "run.npz").read_bytes() == b"earlier run"
    assert not [p.name for p in tmp_path.iterdir() if p.name.startswith(".run.npz.")]
