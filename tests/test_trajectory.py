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
    np.testing.assert_allclose(traj.f_des, np.tile([-5.0, 0, 0, 0, 0, 0], (n, 1)))
    np.testing.assert_allclose(traj.normal, np.tile([-1.0, 0, 0], (n, 1)))
    assert np.all(np.isnan(traj.ref_pos))  # the rail runs the paper's law: no motion task
    assert traj.meta["surface"] == {"kind": "plane", "point": traj.meta["surface"]["point"], "normal": [-1.0, 0.0, 0.0]}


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
    assert header[:4] == ["t", "q_slider", "v_slider", "tau_slider"] and "f_ext_fx" in header and "ee_pos_z" in header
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
    with pytest.raises(TrajectoryFormatError, match="format version 99; this defic_arm reads version 2"):
        Trajectory.load(tmp_path / "future.npz")


def test_arrays_of_mismatched_length_are_refused(traj):
    from dataclasses import replace

    with pytest.raises(TrajectoryFormatError, match="trajectory array 'f_ext' has shape \\(500, 6\\)"):
        replace(traj, f_ext=traj.f_ext[:-1])


def test_the_csv_of_continuous_joints_holds_angles_named_by_joint(kinova, tmp_path):
    """Kinova's continuous joints are (cos, sin) pairs in q: the CSV writes their angle, one column per joint."""
    from defic_arm.controllers import make_controller
    from defic_arm.simulator import Simulator
    from defic_arm.targets.force import ForceTarget

    ctrl = make_controller("defic", kinova.copy(), ForceTarget("force", [0.0, 0.0, 5.0]), 1e-3, K_I=30.0)
    traj = Simulator(kinova, ctrl, physics_dt=2e-4).run(0.05)
    lines = traj.to_csv(tmp_path / "k.csv").read_text().splitlines()
    header = lines[0].split(",")
    q_columns = [h for h in header if h.startswith("q_")]
    assert q_columns == [f"q_{name}" for name in kinova.joint_names]  # 6 joints, not nq = 9 coordinates
    row = np.array(lines[-1].split(","), dtype=float)
    for j in range(1, kinova.model.njoints):
        joint = kinova.model.joints[j]
        value = row[header.index(f"q_{kinova.model.names[j]}")]
        if joint.nq == 2:
            c, s_ = traj.q[-1, joint.idx_q : joint.idx_q + 2]
            assert value == pytest.approx(np.arctan2(s_, c), abs=1e-12)
        else:
            assert value == pytest.approx(traj.q[-1, joint.idx_q], abs=1e-12)


def _zip_entries(path):
    import zipfile

    with zipfile.ZipFile(path) as z:
        return {name: z.read(name) for name in z.namelist()}


def _write_zip(path, entries):
    import zipfile

    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as z:
        for name, data in entries.items():
            z.writestr(name, data)


def test_a_damaged_file_is_refused_with_a_clear_error(traj, tmp_path):
    """A truncated file, a flipped byte (bad CRC) or a header that is a list: TrajectoryFormatError, never a raw
    zipfile or zlib error."""
    good = traj.save(tmp_path / "good.npz")
    data = good.read_bytes()
    (tmp_path / "half.npz").write_bytes(data[: len(data) // 2])
    flipped = bytearray(data)
    flipped[len(data) // 3] ^= 0xFF
    (tmp_path / "crc.npz").write_bytes(bytes(flipped))
    entries = _zip_entries(good)
    import io

    buf = io.BytesIO()
    np.save(buf, np.array(json.dumps([1, 2, 3])))
    entries["header.npy"] = buf.getvalue()
    _write_zip(tmp_path / "list.npz", entries)
    for name, message in (
        ("half.npz", "is not a defic_arm trajectory|damaged or truncated"),
        ("crc.npz", "damaged or truncated|unexpected|Bad CRC"),
        ("list.npz", "has a header that is a list, not a table"),
    ):
        with pytest.raises(TrajectoryFormatError, match=message):
            Trajectory.load(tmp_path / name)


def test_loading_reads_only_known_arrays_and_refuses_oversized_entries(traj, tmp_path):
    """An extra entry is never read (a 100 MB unused entry costs nothing); an entry whose stored size exceeds its
    header's shape is refused before it is decompressed."""
    entries = _zip_entries(traj.save(tmp_path / "good.npz"))
    import io

    big = io.BytesIO()
    np.save(big, np.zeros(12_500_000))  # 100 MB of zeros, a few kB compressed
    _write_zip(tmp_path / "extra.npz", entries | {"unused.npy": big.getvalue()})
    import tracemalloc

    tracemalloc.start()
    back = Trajectory.load(tmp_path / "extra.npz")
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert len(back) == len(traj) and peak < 20e6
    lying = io.BytesIO()
    np.save(lying, traj.t)
    _write_zip(tmp_path / "lying.npz", entries | {"t.npy": lying.getvalue() + bytes(10_000_000)})
    with pytest.raises(TrajectoryFormatError, match="entry 't' holds .* bytes, more than its header"):
        Trajectory.load(tmp_path / "lying.npz")


def test_saving_is_atomic_an_interrupted_save_leaves_the_old_file(traj, tmp_path, monkeypatch):
    path = traj.save(tmp_path / "run.npz")
    before = path.read_bytes()

    def boom(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(np, "savez_compressed", boom)
    with pytest.raises(KeyboardInterrupt):
        traj.save(path)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["run.npz"]  # no temporary file left behind
