"""The run's log: .npz with exactly the documented array names, CSV, and refusing what is not a trajectory."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import run_rail

from defic_arm.errors import TrajectoryFormatError
from defic_arm.trajectory import ARRAY_NAMES, Trajectory


@pytest.fixture(scope="module")
def traj():
    return run_rail("defic_ad", ["simulation.duration=0.5"])


def test_shapes_and_units_follow_the_documented_layout(traj):
    n = len(traj)
    assert n == 501
    assert traj.q.shape == (n, 1) and traj.f_ext.shape == (n, 6) and traj.ee_pos.shape == (n, 3)
    assert set(traj.states) == {"z_force", "z_momentum", "z_damping"}
    np.testing.assert_allclose(traj.f_des, [-5.0, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(traj.surface_normal, [-1.0, 0, 0])


def test_npz_round_trip_keeps_every_array_and_the_meta(traj, tmp_path):
    path = traj.save(tmp_path / "run.npz")
    with np.load(path) as npz:
        assert {"t", "q", "v", "tau", "f_ext", "ee_pos"} <= set(npz.files)
        assert {"state_z_force", "header"} <= set(npz.files)
    back = Trajectory.load(path)
    for name in ARRAY_NAMES:
        np.testing.assert_array_equal(getattr(back, name), getattr(traj, name))
    for name, s in traj.states.items():
        np.testing.assert_array_equal(back.states[name], s)
    assert back.meta["controller"] == "defic_ad"
    assert back.meta["scenario"]["controller"]["K_I"] == 115.0


def test_csv_has_a_header_and_one_row_per_sample(traj, tmp_path):
    path = traj.to_csv(tmp_path / "run.csv")
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    assert header[:4] == ["t", "q_0", "v_0", "tau_0"] and "f_ext_fx" in header and "ee_pos_z" in header
    assert len(lines) == len(traj) + 1
    row = np.array(lines[200].split(","), dtype=float)
    assert row[0] == pytest.approx(traj.t[199])
    assert row[header.index("f_ext_fx")] == pytest.approx(traj.f_ext[199, 0])


def test_a_file_that_is_not_a_trajectory_is_refused(tmp_path):
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    with pytest.raises(TrajectoryFormatError, match="is not a defic_arm trajectory: it has no 'header'"):
        Trajectory.load(tmp_path / "other.npz")
    (tmp_path / "text.npz").write_text("hello")
    with pytest.raises(TrajectoryFormatError, match="is not a defic_arm trajectory"):
        Trajectory.load(tmp_path / "text.npz")
    with pytest.raises(TrajectoryFormatError, match="no such trajectory file"):
        Trajectory.load(tmp_path / "missing.npz")


def test_a_file_of_another_format_version_is_refused(traj, tmp_path):
    path = traj.save(tmp_path / "run.npz")
    with np.load(path) as npz:
        data = {k: npz[k] for k in npz.files}
    header = json.loads(str(data["header"]))
    header["version"] = 99
    data["header"] = np.array(json.dumps(header))
    np.savez(tmp_path / "future.npz", **data)
    with pytest.raises(TrajectoryFormatError, match="format version 99; this defic_arm reads version 1"):
        Trajectory.load(tmp_path / "future.npz")


def test_arrays_of_mismatched_length_are_refused(traj):
    from dataclasses import replace

    with pytest.raises(TrajectoryFormatError, match="trajectory array 'f_ext' has shape \\(500, 6\\)"):
        replace(traj, f_ext=traj.f_ext[:-1])
